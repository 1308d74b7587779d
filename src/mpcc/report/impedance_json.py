"""The impedance keys of ``mpcc solve --json``: apparent inertia and damping per point."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mpcc.solve import Solution


def _mat(a: np.ndarray | None) -> list[list[float]] | None:
    if a is None:
        return None
    out = [[float(x) for x in row] for row in np.asarray(a)]
    if not all(math.isfinite(x) for row in out for x in row):
        raise ValueError("non-finite number in the result")
    return out


def impedance_to_dict(sol: Solution) -> dict[str, Any]:
    """``apparent_inertia`` (per point, l×l, ``None`` where the point cannot move in some
    direction) and its inverse always; with the ``damping`` key also
    ``joint_damping`` (m×m), ``desired_damping`` and ``damping_points`` (realised, nl×nl,
    ``None`` when the point mobility is singular), ``mobility_points`` and
    ``damping_details``."""
    imp = sol.impedance
    if imp is None:
        return {}
    out: dict[str, Any] = {
        "apparent_inertia": {p: _mat(imp.inertia.Lambda[p]) for p in imp.inertia.points},
        "apparent_inertia_inverse": {p: _mat(imp.inertia.inverse[p]) for p in imp.inertia.points},
    }
    syn = imp.damping
    if syn is None:
        return out
    out.update(
        joint_damping=_mat(syn.B_j),
        desired_damping=_mat(syn.D_star),
        damping_points=_mat(syn.realised.damping),
        mobility_points=_mat(syn.realised.mobility),
        damping_details=syn.details,
        impedance_units={
            "apparent_inertia": ["kg" if u == "m" else "kg·m²" for u in sol.task.units],
            "joint_damping": "N·m·s/rad",
            "damping": ["N·s/m" if u == "m" else "N·m·s/rad" for u in sol.task.units],
        },
    )
    return out
