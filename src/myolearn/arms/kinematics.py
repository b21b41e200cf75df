"""Kinematic chains of the simulated arms, as JSON a browser can draw, and their forward kinematics.

A chain is a list of entries, base first, each a JSON object::

    {"name": "elbow", "type": "revolute", "joint": "elbow",
     "translation": [0.0, 0.0, 0.163], "axis": [0.0, 1.0, 0.0], "gripper": null}

* ``translation`` (m): from the previous entry's point to this one, in the
  previous entry's frame (the base's frame for the first entry: x forward,
  z up, origin at the base);
* ``type``: ``"fixed"`` (a point of the drawing), ``"revolute"`` (the frame
  turns by the joint's angle, rad, right-handed about ``axis``, a unit
  vector in the frame as it arrives at this point; the turn applies to
  every entry after it) or ``"gripper"`` (the hand: the frame does not
  turn, its opening is drawn, below);
* ``joint``: the arm's joint driving the entry (null for a fixed one);
* ``gripper`` (a gripper entry only): ``closed`` and ``open`` (joint values,
  rad or the hand's unit), ``length`` (m), ``direction`` and ``spread``
  (unit vectors in the entry's frame), ``width`` ([closed, open], m). The
  opening fraction ``f = clip((q - closed) / (open - closed), 0, 1)`` sets
  the separation ``w = width[0] + f (width[1] - width[0])``; two fingers
  run from the entry's point to ``point + R (length direction +- w/2 spread)``.

:func:`chain_points` evaluates a chain: the point of every entry (n_entries,
3) in metres, plus the two finger tips when asked. The last entry is the
tip. The browser does the same arithmetic on the same JSON.

Dimensions (and where they come from):

* **Smart Arm**: links 0.163, 0.128, 0.095 m (upper arm, forearm, hand;
  half of Winter's segment lengths for a 1.75 m person, as in ``models``);
  the shoulder turns about z at the base, the upper arm points up, the elbow
  and wrist flex about the turned y axis, the wrist rotation turns about the
  forearm. The gripper's palm is 0.05 m past the wrist, its fingers 0.045 m
  long, opening 0 (at 0 rad) to 0.06 m (at 1 rad): our choice, for drawing.
* **2013 arm** (a Nao T14 left arm; Aldebaran's "H25 links" documentation):
  the torso centre at the base, the shoulder at ShoulderOffsetY 0.098 m,
  ShoulderOffsetZ 0.100 m, the upper arm (UpperArmLength 0.105 m) hanging
  down, the elbow flexing it forward (0 rad: straight), the forearm
  (LowerArmLength 0.05595 m) to the wrist yaw, which turns about the
  forearm, and the hand (HandOffsetX 0.05775 m) to the tip: palm 0.028 m,
  fingers 0.030 m, opening 0 (hand 0, closed) to 0.04 m (hand 1, open), our
  drawing. ElbowOffsetY (0.015 m) and HandOffsetZ (0.012 m) are left out.
* **Bento Arm**: brachIOplexus ``BentoArm_Utilities/inverse_kinematics.py``
  (an ikpy chain "measured using the solidworks model", in cm): a 0.32 m
  post, a 0.12 m extender ("set by the user"), the shoulder 0.0699 m below
  it, then 0.029 / 0.125 m to the elbow, 0.151 m to the wrist rotation,
  0.044 m to the wrist flexion, 0.084 m to the hand and the fixed
  chopstick's end 0.105 m further (the tip). Its two 180-degree frame flips
  are folded into the axes here (the shoulder turns about -z, the elbow and
  wrist flexion about -y), which keeps its angles; its angle is taken as
  ours, rad about count 2048. The hand's ``closed``/``open`` are its
  ``hand_states`` (-0.15 and 1.1428 rad, ``robot.py``); the drawn opening,
  0 to 0.08 m, is ours.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["chain_points", "rotation", "SMART_ARM_LINKS", "smart_arm_chain", "arm2013_chain", "bento_chain"]

SMART_ARM_LINKS = (0.163, 0.128, 0.095)  # upper arm, forearm, hand (m)


def _entry(
    name: str,
    kind: str,
    translation: Sequence[float],
    axis: Sequence[float] | None = None,
    joint: str | None = None,
    gripper: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    return {
        "name": name,
        "type": kind,
        "joint": joint if kind != "fixed" else None,
        "translation": [float(t) for t in translation],
        "axis": None if axis is None else [float(a) for a in axis],
        "gripper": None if gripper is None else dict(gripper),
    }


def rotation(axis: Sequence[float], angle: float) -> np.ndarray:
    """The 3x3 rotation by ``angle`` (rad) about the unit ``axis`` (right-handed; Rodrigues' formula)."""
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def chain_points(
    chain: Sequence[Mapping[str, Any]], joints: Sequence[str], q: Sequence[float], fingers: bool = False
) -> np.ndarray:
    """Points (m) of every entry of ``chain`` for joint values ``q`` (in ``joints``' order): (n_entries, 3).

    With ``fingers``, the two finger tips of the (last) gripper follow: (n_entries + 2, 3).
    """
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (len(joints),):
        raise ValueError(f"q must have one value per joint {list(joints)}, got shape {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError(f"q is not finite: {q}")
    value = dict(zip(joints, q, strict=True))
    R, p = np.eye(3), np.zeros(3)
    points, tips = [], None
    for e in chain:
        p = p + R @ np.asarray(e["translation"], dtype=np.float64)
        points.append(p)
        if e["type"] == "revolute":
            R = R @ rotation(e["axis"], value[e["joint"]])
        elif e["type"] == "gripper":
            g = e["gripper"]
            f = float(np.clip((value[e["joint"]] - g["closed"]) / (g["open"] - g["closed"]), 0.0, 1.0))
            w = g["width"][0] + f * (g["width"][1] - g["width"][0])
            d, s = np.asarray(g["direction"], dtype=np.float64), np.asarray(g["spread"], dtype=np.float64)
            tips = [p + R @ (g["length"] * d + 0.5 * w * s), p + R @ (g["length"] * d - 0.5 * w * s)]
    out = np.array(points)
    if fingers:
        if tips is None:
            raise ValueError("this chain has no gripper")
        out = np.vstack([out, tips])
    return out


def _gripper(closed: float, open_: float, length: float, width: tuple[float, float], direction, spread) -> dict:
    return {
        "closed": float(closed),
        "open": float(open_),
        "length": float(length),
        "width": [float(w) for w in width],
        "direction": [float(x) for x in direction],
        "spread": [float(x) for x in spread],
    }


def smart_arm_chain(links: Sequence[float] = SMART_ARM_LINKS) -> list[dict[str, Any]]:
    """The Smart Arm's chain (see the module docstring)."""
    l1, l2, l3 = links
    palm = 0.05
    return [
        _entry("shoulder_rotation", "revolute", (0, 0, 0), (0, 0, 1), "shoulder_rotation"),
        _entry("elbow", "revolute", (0, 0, l1), (0, 1, 0), "elbow"),
        _entry("wrist_rotation", "revolute", (0, 0, l2), (0, 0, 1), "wrist_rotation"),
        _entry("wrist_flexion", "revolute", (0, 0, 0), (0, 1, 0), "wrist_flexion"),
        _entry(
            "hand",
            "gripper",
            (0, 0, palm),
            joint="hand",
            gripper=_gripper(0.0, 1.0, l3 - palm, (0.0, 0.06), (0, 0, 1), (1, 0, 0)),
        ),
        _entry("tip", "fixed", (0, 0, l3 - palm)),
    ]


def arm2013_chain() -> list[dict[str, Any]]:
    """The 2013 arm's chain (a Nao T14 left arm; see the module docstring)."""
    return [
        _entry("torso", "fixed", (0, 0, 0)),
        _entry("shoulder", "fixed", (0, 0.098, 0.100)),
        _entry("elbow", "revolute", (0, 0, -0.105), (0, -1, 0), "elbow"),
        _entry("wrist", "revolute", (0, 0, -0.05595), (0, 0, -1), "wrist"),
        _entry(
            "hand",
            "gripper",
            (0, 0, -0.028),
            joint="hand",
            gripper=_gripper(0.0, 1.0, 0.030, (0.0, 0.04), (0, 0, -1), (0, 1, 0)),
        ),
        _entry("tip", "fixed", (0, 0, -0.02975)),
    ]


def bento_chain() -> list[dict[str, Any]]:
    """The Bento Arm's chain, from brachIOplexus's ikpy chain (see the module docstring)."""
    return [
        _entry("base", "fixed", (0, 0, 0)),
        _entry("post", "fixed", (0, 0, 0.32)),
        _entry("extender", "fixed", (0.12, 0, 0)),
        _entry("shoulder_rotation", "revolute", (0, 0, -0.0699), (0, 0, -1), "shoulder_rotation"),
        _entry("elbow", "revolute", (0.029, 0, -0.12503), (0, -1, 0), "elbow"),
        _entry("wrist_rotation", "revolute", (0.15123, 0, 0.00225), (1, 0, 0), "wrist_rotation"),
        _entry("wrist_flexion", "revolute", (0.0438, 0, -0.00065), (0, -1, 0), "wrist_flexion"),
        _entry(
            "hand",
            "gripper",
            (0.0843, 0, -0.00073),
            joint="hand",
            gripper=_gripper(-0.15, 1.1428, 0.1052, (0.0, 0.08), (1, 0, 0), (0, 1, 0)),
        ),
        _entry("tip", "fixed", (0.1052, -0.00092, 0)),
    ]


def copy_chain(chain: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """A deep copy (callers may edit what they get)."""
    return copy.deepcopy([dict(e) for e in chain])
