"""Position limits of a URDF's joints, as the scenario checks read them (rad or m).

Pinocchio marks a missing limit with ±DBL_MAX; it reads here as ±inf.
"""

from __future__ import annotations

import pinocchio as pin

LIMIT_TOL = 1e-9
"""How far (rad or m) a joint value may pass a position limit before it is outside."""


def joint_unit(model: pin.Model, joint: str) -> str:
    """``m`` for a prismatic joint, ``rad`` otherwise."""
    short = model.joints[model.getJointId(joint)].shortname()
    return "m" if "Prismatic" in short or short[-2:] in ("PX", "PY", "PZ") else "rad"


def joint_limits(model: pin.Model, joint: str) -> tuple[float, float]:
    """(lower, upper) of a one-coordinate joint, rad or m; ±inf when none."""
    i = int(model.joints[model.getJointId(joint)].idx_q)
    lo, hi = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
    return (-float("inf") if lo <= -1e300 else lo, float("inf") if hi >= 1e300 else hi)


def default_lock(model: pin.Model, joint: str) -> float:
    """The value an unlisted locked joint is held at: 0, or the nearest limit when 0 is
    outside them."""
    lo, hi = joint_limits(model, joint)
    return min(max(0.0, lo), hi)


def outside_limits(model: pin.Model, joint: str, value: float) -> str | None:
    """``"[lo, hi] unit"`` when ``value`` is outside the joint's limits, else None."""
    lo, hi = joint_limits(model, joint)
    if lo - LIMIT_TOL <= value <= hi + LIMIT_TOL:
        return None
    return f"[{lo:.6g}, {hi:.6g}] {joint_unit(model, joint)}"
