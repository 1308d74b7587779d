r"""Modal analysis of the closed chain in MuJoCo's coordinates: time step and damping.

At a configuration, with M the joint-space inertia of every MuJoCo dof (arms, object,
passive grasp bodies), J the Jacobian of the equality (grasp) constraints and N an
orthonormal basis of its null space (the motions the grasp allows), the closed chain's
small motions z = N s obey

.. math:: M_r \ddot s + B_r \dot s + K_r s = N^T f, \qquad
          M_r = N^T M N,\ K_r = N^T K N,\ B_r = N^T B N,

with K = blkdiag(K_j, 0) (only the arm joints have springs). Its natural frequencies ω_i
(rad/s) solve :math:`K_r \phi = \omega^2 M_r \phi`. They set the time step (explicit springs
are stable for ω dt < 2) and the default damping: every mode critically damped,
:math:`B_r = M_r \Phi\,\mathrm{diag}(2\zeta\omega_i)\,\Phi^T M_r` with
:math:`\Phi^T M_r \Phi = I`, lifted to a joint-space B_j with :math:`N_\theta^T B_j N_\theta = B_r`
(N_θ: the arm-joint rows of N).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import scipy.linalg

from mpcc.control.damping import frequencies, lift_damping
from mpcc.linalg import null_space, sym
from mpcc.simulation.mjcf import MjLayout
from mpcc.types import Matrix, Vector

TIMESTEP_SAFETY = 0.3
"""ω_max·dt of the automatic time step (~21 steps per period of the stiffest mode). The
measured stability limit is ω_max·dt ≈ 0.44 for ``paper``'s K_j (its motions off the grasp
manifold are stiffer than ω_max), ≥ 2 for the others; see docs/simulation.md."""
STEP_RADIUS_TOL = 1e-6
"""The automatic time step is halved while the linearised step map's spectral radius
exceeds 1 + this (:func:`step_spectral_radius`)."""
MAX_TIMESTEP = 1e-3
"""Upper bound of the automatic time step, s."""
GEOMETRY_TOL = 0.01
"""rad: :class:`ModalDamping` refactors the inertia and the grasp's null space when a joint
has moved more than this since the last factorisation."""
STIFFNESS_RTOL = 0.01
""":class:`ModalDamping` keeps B_j while K_j stays within this (relative Frobenius norm) of
the K_j it was computed for: the modes' damping ratios then stay within about half of it."""


@dataclass(frozen=True)
class Modes:
    """Small-motion modes of the closed chain.

    Attributes:
        omega: Natural frequencies, ascending, rad/s, ``(d,)`` (0 for free modes).
        free: Which modes have no stiffness, ``(d,)`` bool.
        N: Allowed motions in MuJoCo dof coordinates, ``(nv, d)``.
        M_r: Reduced inertia ``(d, d)``.
        Phi: M_r-orthonormal mode shapes ``(d, d)``.
    """

    omega: Vector
    free: np.ndarray
    N: Matrix
    M_r: Matrix
    Phi: Matrix

    @property
    def omega_max(self) -> float:
        """Highest natural frequency, rad/s."""
        return float(self.omega.max(initial=0.0))

    @property
    def omega_min(self) -> float:
        """Lowest frequency of a resisted mode, rad/s (0 if every mode is free)."""
        resisted = self.omega[~self.free]
        return float(resisted.min()) if resisted.size else 0.0


def constraint_jacobian(model: mujoco.MjModel, data: mujoco.MjData) -> Matrix:
    """Rows of the equality constraints at ``data`` (after a forward pass), ``(k, nv)``."""
    n = int(data.nefc)
    J = np.asarray(data.efc_J).reshape(-1)[: n * model.nv].reshape(n, model.nv)
    rows = np.asarray(data.efc_type[:n]) == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    return J[rows].copy()


def full_inertia(model: mujoco.MjModel, data: mujoco.MjData) -> Matrix:
    """The dense joint-space inertia ``(nv, nv)`` (after a forward pass)."""
    M = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, M)  # MuJoCo 4 signature
    except TypeError:  # older releases: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(model, M, data.qM)
    return M


def joint_matrix(model: mujoco.MjModel, layout: MjLayout, A_j: Matrix) -> Matrix:
    """An arm-joint matrix ``(m, m)`` placed in MuJoCo's dof space ``(nv, nv)``."""
    out = np.zeros((model.nv, model.nv))
    out[np.ix_(layout.arm_dof, layout.arm_dof)] = A_j
    return out


def modes(model: mujoco.MjModel, data: mujoco.MjData, layout: MjLayout, K_j: Matrix) -> Modes:
    """The closed chain's modes at ``data.qpos`` for joint stiffness ``K_j`` ``(m, m)``."""
    mujoco.mj_forward(model, data)
    M = full_inertia(model, data)
    N = null_space(constraint_jacobian(model, data))
    M_r = sym(N.T @ M @ N)
    K_r = sym(N.T @ joint_matrix(model, layout, K_j) @ N)
    w2, Phi = scipy.linalg.eigh(K_r, M_r)
    omega, free = frequencies(w2)
    return Modes(omega, free, N, M_r, Phi)


def step_spectral_radius(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Spectral radius of MuJoCo's one-step map linearised at ``data``'s state (centred
    finite differences): > 1 means the discrete closed loop is unstable there. Free modes
    give 1; finite-difference noise is ~1e-8."""
    A = np.zeros((2 * model.nv + model.na, 2 * model.nv + model.na))
    mujoco.mjd_transitionFD(model, data, 1e-7, 1, A, None, None, None)
    return float(np.abs(np.linalg.eigvals(A)).max())


def stable_timestep(m: Modes) -> float:
    """The automatic time step: ``min(MAX_TIMESTEP, TIMESTEP_SAFETY / ω_max)``, s."""
    if m.omega_max <= 0:
        return MAX_TIMESTEP
    return min(MAX_TIMESTEP, TIMESTEP_SAFETY / m.omega_max)


def modal_damping(m: Modes, layout: MjLayout, ratio: float = 1.0) -> Matrix:
    """Joint damping B_j ``(m, m)``, N·m·s/rad, giving every mode the damping ratio ``ratio``.

    Free modes get the damping of a mode at the lowest resisted frequency, so B_j is
    positive definite on every allowed motion (the paper's B_j is non-singular). The
    joint motions the grasp forbids get a small positive damping too.
    """
    N_t = m.N[layout.arm_dof]
    pinv = np.linalg.pinv(N_t)
    return lift_damping(
        m.M_r @ m.Phi, m.omega, m.free, pinv, np.eye(N_t.shape[0]) - N_t @ pinv, ratio
    )


class ModalDamping:
    """The ``modal`` B_j of a changing K_j (``recompute_stiffness``), cheaply.

    B_j depends on K_j and on the posture (through the inertia M and the grasp's null
    space N). K_j changes at every update, the posture slowly: the factorisation
    M_r = L Lᵀ, N and the lift pinv(N_θ) are kept until a joint has moved more than
    :data:`GEOMETRY_TOL` from where they were computed; each call then only solves the
    standard symmetric eigenproblem L⁻¹ K_r L⁻ᵀ v = ω² v (Φ = L⁻ᵀ V, M_r Φ = L V), the same
    modes as :func:`modes` at that posture. B_j itself is kept while K_j stays within
    :data:`STIFFNESS_RTOL` of the K_j it was computed for and the posture within
    :data:`GEOMETRY_TOL` (every mode's damping ratio then stays within ~0.5 % of ζ), so a
    steady posture costs nothing.

    Args:
        model, data: The simulation (``data`` is read, at its current state).
        layout: Its index map.
        ratio: The damping ratio ζ.
    """

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, layout: MjLayout, ratio: float
    ) -> None:
        self.model, self.data, self.layout, self.ratio = model, data, layout, ratio
        self.factorisations = 0
        self.evaluations = 0
        self._theta: Vector | None = None
        self._K: Matrix | None = None
        self._B: Matrix | None = None

    def _factor(self) -> None:
        model, data, layout = self.model, self.data, self.layout
        mujoco.mj_forward(model, data)
        N = null_space(constraint_jacobian(model, data))
        M_r = sym(N.T @ full_inertia(model, data) @ N)
        self._L = np.linalg.cholesky(M_r)
        self._Linv = scipy.linalg.solve_triangular(self._L, np.eye(len(M_r)), lower=True)
        self._N_t = N[layout.arm_dof]
        self._pinv = np.linalg.pinv(self._N_t)
        self._complement = np.eye(len(self._N_t)) - self._N_t @ self._pinv
        self._theta = np.array(data.qpos[layout.arm_qpos], dtype=float)
        self.factorisations += 1

    def __call__(self, K_j: Matrix) -> Matrix:
        """B_j ``(m, m)``, N·m·s/rad, for K_j ``(m, m)``, N·m/rad, at the current posture."""
        theta = self.data.qpos[self.layout.arm_qpos]
        if self._theta is None or float(np.abs(theta - self._theta).max()) > GEOMETRY_TOL:
            self._factor()
        elif self._K is not None and self._B is not None:
            change = float(np.linalg.norm(K_j - self._K)) / float(np.linalg.norm(self._K))
            if change <= STIFFNESS_RTOL:
                return self._B
        self._K = np.array(K_j, dtype=float)
        self._B = self._damping(self._K)
        self.evaluations += 1
        return self._B

    def _damping(self, K_j: Matrix) -> Matrix:
        K_r = self._N_t.T @ K_j @ self._N_t
        w2, V = np.linalg.eigh(sym(self._Linv @ K_r @ self._Linv.T))
        omega, free = frequencies(w2)
        return lift_damping(self._L @ V, omega, free, self._pinv, self._complement, self.ratio)
