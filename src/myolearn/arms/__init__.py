"""Arms: a servo model and the papers' simulated arms (real servo buses come with the live runtime)."""

from .models import (
                     AX12_RAD_PER_S_PER_UNIT,
                     MX_RAD_PER_COUNT,
                     MX_RAD_PER_S_PER_UNIT,
                     Arm,
                     BentoArm,
                     SmartArm,
                     ThreeJointArm,
                     smart_arm_fk,
)
from .servo import JointSpec, ServoModel

__all__ = ["Arm", "SmartArm", "ThreeJointArm", "BentoArm", "JointSpec", "ServoModel", "smart_arm_fk",
           "AX12_RAD_PER_S_PER_UNIT", "MX_RAD_PER_COUNT", "MX_RAD_PER_S_PER_UNIT"]
