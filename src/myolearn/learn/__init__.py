"""Learners: sparse eligibility traces, TD(lambda) and true online TD(lambda)
GVFs, Horde, the continuous actor-critic, and discounted returns of a recording."""

from .actor_critic import ActorCritic, ac_step
from .base import LEARNERS, Learner
from .horde import GVF, Horde
from .returns import discounted_returns
from .td import TDLambda, TrueOnlineTDLambda
from .traces import ACCUMULATING, PRUNE_THRESHOLD, REPLACING, TRACE_FORMS, SparseTrace

__all__ = [
    "ActorCritic",
    "ac_step",
    "discounted_returns",
    "GVF",
    "Horde",
    "TDLambda",
    "TrueOnlineTDLambda",
    "SparseTrace",
    "Learner",
    "LEARNERS",
    "ACCUMULATING",
    "REPLACING",
    "PRUNE_THRESHOLD",
    "TRACE_FORMS",
]
