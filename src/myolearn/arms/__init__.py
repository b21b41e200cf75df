"""Arms: a servo model, the papers' simulated arms with their kinematic chains, the real arms' Dynamixel
profiles, and the Dynamixel bus driver (:mod:`.dynamixel`; its test double in :mod:`.virtual_dynamixel`)."""

from .kinematics import chain_points
from .models import (
    AX12_RAD_PER_S_PER_UNIT,
    MX_RAD_PER_COUNT,
    MX_RAD_PER_S_PER_UNIT,
    SMART_ARM_LINKS,
    Arm,
    BentoArm,
    SmartArm,
    ThreeJointArm,
    smart_arm_fk,
)
from .profiles import BENTO_ARM, BENTO_ARM_MX2, PROFILES, SMART_ARM, DynamixelProfile, get_profile
from .servo import JointSpec, ServoModel

__all__ = [
    "Arm",
    "SmartArm",
    "ThreeJointArm",
    "BentoArm",
    "JointSpec",
    "ServoModel",
    "smart_arm_fk",
    "chain_points",
    "SMART_ARM_LINKS",
    "AX12_RAD_PER_S_PER_UNIT",
    "MX_RAD_PER_COUNT",
    "MX_RAD_PER_S_PER_UNIT",
    "DynamixelProfile",
    "SMART_ARM",
    "BENTO_ARM",
    "BENTO_ARM_MX2",
    "PROFILES",
    "get_profile",
]
