r"""The linear prediction of a run: dX = C_true F (``docs/scenario.md``).

The loads of a run are world-axis wrenches at the object's origin and at the virtual
objects' points ([fx, fy, m] planar, [fx, fy, fz, mx, my, mz] spatial); C_true takes each
in its own body's frame, so they are rotated into the object frame and the virtual
objects' frames at t = 0 first (F = [R₀ᵀf; R₀ᵀm], the planar moment unchanged). The
predicted object displacement is rotated back to world axes (as the simulation reports
it); the virtual objects' stay in their own frames at t = 0.

The prediction always uses the full scenario (every virtual object), also for an
object-only stiffness: the virtual objects' displacement is then what that stiffness
gives them, which is what the object-only baseline is compared on.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mpcc.analysis.compliance import true_compliance
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.models.task_space import planar_angle, rot2
from mpcc.types import Matrix, Vector


def frame_angles(system: DualArmSystem, q: Vector) -> dict[str, float]:
    """World angle (rad) of each controlled body's frame at ``q``: virtual objects, object."""
    out = {}
    for v in system.virtual_objects:
        R = system.robot.placement(q, v.frame).rotation
        out[v.name] = planar_angle(R)
    R = system.object_pose.rotation
    out["object"] = planar_angle(R)
    return out


def body_rotations(system: DualArmSystem, q: Vector) -> dict[str, Matrix]:
    """World rotation ``(3, 3)`` of each controlled body's frame at ``q``: VOs, object."""
    out = {
        v.name: np.asarray(system.robot.placement(q, v.frame).rotation)
        for v in system.virtual_objects
    }
    out["object"] = np.asarray(system.object_pose.rotation)
    return out


def wrench_to_body(wrench: Vector | Sequence[float], R: Matrix) -> Vector:
    """A world wrench to a body frame of world rotation ``R`` ``(3, 3)``.

    ``[fx, fy, m]`` (planar: the xy block of R turns the force, the moment about z stays)
    or ``[fx, fy, fz, mx, my, mz]`` (spatial: Rᵀ turns both), N and N·m.
    """
    w = np.asarray(wrench, dtype=float)
    if w.size == 3:
        return np.concatenate([R[:2, :2].T @ w[:2], w[2:]])
    return np.concatenate([R.T @ w[:3], R.T @ w[3:]])


def wrench_to_world(d: Vector, R: Matrix) -> Vector:
    """A body-frame displacement (or wrench) back to world axes (inverse of
    :func:`wrench_to_body`)."""
    x = np.asarray(d, dtype=float)
    if x.size == 3:
        return np.concatenate([R[:2, :2] @ x[:2], x[2:]])
    return np.concatenate([R @ x[:3], R @ x[3:]])


def to_body_frame(wrench: Vector | tuple[float, ...], angle: float) -> Vector:
    """A planar wrench [fx, fy, m] from world axes to a frame at ``angle`` (rad)."""
    w = np.asarray(wrench, dtype=float)
    return np.concatenate([rot2(angle).T @ w[:2], w[2:]])


@dataclass(frozen=True)
class Prediction:
    """Linear displacements of the controlled points.

    Attributes:
        object: Object displacement [dx, dy, dphi], world axes (m, m, rad).
        virtual_objects: Name → [dx, dy, dphi] in that virtual object's frame at t = 0.
        basis: ``"C_true"``; or ``"resisted modes"`` when K_j leaves free modes that no
            controlled point sees (the compliance over the resisted motions is used).
    """

    object: Vector
    virtual_objects: dict[str, Vector]
    basis: str


def linear_prediction(
    system: DualArmSystem,
    mats: ChainMatrices,
    q: Vector,
    K_j: Matrix,
    loads: Mapping[str, Sequence[float]],
    *,
    allow_free_modes: bool = False,
    object_in_world: bool = True,
) -> Prediction | None:
    """dX = C F for ``loads`` (point name → world wrench); None when C_true is unbounded.

    Planar and spatial alike (l = 3 or 6 numbers per wrench).

    Args:
        system: The full system (every virtual object), closed at ``q``.
        mats: ``system.matrices(q)``.
        K_j: Joint stiffness ``(m, m)``, N·m/rad.
        allow_free_modes: When K_j has free modes that leave every point still, predict
            with the compliance over the resisted motions instead of returning None.
        object_in_world: Give the object's displacement in world axes (the planar
            simulator's convention) rather than in its own frame at ``q`` (the spatial one's).
    """
    l = mats.task_dim
    tc = true_compliance(mats, K_j)
    C, basis = tc.C, "C_true"
    if C is None and allow_free_modes and tc.C_stiff is not None:
        C, basis = tc.C_stiff, "resisted modes"
    if C is None:
        return None
    rot = body_rotations(system, q)
    F = np.concatenate([wrench_to_body(loads.get(p, np.zeros(l)), rot[p]) for p in mats.points])
    dX = C @ F
    blocks = {p: dX[i * l : (i + 1) * l] for i, p in enumerate(mats.points)}
    obj = blocks.pop("object")
    return Prediction(
        wrench_to_world(obj, rot["object"]) if object_in_world else obj, blocks, basis
    )
