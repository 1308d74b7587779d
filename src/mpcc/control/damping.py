r"""The controller's default joint damping B_j: every mode of the closed chain damped.

At the reference posture, with z = [θ; X_o], N an orthonormal basis of the motions the
grasp allows (:func:`mpcc.analysis.compliance.allowed_motions`), the inertia
:math:`M_z = \mathrm{blkdiag}(M_{arms}(\theta), \mathrm{diag}(m_o, m_o, I_o))` (the arms'
joint-space inertia from Pinocchio's CRBA, the object's mass and inertia about its frame
origin, its centre of mass) and :math:`K = \mathrm{blkdiag}(K_j, 0)`, the closed chain's
small motions z = N s obey :math:`M_r\ddot s + B_r\dot s + K_r s = 0` with
:math:`M_r = N^TM_zN`, :math:`K_r = N^TKN`. Its modes :math:`K_r\phi = \omega^2M_r\phi`
(:math:`\Phi^TM_r\Phi = I`) are all given the damping ratio ζ:

.. math:: B_r = M_r\Phi\,\mathrm{diag}(2\zeta\omega_i)\,\Phi^TM_r ,

and :math:`B_j` is the joint matrix with :math:`N_\theta^TB_jN_\theta = B_r` (N_θ: the joint
rows of N; its pseudo-inverse lifts it), plus a small positive damping (1e-3 of the
largest eigenvalue) on the joint motions the grasp forbids, so that B_j is positive
definite. Free modes (a singular K_j, as the paper's) get the damping of the slowest
resisted mode. This is the ``modal`` damping of the simulator
(:func:`mpcc.simulation.dynamics.modal_damping`), computed from the scenario's inertias
without MuJoCo.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from mpcc.analysis.apparent_inertia import chain_inertia as chain_inertia
from mpcc.analysis.compliance import allowed_motions
from mpcc.errors import MethodError
from mpcc.linalg import sym
from mpcc.methods.impedance import point_impedance
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.scenario.schema import Scenario
from mpcc.scenario.spatial import SpatialScenario
from mpcc.types import Matrix, Vector

FREE_MODE_RTOL = 1e-9
"""A mode counts as free when ω² ≤ this × the largest ω²."""


def frequencies(w2: Vector) -> tuple[Vector, np.ndarray]:
    """Natural frequencies ω ``(n,)`` rad/s from the eigenvalues ω² of K_r φ = ω² M_r φ,
    and which modes are free (ω² ≤ :data:`FREE_MODE_RTOL` × the largest; their ω is 0)."""
    top = max(float(np.abs(w2).max(initial=0.0)), 1e-300)
    free = np.abs(w2) <= FREE_MODE_RTOL * top
    return np.where(free, 0.0, np.sqrt(np.clip(w2, 0.0, None))), free


def modal_damping(M_z: Matrix, mats: ChainMatrices, K_j: Matrix, ratio: float = 1.0) -> Matrix:
    """B_j ``(m, m)``, N·m·s/rad, giving every closed-chain mode the damping ratio ``ratio``.

    Args:
        M_z: Inertia of z = [θ; X_o] ``(m + l, m + l)`` (:func:`chain_inertia`).
        mats: The chain's matrices at the posture.
        K_j: Joint stiffness ``(m, m)``, N·m/rad.
        ratio: Damping ratio ζ (1: critical).
    """
    m = mats.n_joints
    N = allowed_motions(mats)
    M_r = sym(N.T @ M_z @ N)
    K = np.zeros_like(M_z)
    K[:m, :m] = sym(np.asarray(K_j, dtype=float))
    K_r = sym(N.T @ K @ N)
    w2, Phi = scipy.linalg.eigh(K_r, M_r)
    omega, free = frequencies(w2)
    N_t = N[:m]
    pinv: Matrix = np.asarray(np.linalg.pinv(N_t), dtype=float)
    return lift_damping(M_r @ Phi, omega, free, pinv, np.eye(m) - N_t @ pinv, ratio)


def lift_damping(
    MPhi: Matrix, omega: Vector, free: np.ndarray, pinv: Matrix, complement: Matrix, ratio: float
) -> Matrix:
    """B_j ``(m, m)`` from the closed chain's modes: B_r = M_r Φ diag(2ζω) Φᵀ M_r lifted to
    the joints through ``pinv`` = N_θ⁺, plus 1e-3 of its largest eigenvalue on
    ``complement`` = I − N_θN_θ⁺ (the motions the grasp forbids); free modes get the lowest
    resisted ω (at least 1e-3 rad/s).

    Args:
        MPhi: M_r Φ ``(n, n)`` (Φᵀ M_r Φ = I).
        omega: The modes' ω ``(n,)``, rad/s.
        free: ``(n,)`` True for the free modes.
        pinv: N_θ⁺ ``(n, m)``.
        complement: I − N_θ N_θ⁺ ``(m, m)``.
        ratio: Damping ratio ζ.
    """
    resisted = omega[~free]
    w_min = float(resisted.min()) if resisted.size else 0.0
    omega = np.where(free, max(w_min, 1e-3), omega)
    B_r = sym((MPhi * (2.0 * ratio * omega)) @ MPhi.T)
    B_j = sym(pinv.T @ B_r @ pinv)
    floor = 1e-3 * float(np.linalg.eigvalsh(B_j).max(initial=0.0))
    return sym(B_j + floor * complement)


def initial_damping(
    scenario: Scenario | SpatialScenario,
    system: DualArmSystem,
    mats: ChainMatrices,
    q0: Vector,
    C_star: Matrix,
    weights: tuple[float, ...],
    damping: Any,
    damping_ratio: float | None,
) -> Any:
    """The B_j a controller starts with: its ``damping=`` when given, else the one
    synthesised for the scenario's top-level ``damping`` key at q0 (D* at the points,
    :mod:`mpcc.methods.damping_synthesis`), else ``"modal"``.

    Raises:
        MethodError: ``damping=`` or ``damping_ratio=`` given for a scenario with the
            ``damping`` key (one line naming both).
    """
    if scenario.damping is None:
        return "modal" if damping is None else damping
    given = [
        f"{k}="
        for k, v in (("damping", damping), ("damping_ratio", damping_ratio))
        if v is not None
    ]
    if given:
        raise MethodError(
            f"the scenario's top-level damping key sets the damping at its points and the "
            f"controller's {given[0]} sets B_j: give one, not both",
            field="damping",
        )
    imp = point_impedance(scenario, system, q0, mats, C_star, weights)
    assert imp.damping is not None  # the scenario has the key
    return imp.damping.B_j
