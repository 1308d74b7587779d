r"""The linear prediction of a spatial run: dX = C_true F.

The loads are world-axes wrenches at the object's origin and the virtual objects' points;
C_true (:func:`mpcc.analysis.compliance.true_compliance`) takes each in its own body's
frame at t = 0, so F = [R0ᵀf; R0ᵀm] per body, and dX comes out in the same frames, the
convention the simulation records displacements in (:mod:`.probe`).

Gravity is not in C_true: with gravity on, the arms' weight is compensated exactly, but
the object's weight (carried by the feed-forward τ_o) adds a geometric stiffness that
C_true does not see. With a weight, C is therefore the *tangent* compliance at θ_r under
the weight (:mod:`mpcc.analysis.spatial_statics`, basis ``"tangent (weight)"``), and
C_true only when that equilibrium is not found or not stable. The step responses
(:mod:`mpcc.simulation.step_response`) take the same equilibrium's tangent stiffness on the
allowed motions (:func:`weight_tangent_stiffness`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mpcc.analysis.prediction import body_rotations, linear_prediction, wrench_to_body
from mpcc.analysis.spatial_statics import SpatialLoad, SpatialStatics
from mpcc.errors import MpccError
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.simulation.prediction import Prediction
from mpcc.types import Matrix, Vector


def load_vector(
    system: DualArmSystem, mats: ChainMatrices, q: Vector, loads: dict[str, tuple[float, ...]]
) -> Vector:
    """F ``(nl,)``: each point's world wrench in its own frame at ``q``, block order."""
    rot = body_rotations(system, q)
    return np.concatenate(
        [wrench_to_body(np.asarray(loads.get(p, np.zeros(6)), float), rot[p]) for p in mats.points]
    )


def _weight_equilibrium(
    system: DualArmSystem, q: Vector, K_j: Matrix, mass: float, gravity: Vector
) -> tuple[SpatialStatics, Any] | None:
    """The statics under the object's weight with τ_o, and its equilibrium from θ_r; None
    when it is not found."""
    load = SpatialLoad(
        object=np.zeros(6), object_mass=float(mass), gravity=np.asarray(gravity, dtype=float)
    )
    st = SpatialStatics(system, q, K_j, load)
    try:
        return st, st.solve(st.z_ref.copy())
    except MpccError:
        return None


def weight_tangent_compliance(
    system: DualArmSystem, q: Vector, K_j: Matrix, mass: float, gravity: Vector
) -> Matrix | None:
    """C_tan ``(nl, nl)`` at θ_r = ``q`` under the object's weight ``mass`` (kg) ×
    ``gravity`` (m/s², world axes), with the feed-forward τ_o that carries it; None when
    the loaded equilibrium is not found or not stable."""
    found = _weight_equilibrium(system, q, K_j, mass, gravity)
    if found is None:
        return None
    try:
        return np.asarray(found[0].tangent_compliance(found[1]), dtype=float)
    except MpccError:
        return None


def weight_tangent_stiffness(
    system: DualArmSystem, q: Vector, K_j: Matrix, mass: float, gravity: Vector, N: Matrix
) -> Matrix | None:
    r"""The tangent stiffness on the allowed motions under the object's weight (as
    :func:`weight_tangent_compliance`), in the basis N ``(m + l, d)`` of z = [θ; X_o]
    (:func:`mpcc.analysis.compliance.allowed_motions`): ``(d, d)``, N·m/rad.

    The statics' own basis N_s of its coordinates spans the same joint motions (the
    grasp ties the object to the tips), so with :math:`T = (N_s^\theta)^+N^\theta`,
    :math:`K_r = T^TN_s^T\nabla^2\mathcal L\,N_sT` (K_j plus the weight's geometric
    stiffness). None when the loaded equilibrium is not found, or its joint motions are
    not those of N (relative mismatch above 1e-8).
    """
    found = _weight_equilibrium(system, q, K_j, mass, gravity)
    if found is None:
        return None
    st, eq = found
    m = K_j.shape[0]
    N_s = st.allowed_motions(eq.z)
    T = np.linalg.pinv(N_s[:m]) @ N[:m]
    if np.linalg.norm(N_s[:m] @ T - N[:m]) > 1e-8 * np.linalg.norm(N[:m]):
        return None
    H = st.lagrangian_hessian(eq.z, eq.contact_forces)
    return np.asarray(T.T @ N_s.T @ H @ N_s @ T, dtype=float)


def spatial_prediction(
    system: DualArmSystem,
    mats: ChainMatrices,
    q: Vector,
    K_j: Matrix,
    loads: dict[str, tuple[float, ...]],
    *,
    weight: tuple[float, Vector] | None = None,
    allow_free_modes: bool = False,
) -> Prediction | None:
    """dX = C F per point (own frame at ``q``, m and rad); None when C_true is unbounded.

    Args:
        system: The full system (every virtual object), closed at ``q``.
        mats: ``system.matrices(q)``.
        K_j: ``(m, m)`` N·m/rad.
        loads: Point → world wrench [fx, fy, fz, mx, my, mz] (N, N·m).
        weight: The object's (mass kg, gravity ``(3,)`` m/s²): predict with the tangent
            compliance under that weight (C_true when the weight is zero or the tangent
            compliance unavailable).
        allow_free_modes: Use the compliance over the resisted motions when the free
            modes leave every point still.
    """
    if weight is not None and weight[0] * float(np.linalg.norm(weight[1])) > 0:
        C_tan = weight_tangent_compliance(system, q, K_j, *weight)
        if C_tan is not None:
            dX = C_tan @ load_vector(system, mats, q, loads)
            return _blocks(mats, dX, "tangent (weight)")
    return linear_prediction(
        system, mats, q, K_j, loads, allow_free_modes=allow_free_modes, object_in_world=False
    )


def _blocks(mats: ChainMatrices, dX: Vector, basis: str) -> Prediction:
    l = mats.task_dim
    blocks = {p: dX[i * l : (i + 1) * l] for i, p in enumerate(mats.points)}
    return Prediction(blocks.pop("object"), blocks, basis)
