"""Whether a learner fits where another is expected: the same class, inputs and their ranges, tile coding and
actions (:func:`compatibility`), in phrases that name what differs. A checkpoint is checked with it before it is
loaded into a session (:mod:`myolearn.runtime.checkpoint`)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from ..features import TileCoder
from ..learn import Learner

__all__ = ["compatibility", "differences"]


def _fmt(v: Any) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(int(v)) if isinstance(v, float) and v.is_integer() else str(v)


def _tiling(t: Mapping[str, Any]) -> str:
    return f"inputs {tuple(t['inputs'])} N={t['resolution']} x{t['n_tilings']}"


def _tiledifferences(exp: Mapping[str, Any], got: Mapping[str, Any]) -> list[str]:
    a, b = TileCoder.from_config(exp), TileCoder.from_config(got)
    out = []
    if a.n_inputs != b.n_inputs:
        out.append(f"number of inputs: expected {a.n_inputs}, got {b.n_inputs}")
    else:
        for j, (ra, rb) in enumerate(zip(a.ranges, b.ranges, strict=True)):
            if ra != rb and not (j in a.integer_inputs and j in b.integer_inputs):
                out.append(f"range of input {j}: expected {_fmt(list(ra))}, got {_fmt(list(rb))}")
    if a.integer_inputs != b.integer_inputs:
        out.append(f"integer inputs: expected {a.integer_inputs}, got {b.integer_inputs}")
    ta, tb = [_tiling(t) for t in exp["tilings"]], [_tiling(t) for t in got["tilings"]]
    if ta != tb:
        out.append(f"tilings: expected [{'; '.join(ta)}], got [{'; '.join(tb)}]")
    if a.offsets != b.offsets:
        out.append(f"tile offsets: expected {a.offsets!r}, got {b.offsets!r}")
    if a.memory_size != b.memory_size:
        out.append(f"memory size: expected {a.memory_size}, got {b.memory_size}")
    elif a.memory_size is not None and a.hash_seed != b.hash_seed:
        out.append(f"hash seed: expected {a.hash_seed}, got {b.hash_seed}")
    if a.bias != b.bias:
        out.append(f"bias unit: expected {a.bias}, got {b.bias}")
    if a.n_features != b.n_features:
        out.append(f"feature count: expected {a.n_features}, got {b.n_features}")
    return out


def differences(exp_cls: str, exp: Mapping[str, Any], got_cls: str, got: Mapping[str, Any]) -> list[str]:
    """Structural differences between two learners given by class name and ``params()``."""
    if exp_cls != got_cls:
        return [f"class: expected {exp_cls}, got {got_cls}"]
    out = []
    if "tiles" in exp:
        out += _tiledifferences(exp["tiles"], got["tiles"])
    if "n_features" in exp and exp["n_features"] != got.get("n_features"):
        out.append(f"n_features: expected {exp['n_features']}, got {got.get('n_features')}")
    if "n_actions" in exp and exp["n_actions"] != got.get("n_actions"):
        out.append(f"number of actions: expected {exp['n_actions']}, got {got.get('n_actions')}")
    elif "action_low" in exp:
        lo, hi = list(map(float, exp["action_low"])), list(map(float, exp["action_high"]))
        glo, ghi = list(map(float, got["action_low"])), list(map(float, got["action_high"]))
        if (lo, hi) != (glo, ghi):
            out.append(f"action range: expected low {_fmt(lo)} high {_fmt(hi)}, got low {_fmt(glo)} high {_fmt(ghi)}")
    if "gvfs" in exp:
        ea, ga = [g["name"] for g in exp["gvfs"]], [g["name"] for g in got["gvfs"]]
        if len(ea) != len(ga):
            out.append(f"number of GVFs: expected {len(ea)}, got {len(ga)}")
        if ea != ga:
            out.append(f"GVF names: expected {ea}, got {ga}")
    return out


def compatibility(expected: Learner, got: Learner) -> list[str]:
    """The structural differences that make ``got`` unusable where ``expected`` was built.

    Each difference is a short phrase naming the field and both values, for
    example ``"number of actions: expected 2, got 1"``. Compared: the class;
    for tile-coded learners the number of inputs and their ranges, integer
    inputs, the tilings, offsets, memory size (and hash seed), bias unit and
    feature count; the number of actions and the action range; a Horde's
    number of GVFs and their names; ``n_features``. Step sizes, discounts,
    trace settings and seeds are not structural. An empty list: compatible.
    """
    p = [json.loads(json.dumps(x.params())) for x in (expected, got)]
    return differences(type(expected).__name__, p[0], type(got).__name__, p[1])
