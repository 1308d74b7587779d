"""The machine-readable result of ``mpcc solve --json`` (the contract: ``docs/scenario.md``)."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from mpcc.models.closure import ArmPosture
from mpcc.report.impedance_json import impedance_to_dict
from mpcc.solve import Solution


def _num(x: float) -> float:
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"non-finite number {v} in the result")
    return v


def _found(p: ArmPosture) -> dict[str, Any]:
    """The posture finder's report on one arm."""
    return {
        "arm": p.arm,
        "start": p.start,
        "starts": p.starts,
        "closed": p.closed,
        "residual_m": _num(p.residual),
        "limit_margin": _num(p.margin),
        "sigma_min": _num(p.sigma_min),
        "score": _num(p.score),
    }


def _mat(a: np.ndarray) -> list[list[float]]:
    return [[_num(x) for x in row] for row in np.asarray(a)]


def solution_to_dict(sol: Solution) -> dict[str, Any]:
    """The contract's keys (``method`` … ``zero_stiffness_modes``) and a few more."""
    K = sol.K_j
    eig = np.linalg.eigvalsh(K)
    l = sol.task.dim
    return {
        "method": sol.method,
        "q": [_num(x) for x in sol.q],
        "points": list(sol.points),
        "joint_stiffness": _mat(K),
        "desired_compliance": _mat(sol.C_star),
        "model_compliance": _mat(sol.C_model),
        "compliance": None if sol.true.C is None else _mat(sol.true.C),
        "zero_stiffness_modes": int(sol.true.zero_stiffness_modes),
        # -- beyond the contract ---------------------------------------------------------
        "scenario": sol.scenario,
        "kind": sol.task.name,
        "object_only": sol.object_only,
        "task_dim": l,
        "coordinates": [f"{p}.{c}" for p in sol.points for c in sol.task.labels],
        "units": {
            "joint_stiffness": "N·m/rad",
            "compliance": [u + "/" + ("N" if u == "m" else "(N·m)") for u in sol.task.units],
        },
        "negative_stiffness_modes": int(sol.true.negative_stiffness_modes),
        "free_modes_move_points": sol.true.free_modes_move_points,
        "compliance_on_stiff_modes": None if sol.true.C_stiff is None else _mat(sol.true.C_stiff),
        "joint_stiffness_eigenvalues": [_num(x) for x in eig],
        "closure": {
            "solved_by_ik": sol.closure.solved,
            "gap_before_m": _num(sol.closure.gap_before),
            "gap_after_m": _num(sol.closure.gap_after),
            "max_joint_change_rad": _num(sol.closure.max_joint_change),
            "found": [_found(p) for p in sol.closure.found],
        },
        "errors": {
            "model": {e.name: _num(e.relative_error) for e in sol.model_errors},
            "true": None
            if sol.true.C is None
            else {e.name: _num(e.relative_error) for e in sol.true_errors},
            "true_on_stiff_modes": None
            if sol.true.C_stiff is None
            else {e.name: _num(e.relative_error) for e in sol.true_errors},
        },
        "details": sol.synthesis.details,
        "contacts": sol.contacts.entries,
        "warnings": [*sol.warnings, *([sol.contacts.warning] if sol.contacts.warning else [])],
        **_spatial_extras(sol),
        **impedance_to_dict(sol),
    }


def _spatial_extras(sol: Solution) -> dict[str, Any]:
    """``locked_joints`` and ``joint_torques`` of a spatial scenario (none for planar)."""
    jt = sol.joint_torques
    if jt is None:
        return {}
    return {
        "locked_joints": {k: _num(v) for k, v in sol.locked.items()},
        "joint_torques": {
            "where": jt.where,
            "contact_force_split": jt.split,
            "why_not_at_equilibrium": jt.why_reference or None,
            "q": [_num(x) for x in jt.q],
            "units": {"torque": "N·m", "limit": "N·m"},
            "joints": [
                {
                    "joint": name,
                    "torque": _num(t),
                    "limit": None if not math.isfinite(lim) else _num(lim),
                    "ratio": None if not math.isfinite(lim) else _num(r),
                }
                for name, t, lim, r in zip(jt.joints, jt.torque, jt.limit, jt.ratio, strict=True)
            ],
        },
    }


def solution_to_json(sol: Solution) -> str:
    """:func:`solution_to_dict` as a JSON document (strict: no NaN or infinity)."""
    return json.dumps(solution_to_dict(sol), indent=2, allow_nan=False)
