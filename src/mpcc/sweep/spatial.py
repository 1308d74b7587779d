r"""Spatial sweeps: the object moved in 6-D, the chain re-closed by the library's
bounded inverse kinematics (:func:`mpcc.models.closure.close_chain`) and each method's
K_j analysed with the library's models (Pinocchio), one sample after another.

A sample's object pose is :math:`p = p_0 + \delta p` and :math:`R = \exp(\delta r)\,R_0`
(the offset rotation vector :math:`\delta r`, rad, in world axes about the object's
origin), stored as ``pose_0`` … ``pose_5`` = ``[x, y, z, rx, ry, rz]`` in the convention
of ``object.pose`` (position, m; rotation vector, rad). The closure brings every tip onto
its grasp point within the URDF's joint limits (tips' positions only, as the library's
closure does), from the starts of :func:`mpcc.sweep.seeds.start_postures` (perturbed
starts clipped into the limits); the kept one follows ``closure.keep``. The figures are
those of the planar sweep (:data:`mpcc.sweep.evaluate.FIELDS`), from
:meth:`mpcc.methods.Method.synthesize` and :func:`mpcc.analysis.compliance.true_compliance`.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, cast

import numpy as np
import pinocchio as pin

from mpcc.analysis.compliance import true_compliance
from mpcc.analysis.joint_torques import AT_EQUILIBRIUM, joint_torques
from mpcc.analysis.spatial_statics import SpatialLoad
from mpcc.errors import MpccError
from mpcc.methods import Problem, get_method
from mpcc.models.closure import close_chain
from mpcc.models.ik import position_limits
from mpcc.scenario.load import load_any_scenario
from mpcc.solve import (
    declared_load,
    desired_compliance,
    joint_names,
    prepare,
    priority_weights,
    scenario_method_options,
)
from mpcc.sweep.closure import closure_columns, wrapped_distance
from mpcc.sweep.evaluate import FIELDS, REALISED_RTOL
from mpcc.sweep.seeds import start_postures
from mpcc.sweep.spec import SweepError, SweepSpec

L = 6
"""A spatial block's size (task dimension)."""


class SpatialContext:
    """A spatial spec's scenario prepared once per process: the system, its closed
    posture, C*, the methods."""

    def __init__(self, spec: SweepSpec) -> None:
        for key in ("virtual_object_offsets", "contacts"):
            if getattr(spec.vary, key):
                raise SweepError("planar scenarios only", field=f"vary.{key}")
        sc = load_any_scenario(spec.scenario)
        self.system, closure, mats = prepare(sc)
        self.q0 = np.asarray(closure.q, dtype=float)
        self.points = list(mats.points)
        self.C0 = desired_compliance(sc, self.points)
        self.weights = priority_weights(sc, self.points)
        self.scenario = sc
        self.solvers: dict[str, Any] = {
            m: get_method(m, **scenario_method_options(sc, m)) for m in spec.methods
        }
        self.limits = position_limits(self.system.robot)
        self.joints = joint_names(sc)
        pose0 = self.system.object_pose
        self.p0, self.R0 = pose0.translation.copy(), pose0.rotation.copy()
        for name in spec.vary.compliance_blocks:
            if name not in self.points:
                raise SweepError(
                    f"no such point; the points are {', '.join(self.points)}",
                    field=f"vary.compliance_blocks.{name}",
                )

    def C_star(self, scale: float, blocks: dict[str, float]) -> np.ndarray:
        """C* scaled as :meth:`mpcc.sweep.context.Context.C_star` (6 × 6 blocks)."""
        d = np.ones(self.C0.shape[0])
        for name, factor in blocks.items():
            i = self.points.index(name)
            d[L * i : L * i + L] = np.sqrt(factor)
        return scale * (d[:, None] * self.C0 * d[None, :])

    def placement(self, offset: np.ndarray) -> pin.SE3:
        """The object's placement at an offset ``[dx, dy, dz, drx, dry, drz]``."""
        R = np.asarray(pin.exp3(np.asarray(offset[3:], dtype=float))) @ self.R0
        return pin.SE3(R, self.p0 + offset[:3])


@functools.lru_cache(maxsize=8)
def spatial_context(spec_json: str) -> SpatialContext:
    """The :class:`SpatialContext` of a spec, once per process."""
    return SpatialContext(SweepSpec.model_validate_json(spec_json))


def _close_one(ctx: SpatialContext, pose: pin.SE3, start: np.ndarray) -> np.ndarray | None:
    """The closed posture ``(m,)`` from ``start``, or None where the library cannot close
    it within the limits."""
    try:
        closure = close_chain(ctx.system.robot, start, pose, ctx.system.grasps, limits=ctx.limits)
    except MpccError:
        return None
    return np.asarray(closure.q, dtype=float)


def close_sample(
    spec: SweepSpec, ctx: SpatialContext, pose: pin.SE3, pose_index: int
) -> tuple[np.ndarray, bool, int, np.ndarray, int]:
    """``(q, closed, start, start_q, starts_closed)`` of one sample (the kept start by
    ``closure.keep``; the first start's posture where none closed)."""
    cl = spec.closure
    lo, hi = ctx.limits.lower, ctx.limits.upper
    best = (ctx.q0.copy(), False, 0, ctx.q0.copy(), np.inf)
    count = 0
    for k in range(cl.starts):
        start = start_postures(ctx.q0, np.array([pose_index]), k, cl.spread, cl.seed)[0]
        start = np.clip(start, lo, hi) if k > 0 else start
        q = _close_one(ctx, pose, start)
        if q is None:
            continue
        count += 1
        dist = float(wrapped_distance(q[None], ctx.q0)[0])
        if not best[1] or (cl.keep == "nearest" and dist < best[4]):
            best = (q, True, k, start, dist)
    return best[0], best[1], best[2], best[3], count


def torque_columns(ctx: SpatialContext, system: Any, q: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``[max |τ_i|/limit_i, at equilibrium (1/0), τ_0 … τ_{m-1}]`` (1, 1, N·m) under the
    declared load and gravity (:func:`mpcc.analysis.joint_torques.joint_torques`)."""
    load = cast(SpatialLoad, declared_load(ctx.scenario, system, q))
    jt = joint_torques(system, q, K, load, ctx.joints)
    return np.r_[float(np.max(jt.ratio)), float(jt.where == AT_EQUILIBRIUM), jt.torque]


def figures(
    ctx: SpatialContext, method: str, system: Any, mats: Any, q: np.ndarray, C: np.ndarray
) -> tuple[np.ndarray, np.ndarray | None]:
    """The method's :data:`FIELDS` at a closed posture (the chain's matrices ``mats``
    there) and its K_j ``(m, m)``; NaN figures and None where the synthesis fails."""
    out = np.array([0.0, 0.0, np.nan, np.nan, np.nan, 0.0])
    try:
        load = declared_load(ctx.scenario, system, q)  # world axes at this posture
        syn = ctx.solvers[method].synthesize(Problem(mats, C, ctx.weights, system, q, load))
    except MpccError:
        return out, None
    K = 0.5 * (syn.K_j + syn.K_j.T)
    if not np.all(np.isfinite(K)):
        return out, None
    w = np.linalg.eigvalsh(K)
    out[3], out[4] = w[0], w[-1]
    true = true_compliance(mats, K)
    out[5] = true.zero_stiffness_modes
    Cp = true.C_points
    if Cp is not None:
        out[1] = 1.0
        out[2] = max(
            np.linalg.norm(Cp[b : b + L, b : b + L] - C[b : b + L, b : b + L])
            / np.linalg.norm(C[b : b + L, b : b + L])
            for b in range(0, C.shape[0], L)
        )
    ok = bool(syn.details.get("realisable", False)) if method == "exact" else False
    if method == "paper":
        ok = Cp is not None and out[2] <= REALISED_RTOL
    out[0] = 1.0 if ok else 0.0
    return out, K


def _matrices(system: Any, q: np.ndarray) -> Any:
    """The chain's matrices at a closed posture, or None where the grasp check fails
    (its figures are then NaN)."""
    try:
        system.check_grasp(q)
        return system.matrices(q)
    except MpccError:
        return None


def spatial_rows(spec: SweepSpec, index: np.ndarray, params: dict[str, np.ndarray]) -> dict:
    """The columns of samples ``index`` of a spatial sweep (docs/sweeps.md)."""
    ctx = spatial_context(spec.model_dump_json())
    N, m = index.size, ctx.q0.size
    offsets = np.stack([params[f"offset_{a}"] for a in spec.pose_axes], axis=1)
    blocks = [p for p in ctx.points if f"compliance_scale_{p}" in params]
    Q, start_q = np.empty((N, m)), np.empty((N, m))
    closed = np.zeros(N, dtype=bool)
    start, n_closed = np.zeros(N, np.int64), np.zeros(N, np.int64)
    poses = np.empty((N, 6))
    res: dict[str, np.ndarray] = {method: np.empty((N, len(FIELDS))) for method in spec.methods}
    torque = "torque" in spec.extra_columns
    tau = {method: np.full((N, m + 2), np.nan) for method in spec.methods}
    for n in range(N):
        pose = ctx.placement(offsets[n])
        poses[n, :3], poses[n, 3:] = pose.translation, np.asarray(pin.log3(pose.rotation))
        Q[n], closed[n], start[n], start_q[n], n_closed[n] = close_sample(
            spec, ctx, pose, int(index[n] // spec.n_design)
        )
        system = dataclasses.replace(ctx.system, object_pose=pose)
        mats = _matrices(system, Q[n]) if closed[n] else None
        C = ctx.C_star(
            float(params["compliance_scale"][n]),
            {p: float(params[f"compliance_scale_{p}"][n]) for p in blocks},
        )
        for method in spec.methods:
            res[method][n], K = (
                figures(ctx, method, system, mats, Q[n], C)
                if mats is not None
                else (np.array([0.0, 0.0, np.nan, np.nan, np.nan, 0.0]), None)
            )
            if torque and K is not None:
                tau[method][n] = torque_columns(ctx, system, Q[n], K)
    cols: dict[str, Any] = closure_columns(
        spec.closure.starts, start, n_closed, start_q, Q, poses, closed
    )
    for method in spec.methods if torque else ():
        cols[f"{method}_torque_ratio_max"] = tau[method][:, 0]
        cols[f"{method}_torque_at_equilibrium"] = tau[method][:, 1] > 0.5
        cols.update({f"{method}_torque_{j}": tau[method][:, 2 + j] for j in range(m)})
    return {"cols": cols, "res": res}
