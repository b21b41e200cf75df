"""The papers' arms, simulated: the AX-12 Smart Arm (2011), the three-joint
arm of the 2013 study (a Nao T14's elbow, hand and wrist), and the Bento Arm
(Vasan and Pilarski).

All take joint velocity commands and report joint angles (rad) and angular
velocities (rad/s); each has its native command units too.

Numbers used (fidelity notes):

* AX-12 speed unit: 0.111 rpm per unit, commands integers in [-1023, 1023]
  (about 114 rpm at full scale; ROBOTIS AX-12 manual, "Moving Speed"), as the
  2011 paper says; position range 0-300 degrees. Joint limits are the
  servo's +-150 degrees for the rotations, +-100 degrees for elbow and wrist
  flexion (clear of the arm's own links) and 0-1 rad for the gripper.
* Smart Arm link lengths: "about half that of a human arm"; half of
  Winter's anthropometric segment lengths (upper arm 0.186, forearm 0.146,
  hand 0.108 of body height; Winter 2009, Biomechanics and Motor Control of
  Human Movement, Fig. 4.1) for a 1.75 m person: 0.163, 0.128 and 0.095 m.
* 2013 arm: Nao T14 left-arm ranges (Aldebaran documentation): elbow roll
  2-88.5 degrees (as 0.035-1.545 rad of flexion), wrist yaw +-104.5 degrees,
  hand 0 (closed) to 1 (open); velocity limits 2 rad/s (elbow), 3 rad/s
  (wrist) and 1 unit/s (hand, the paper notes the hand is the slowest joint);
  a one-step (1/30 s) transport delay and a 0.05 s lag give the paper's
  "minor but consistent delay" of reactive control (with 0.1 s its ACRL
  learners barely learn in 21 min).
* Bento Arm: Dynamixel MX positions 0-4095 (0.088 degrees per count, 2048 =
  centre), speed unit 0.114 rpm; joint limits chosen to contain the Bento
  Arm logs in ``shared/data/bento_arm_logs`` (a lab's own profile should
  override them).
"""

from __future__ import annotations

import numpy as np

from .servo import JointSpec, ServoModel

__all__ = ["Arm", "SmartArm", "ThreeJointArm", "BentoArm", "AX12_RAD_PER_S_PER_UNIT", "MX_RAD_PER_COUNT",
           "MX_RAD_PER_S_PER_UNIT", "smart_arm_fk"]

AX12_RAD_PER_S_PER_UNIT = 0.111 * 2 * np.pi / 60  # rad/s per AX-12 speed unit
MX_RAD_PER_COUNT = 2 * np.pi / 4096  # MX position count
MX_RAD_PER_S_PER_UNIT = 0.114 * 2 * np.pi / 60  # MX speed unit
SMART_ARM_LINKS = (0.163, 0.128, 0.095)  # upper arm, forearm, hand (m)


class Arm:
    """A simulated arm: named joints driven by velocity commands (rad/s) at a fixed ``dt``."""

    joints: tuple[JointSpec, ...] = ()

    def __init__(self, dt: float) -> None:
        self.servo = ServoModel(self.joints, dt)
        self.names = [j.name for j in self.joints]

    @property
    def dt(self) -> float:
        return self.servo.dt

    @property
    def position(self) -> np.ndarray:
        """Joint angles (rad), a copy."""
        return self.servo.position.copy()

    @property
    def velocity(self) -> np.ndarray:
        """Joint angular velocities (rad/s), a copy."""
        return self.servo.velocity.copy()

    @property
    def limits(self) -> np.ndarray:
        """(n_joints, 2) position limits in rad."""
        return np.stack([self.servo.low, self.servo.high], axis=1)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no joint {name!r}; joints are {self.names}") from None

    def reset(self, position=None) -> None:
        self.servo.reset(position)

    def step(self, velocity) -> np.ndarray:
        """Command joint velocities (rad/s) for one ``dt``; returns the joint angles."""
        return self.servo.step(velocity).copy()


class SmartArm(Arm):
    """The CrustCrawler AX-12 Smart Arm of the 2011 paper (simulated).

    Joints: shoulder rotation, elbow, wrist rotation, wrist flexion, hand.
    :meth:`command` takes the paper's integer speed units in [-1023, 1023]
    (values outside are cropped, non-integers rounded).
    """

    joints = (
        JointSpec("shoulder_rotation", -2.618, 2.618, 1023 * AX12_RAD_PER_S_PER_UNIT, rest=0.0),
        JointSpec("elbow", -1.745, 1.745, 1023 * AX12_RAD_PER_S_PER_UNIT, rest=0.0),
        JointSpec("wrist_rotation", -2.618, 2.618, 1023 * AX12_RAD_PER_S_PER_UNIT, rest=0.0),
        JointSpec("wrist_flexion", -1.745, 1.745, 1023 * AX12_RAD_PER_S_PER_UNIT, rest=0.0),
        JointSpec("hand", 0.0, 1.0, 1023 * AX12_RAD_PER_S_PER_UNIT, rest=0.5),
    )

    def __init__(self, dt: float = 0.005) -> None:
        super().__init__(dt)

    @staticmethod
    def to_units(velocity) -> np.ndarray:
        """rad/s -> AX-12 speed units, rounded and cropped into [-1023, 1023]."""
        v = np.asarray(velocity, dtype=np.float64)
        return np.clip(np.round(v / AX12_RAD_PER_S_PER_UNIT), -1023, 1023).astype(np.int64)

    def command(self, units) -> np.ndarray:
        """Step with speed commands in AX-12 units (cropped into [-1023, 1023]); returns the angles."""
        u = np.asarray(units, dtype=np.float64)
        if not np.isfinite(u).all():
            raise ValueError(f"AX-12 command is not finite: {u}")
        u = np.clip(np.round(u), -1023, 1023)
        return self.step(u * AX12_RAD_PER_S_PER_UNIT)

    def end_effector(self) -> np.ndarray:
        """Cartesian position (m) of the hand tip, base at the origin, z up."""
        return smart_arm_fk(self.servo.position)


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def smart_arm_fk(q, links=SMART_ARM_LINKS) -> np.ndarray:
    """Forward kinematics of the Smart Arm: joint angles (rad) -> hand-tip position (m).

    The shoulder rotates about the vertical z; the upper arm points up from
    the shoulder; the elbow and wrist flex about the rotated y axis; the wrist
    rotation turns about the forearm's axis. All zeros: the arm straight up,
    tip at (0, 0, sum of the links).
    """
    q = np.asarray(q, dtype=np.float64)
    l1, l2, l3 = links
    z = np.array([0.0, 0.0, 1.0])
    R = _rz(q[0])
    p = R @ (l1 * z)
    R = R @ _ry(q[1])
    p = p + R @ (l2 * z)
    R = R @ _rz(q[2]) @ _ry(q[3])
    return p + R @ (l3 * z)


class ThreeJointArm(Arm):
    """The 2013 study's arm: elbow and hand (user-controlled) and wrist rotation (learned).

    A Nao T14 left arm's elbow, hand and wrist yaw, with a transport delay
    and lag (see the module docstring for the numbers).
    """

    joints = (
        JointSpec("elbow", 0.035, 1.545, 2.0, tau=0.05, delay=1 / 30, rest=0.035),
        JointSpec("hand", 0.0, 1.0, 1.0, tau=0.05, delay=1 / 30, rest=1.0),
        JointSpec("wrist", -1.824, 1.824, 3.0, tau=0.05, delay=1 / 30, rest=0.0),
    )

    def __init__(self, dt: float = 1 / 30) -> None:
        super().__init__(dt)


class BentoArm(Arm):
    """The Bento Arm (Dynamixel MX servos): shoulder rotation, elbow, wrist rotation, wrist flexion, hand.

    Angles are rad about the servo centre (count 2048); :meth:`counts` and
    :meth:`from_counts` convert to and from Dynamixel position counts.
    """

    _COUNT_LIMITS = ((1028, 3073), (1650, 2700), (1028, 3073), (790, 3328), (1900, 2800))
    _NAMES = ("shoulder_rotation", "elbow", "wrist_rotation", "wrist_flexion", "hand")
    joints = tuple(JointSpec(n, (lo - 2048) * MX_RAD_PER_COUNT, (hi - 2048) * MX_RAD_PER_COUNT,
                             300 * MX_RAD_PER_S_PER_UNIT, tau=0.03, delay=0.01,
                             rest=float(np.clip(0.0, (lo - 2048) * MX_RAD_PER_COUNT, (hi - 2048) * MX_RAD_PER_COUNT)))
                   for n, (lo, hi) in zip(_NAMES, _COUNT_LIMITS, strict=True))

    def __init__(self, dt: float = 1 / 200) -> None:
        super().__init__(dt)

    @staticmethod
    def counts(angles) -> np.ndarray:
        """rad about the centre -> Dynamixel position counts (0..4095)."""
        return np.clip(np.round(np.asarray(angles, float) / MX_RAD_PER_COUNT + 2048), 0, 4095).astype(np.int64)

    @staticmethod
    def from_counts(counts) -> np.ndarray:
        """Dynamixel position counts -> rad about the centre."""
        return (np.asarray(counts, dtype=np.float64) - 2048) * MX_RAD_PER_COUNT

    @classmethod
    def count_limits(cls) -> np.ndarray:
        return np.array(cls._COUNT_LIMITS)
