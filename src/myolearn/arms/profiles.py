"""Dynamixel profiles of the real arms: joints, servo ids, protocol, and the one unit conversion per arm.

A :class:`DynamixelProfile` says how an arm sits on a Dynamixel bus: its
joints (named as the simulated models name them), their default servo ids,
the protocol and baud rate, the position-count limits, the count at 0 rad,
rad per count, the speed unit (rad/s per unit) and the largest speed
command. Its methods (:meth:`~DynamixelProfile.to_counts`,
:meth:`~DynamixelProfile.from_counts`, :meth:`~DynamixelProfile.to_units`,
:meth:`~DynamixelProfile.from_units`) are *the* conversion of that arm: the
simulated model (:class:`~myolearn.arms.models.SmartArm`,
:class:`~myolearn.arms.models.BentoArm`) and the live bus adapter both use
them, so nothing else restates a unit.

Where the numbers come from
---------------------------

**AX-12 Smart Arm** (``SMART_ARM``; the CrustCrawler Smart Arm of Pilarski
et al. 2011):

* AX-12 control table (ROBOTIS e-manual, AX-12/AX-12A): Goal Position
  0-1023 over 0-300 degrees, so 300/1024 degrees per count and 512 = 150
  degrees, the centre, taken as 0 rad; Moving Speed 0.111 rpm per unit,
  1-1023 (0 means "as fast as possible", never sent); factory baud rate
  1 Mbps; Protocol 1.0.
* Count limits: the nearest counts inside the simulated
  :class:`~myolearn.arms.models.SmartArm`'s joint limits (+-150 degrees for
  the rotations, +-100 degrees for elbow and wrist flexion, 0-1 rad for the
  gripper), so the bus never allows what the simulation would not.
* Servo ids 1-5 in joint order: our default (the paper does not give them;
  a lab passes its own ``joints={name: id}``). Arms that pair two servos on
  one joint are not covered.

**Bento Arm** (``BENTO_ARM``; Dawson et al., the BLINC lab's research arm,
driven by brachIOplexus, github.com/BLINCdev/brachIOplexus):

* brachIOplexus ``Example1/mainForm.cs``: ``PROTOCOL_VERSION = 1``,
  ``BAUDRATE = 1000000``, ``DXL1_ID`` .. ``DXL5_ID`` = 1 (shoulder),
  2 (elbow), 3 (wrist rotation), 4 (wrist flexion), 5 (hand open/close);
  the MX servos run in joint mode with the Protocol 1.0 MX control table
  (torque 24, goal position 30, moving speed 32, present position 36,
  present speed 38), commanded by goal position and moving speed in one
  4-byte sync write (``LEN_MX_GOAL_POS_SPEED = 4``), as this driver does.
* ``BentoArm_Utilities/servo.py`` (the same repository): MX positions
  0-4095 at 0.088 degrees per count (360/4096), 2048 the centre, taken as
  0 rad (its ``dyna_to_radians`` maps 0..4095 onto -pi..pi likewise);
  its ``MIN_ANGLES``/``MAX_ANGLES`` are 1028/3073, 1784/2570, 1028/3073,
  790/3328, 1928/2800. The limits here are the simulated
  :class:`~myolearn.arms.models.BentoArm`'s (``_COUNT_LIMITS``): the same
  for the rotations and wrist flexion, wider for the elbow (1650-2700) and
  the hand (1900-2800), so they contain the shared Bento Arm logs (elbow
  down to 1774).
* Speed: MX-28/64/106 Protocol 1.0 Moving Speed, 0.114 rpm per unit in joint
  mode (ROBOTIS e-manual); brachIOplexus's comment says 0.11. The largest
  command here is 300 units (34 rpm, 3.6 rad/s), the simulated Bento Arm's
  velocity limit and our safety cap; the servo accepts up to 1023.

**Bento Arm on MX(2.0) firmware** (``BENTO_ARM_MX2``): the same arm with its
MX servos flashed to Protocol 2.0 (ROBOTIS offers this firmware): velocity
mode (operating mode 1), Goal Velocity 0.229 rpm per unit (MX-28/64/106(2.0)
e-manual), positions as above; the cap is the same 3.6 rad/s (149 units).
brachIOplexus itself speaks Protocol 1.0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "DynamixelProfile",
    "SMART_ARM",
    "BENTO_ARM",
    "BENTO_ARM_MX2",
    "PROFILES",
    "get_profile",
    "RPM",
    "AX12_RAD_PER_COUNT",
    "MX_RAD_PER_COUNT",
    "AX12_RAD_PER_S_PER_UNIT",
    "MX_RAD_PER_S_PER_UNIT",
    "MX2_RAD_PER_S_PER_UNIT",
]

RPM = 2 * math.pi / 60  # rad/s per rpm
AX12_RAD_PER_COUNT = math.radians(300 / 1024)  # AX-12 position count (rad)
MX_RAD_PER_COUNT = 2 * math.pi / 4096  # MX position count (rad), 360/4096 degrees
# written as the simulated arms always had them (a product of the rpm value first): 0.111 * RPM differs in the
# last bit, and a 2011 learner's trajectory is chaotic enough for that to change a result
AX12_RAD_PER_S_PER_UNIT = 0.111 * 2 * math.pi / 60  # AX-12 Moving Speed unit (rad/s)
MX_RAD_PER_S_PER_UNIT = 0.114 * 2 * math.pi / 60  # MX Protocol 1.0 Moving Speed unit (rad/s)
MX2_RAD_PER_S_PER_UNIT = 0.229 * 2 * math.pi / 60  # MX(2.0) / X-series Goal Velocity unit (rad/s)


@dataclass(frozen=True)
class DynamixelProfile:
    """How an arm sits on a Dynamixel bus, and its unit conversion.

    Attributes
    ----------
    name : the profile's name (``"smart_arm"``, ``"bento"``, ``"bento_mx2"``).
    servo : the servo model (documentation).
    protocol : 1.0 or 2.0.
    joints : joint names, as the simulated models name them.
    ids : default servo id per joint.
    count_limits : (low, high) position limits per joint (counts).
    zero_count : the count at 0 rad (every joint).
    rad_per_count : rad per position count.
    rad_s_per_unit : rad/s per speed unit.
    max_speed : largest speed command magnitude (speed units).
    full_range : the servo's largest position count (1023 or 4095).
    baudrate : bits per second.
    native_unit : the name of the speed unit (``"ax12"``, ``"mx"``, ``"mx2"``).
    """

    name: str
    servo: str
    protocol: float
    joints: tuple[str, ...]
    ids: tuple[int, ...]
    count_limits: tuple[tuple[int, int], ...]
    zero_count: float
    rad_per_count: float
    rad_s_per_unit: float
    max_speed: int
    full_range: int
    baudrate: int
    native_unit: str

    def __post_init__(self) -> None:
        n = len(self.joints)
        if len(self.ids) != n or len(self.count_limits) != n or len(set(self.ids)) != n:
            raise ValueError(f"profile {self.name!r}: one distinct id and one (low, high) pair per joint")
        for j, (lo, hi) in zip(self.joints, self.count_limits, strict=True):
            if not 0 <= lo < hi <= self.full_range:
                raise ValueError(f"profile {self.name!r}: joint {j!r} limits ({lo}, {hi}) not in 0..{self.full_range}")

    # ------------------------------------------------------------------ joints
    def index(self, joint: str) -> int:
        """Position of ``joint`` in :attr:`joints` (KeyError naming the known joints)."""
        try:
            return self.joints.index(joint)
        except ValueError:
            raise KeyError(
                f"profile {self.name!r} has no joint {joint!r}; its joints are {list(self.joints)}"
            ) from None

    @property
    def counts_per_s_per_unit(self) -> float:
        """Position counts per second moved at one speed unit."""
        return self.rad_s_per_unit / self.rad_per_count

    def limits_rad(self, joints: Sequence[str] | None = None) -> np.ndarray:
        """(n, 2) position limits in rad of ``joints`` (default all)."""
        idx = [self.index(j) for j in (joints or self.joints)]
        return self.from_counts(np.array([self.count_limits[i] for i in idx], dtype=np.float64))

    # ------------------------------------------------------------------ the conversion
    def to_counts(self, angles) -> np.ndarray:
        """rad -> position counts, rounded and clipped into 0..:attr:`full_range` (int64)."""
        c = np.round(np.asarray(angles, dtype=np.float64) / self.rad_per_count + self.zero_count)
        return np.clip(c, 0, self.full_range).astype(np.int64)

    def from_counts(self, counts) -> np.ndarray:
        """Position counts -> rad."""
        return (np.asarray(counts, dtype=np.float64) - self.zero_count) * self.rad_per_count

    def to_units(self, velocity) -> np.ndarray:
        """rad/s -> speed units, rounded and cropped into +-:attr:`max_speed` (int64; NaN is refused)."""
        v = np.asarray(velocity, dtype=np.float64)
        if not np.isfinite(v).all():
            raise ValueError(f"velocity (rad/s) is not finite: {v}")
        return np.clip(np.round(v / self.rad_s_per_unit), -self.max_speed, self.max_speed).astype(np.int64)

    def from_units(self, units) -> np.ndarray:
        """Speed units -> rad/s (no cropping)."""
        return np.asarray(units, dtype=np.float64) * self.rad_s_per_unit

    def describe(self) -> dict:
        """JSON description."""
        return {
            "name": self.name,
            "servo": self.servo,
            "protocol": self.protocol,
            "joints": list(self.joints),
            "ids": list(self.ids),
            "count_limits": [list(c) for c in self.count_limits],
            "zero_count": self.zero_count,
            "rad_per_count": self.rad_per_count,
            "rad_s_per_unit": self.rad_s_per_unit,
            "max_speed": self.max_speed,
            "baudrate": self.baudrate,
            "native_unit": self.native_unit,
        }


def _inside(lo_rad: float, hi_rad: float, zero: float, per: float) -> tuple[int, int]:
    """The nearest counts inside [lo_rad, hi_rad]."""
    return int(math.ceil(lo_rad / per + zero - 1e-9)), int(math.floor(hi_rad / per + zero + 1e-9))


_SMART_RAD = ((-2.618, 2.618), (-1.745, 1.745), (-2.618, 2.618), (-1.745, 1.745), (0.0, 1.0))
_NAMES = ("shoulder_rotation", "elbow", "wrist_rotation", "wrist_flexion", "hand")

SMART_ARM = DynamixelProfile(
    name="smart_arm",
    servo="AX-12",
    protocol=1.0,
    joints=_NAMES,
    ids=(1, 2, 3, 4, 5),
    count_limits=tuple(
        (max(lo, 0), min(hi, 1023)) for lo, hi in (_inside(a, b, 512, AX12_RAD_PER_COUNT) for a, b in _SMART_RAD)
    ),
    zero_count=512,
    rad_per_count=AX12_RAD_PER_COUNT,
    rad_s_per_unit=AX12_RAD_PER_S_PER_UNIT,
    max_speed=1023,
    full_range=1023,
    baudrate=1_000_000,
    native_unit="ax12",
)

BENTO_ARM = DynamixelProfile(
    name="bento",
    servo="MX-28/MX-64/MX-106 (Protocol 1.0)",
    protocol=1.0,
    joints=_NAMES,
    ids=(1, 2, 3, 4, 5),
    count_limits=((1028, 3073), (1650, 2700), (1028, 3073), (790, 3328), (1900, 2800)),
    zero_count=2048,
    rad_per_count=MX_RAD_PER_COUNT,
    rad_s_per_unit=MX_RAD_PER_S_PER_UNIT,
    max_speed=300,
    full_range=4095,
    baudrate=1_000_000,
    native_unit="mx",
)

BENTO_ARM_MX2 = DynamixelProfile(
    name="bento_mx2",
    servo="MX-28/MX-64/MX-106 (2.0 firmware)",
    protocol=2.0,
    joints=_NAMES,
    ids=BENTO_ARM.ids,
    count_limits=BENTO_ARM.count_limits,
    zero_count=2048,
    rad_per_count=MX_RAD_PER_COUNT,
    rad_s_per_unit=MX2_RAD_PER_S_PER_UNIT,
    max_speed=int(300 * MX_RAD_PER_S_PER_UNIT / MX2_RAD_PER_S_PER_UNIT),
    full_range=4095,
    baudrate=1_000_000,
    native_unit="mx2",
)

PROFILES: dict[str, DynamixelProfile] = {p.name: p for p in (SMART_ARM, BENTO_ARM, BENTO_ARM_MX2)}


def get_profile(name: str, protocol: float | None = None) -> DynamixelProfile:
    """The profile ``name``; with ``protocol``, its variant speaking that protocol ("bento" at 2.0 is "bento_mx2")."""
    if name not in PROFILES:
        raise KeyError(f"no Dynamixel profile {name!r}; profiles are {sorted(PROFILES)}")
    p = PROFILES[name]
    if protocol is None or float(protocol) == p.protocol:
        return p
    for q in PROFILES.values():
        if q.joints == p.joints and q.count_limits == p.count_limits and q.protocol == float(protocol):
            return q
    raise ValueError(
        f"profile {name!r} has no Protocol {float(protocol)} variant "
        f"(profiles: {', '.join(f'{k} ({v.protocol})' for k, v in PROFILES.items())})"
    )
