"""The paper's claims about MPCC against object-only control (section 4), measured.

(a) the object's steady-state displacement is almost the same with both;
(b) the virtual object moves much less in y_vo and phi_vo with MPCC;
(c) the link carrying the virtual object keeps clear of the obstacles with MPCC and not
    without.

Thresholds (ours; the paper gives none): "almost the same" is a relative difference of at
most :data:`SAME` in the object's translation and rotation (rotation differences below
:data:`ROTATION_FLOOR` rad count as the same); "much less" is a ratio of at most
:data:`MUCH_LESS`; "keeps clear" is a positive minimum clearance over the run.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mpcc.analysis.compliance import true_compliance
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.scenario.schema import Scenario
from mpcc.simulation.clearance import link_clearances, parse_obstacles
from mpcc.simulation.prediction import frame_angles, to_body_frame
from mpcc.simulation.result import SimulationResult
from mpcc.types import Vector

SAME = 0.10
MUCH_LESS = 0.5
ROTATION_FLOOR = 1e-3


def _rel(a: Vector, b: Vector) -> float:
    scale = max(float(np.linalg.norm(a)), float(np.linalg.norm(b)))
    return float(np.linalg.norm(np.asarray(a) - b)) / scale if scale > 0 else 0.0


def judge_claims(
    obj: tuple[Vector, Vector], vo: tuple[Vector, Vector], clear: tuple[float, float] | None
) -> dict[str, Any]:
    """Claims (a)–(c) from final displacements ``(MPCC, object only)`` of the object (world
    axes) and the virtual object (its frame), and the link's minimum clearances (m)."""
    (o_mp, o_oo), (v_mp, v_oo) = obj, vo
    trans = _rel(o_mp[:2], o_oo[:2])
    rot_diff = abs(float(o_mp[2] - o_oo[2]))
    rot = rot_diff / max(abs(float(o_mp[2])), abs(float(o_oo[2])), 1e-300)
    a_holds = trans <= SAME and (rot <= SAME or rot_diff <= ROTATION_FLOOR)
    ratios = [abs(float(v_mp[i])) / abs(float(v_oo[i])) if v_oo[i] != 0 else None for i in (1, 2)]
    b_holds = all(r is not None and r <= MUCH_LESS for r in ratios)
    out: dict[str, Any] = {
        "a_object_same": {
            "mpcc": [float(x) for x in o_mp],
            "object_only": [float(x) for x in o_oo],
            "translation_relative_difference": trans,
            "rotation_difference_rad": rot_diff,
            "holds": bool(a_holds),
        },
        "b_vo_moves_less": {
            "mpcc": [float(x) for x in v_mp],
            "object_only": [float(x) for x in v_oo],
            "dy_ratio": ratios[0],
            "dphi_ratio": ratios[1],
            "holds": bool(b_holds),
        },
    }
    if clear is not None:
        out["c_link_clear"] = {
            "mpcc_min_clearance_m": clear[0],
            "object_only_min_clearance_m": clear[1],
            "holds": bool(clear[0] > 0 > clear[1]),
        }
    return out


def vo_link(scenario: Scenario) -> tuple[str, str] | None:
    """The first virtual object's name and its link's name (``arm/linkI``)."""
    if not scenario.virtual_objects:
        return None
    v = scenario.virtual_objects[0]
    return v.name, f"{v.arm}/link{v.link}"


def evaluate_claims(
    mpcc_run: SimulationResult, object_only_run: SimulationResult, vo: str, link: str
) -> dict[str, Any]:
    """Claims (a)–(c) at the end of two runs (``holds``: None when a run diverged)."""
    runs = (mpcc_run, object_only_run)
    if any(r.diverged for r in runs):
        return {"undetermined": "a run diverged", "holds": None}
    clear = [(r.info.get("link_clearances") or {}).get(link) for r in runs]
    result = judge_claims(
        (runs[0].object_displacement, runs[1].object_displacement),  # type: ignore[arg-type]
        (
            runs[0].virtual_object_displacements[vo],  # type: ignore[index]
            runs[1].virtual_object_displacements[vo],  # type: ignore[index]
        ),
        None if None in clear else (float(clear[0]), float(clear[1])),  # type: ignore[arg-type]
    )
    result["steady"] = {"mpcc": mpcc_run.steady, "object_only": object_only_run.steady}
    return result


def linear_claims(
    scenario: Scenario,
    system: DualArmSystem,
    mats: ChainMatrices,
    q0: Vector,
    mpcc_run: SimulationResult,
    object_only_run: SimulationResult,
    f_ext: tuple[float, ...],
    vo: str,
    link: str,
) -> dict[str, Any] | None:
    """Claims (a)–(c) in the linear model dX = C_true F at the full load (None when a
    stiffness leaves C_true unbounded). The clearance is that of the posture
    θ(0) + dθ, with dθ the linear joint displacement."""
    preds = [mpcc_run.prediction, object_only_run.prediction]
    if preds[0] is None or preds[1] is None:
        return None
    discs, _ = parse_obstacles(list(scenario.obstacles))
    names = [f"{a.name}/link{i + 1}" for a in scenario.arms for i in range(len(a.links))]
    F = np.zeros(mats.P.shape[0])
    F[-3:] = to_body_frame(f_ext, frame_angles(system, q0)["object"])
    clear = []
    for r in (mpcc_run, object_only_run):
        tc = true_compliance(mats, r.K_j)
        K = np.zeros((mats.P.shape[1],) * 2)
        K[: len(q0), : len(q0)] = r.K_j
        N = tc.N
        dz = N @ np.linalg.solve(N.T @ K @ N, N.T @ mats.P.T @ F)
        joints = [p[:, :2] for p in system.robot.chain_points(q0 + dz[: len(q0)])]
        c = link_clearances(joints, discs, 0.0) if discs else None
        clear.append(None if c is None else float(c[names.index(link)]))
    return judge_claims(
        (preds[0].object, preds[1].object),
        (preds[0].virtual_objects[vo], preds[1].virtual_objects[vo]),
        None if None in clear else (clear[0], clear[1]),  # type: ignore[arg-type]
    )
