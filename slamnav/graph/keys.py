"""Variable keys: ``x`` pose (Pose3 body FRD -> n0), ``v`` velocity in n0, ``b`` IMU bias,
``l`` landmark position in n0; the index is the keyframe number (landmarks: their id)."""

from __future__ import annotations

import re

import gtsam


#: the symbols of a keyframe's navigation states (pose, velocity, bias)
STATE_CHRS = (ord("x"), ord("v"), ord("b"))


def X(k: int) -> int:
    return gtsam.symbol("x", int(k))


def V(k: int) -> int:
    return gtsam.symbol("v", int(k))


def B(k: int) -> int:
    return gtsam.symbol("b", int(k))


def L(j: int) -> int:
    return gtsam.symbol("l", int(j))


def describe(key: int) -> str:
    """'x12' style name of a key."""
    s = gtsam.Symbol(key)
    return f"{chr(s.chr())}{s.index()}"


_NEAR = re.compile(r"near variable\s+(\d+)")
_SYM = re.compile(r"Symbol: ([a-zA-Z])(\d+)")


def key_in_message(message: str) -> str | None:
    """The variable named by a gtsam IndeterminantLinearSystem message, as 'x12', if any."""
    m = _SYM.search(message)
    if m:
        return f"{m.group(1)}{m.group(2)}"
    m = _NEAR.search(message)
    if m:
        return describe(int(m.group(1)))
    return None
