"""Learners: sparse eligibility traces, TD(lambda) and true online TD(lambda)
GVFs, Horde, and the continuous actor-critic."""

from .actor_critic import ActorCritic, ac_step
from .base import LEARNERS, Learner
from .horde import GVF, Horde
from .td import TDLambda, TrueOnlineTDLambda
from .traces import ACCUMULATING, PRUNE_THRESHOLD, REPLACING, SparseTrace

__all__ = ["ActorCritic", "ac_step", "GVF", "Horde", "TDLambda", "TrueOnlineTDLambda", "SparseTrace",
           "Learner", "LEARNERS", "ACCUMULATING", "REPLACING", "PRUNE_THRESHOLD"]
