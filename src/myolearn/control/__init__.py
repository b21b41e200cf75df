"""Control: rewards, targets, simulated subjects and trainer, and the papers' environments."""

from .rewards import ErrorReward, GoalReward, HumanRewardTrace
from .subject import MAV_SCALE, SplicedEMG, Subject2013, SubjectStep, SyntheticEMG, session_2011
from .targets import ACTIVITIES_2011, ELBOW_ENDPOINTS, HAND_ENDPOINTS, WRIST_TABLE, WristTarget

__all__ = ["GoalReward", "ErrorReward", "HumanRewardTrace", "SyntheticEMG", "SplicedEMG", "Subject2013",
           "SubjectStep", "session_2011", "MAV_SCALE", "WristTarget", "ELBOW_ENDPOINTS", "HAND_ENDPOINTS",
           "WRIST_TABLE", "ACTIVITIES_2011"]
