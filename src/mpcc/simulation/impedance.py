r"""The joint servo τ = K_j (θ(0) − θ) − B_j θ̇ (the paper's eq. 51) as MuJoCo fixed tendons.

A symmetric matrix is a sum of rank-one terms, :math:`K_j = \sum_i \lambda_i u_i u_i^T`
(its eigen-decomposition). A fixed tendon with joint coefficients :math:`u_i` has length
:math:`L_i = u_i^T\theta`; with stiffness :math:`\lambda_i` and spring length
:math:`u_i^T\theta(0)` MuJoCo applies the joint torque
:math:`-u_i\lambda_i(L_i - L_{i,0}) = -\lambda_i u_i u_i^T(\theta - \theta(0))`, and the sum
over i is exactly :math:`K_j(\theta(0) - \theta)`. When K_j is positive definite (as
``exact``'s) its Cholesky factor :math:`K_j = L L^T = \sum_i l_i l_i^T` does the same with
unit stiffnesses and coefficients :math:`l_i` (the columns of L), one compiled call
(:func:`~mpcc.simulation.loop_kernels.write_stiffness_terms`, ~1.4 µs, against ~12 µs for an
eigendecomposition). Damping tendons do the same for B_j.
MuJoCo integrates these passive forces natively (the damping implicitly with the
``implicitfast`` integrator). The model carries 2m tendons (m for K_j, m for B_j) whose
coefficients are set at run time, so the stiffness can be recomputed while simulating.

The slow alternative, :func:`servo_torque`, is the same law evaluated in Python each step
(explicit), written into ``qfrc_applied``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mpcc.linalg import sym
from mpcc.simulation.loop_kernels import write_stiffness_terms
from mpcc.simulation.mjcf import MjLayout
from mpcc.types import Matrix, Vector


def rank_one_terms(A: Matrix) -> tuple[Vector, Matrix]:
    """Eigenvalues ``(m,)`` and unit eigenvectors (columns, ``(m, m)``) of symmetric ``A``."""
    w, U = np.linalg.eigh(sym(np.asarray(A, dtype=float)))
    return w, U


class ServoTendons:
    """Writes K_j and B_j into a model's 2m servo tendons, vectorised.

    The tendons' coefficient slots (``wrap_prm``) are indexed once; each :meth:`set`
    writes K_j's rank-one terms, and B_j's only when B_j changed since the last call
    (the recomputed modal damping keeps B_j while K_j barely changes);
    :meth:`set_stiffness` writes K_j's alone (``recompute_stiffness`` with B_j fixed).

    Args:
        model: The model (tendon i < m carries stiffness term i of K_j, tendon m + i
            damping term i of B_j; coefficients in scenario joint order).
        layout: Its index map.
        theta0: The servo's rest posture θ(0) ``(m,)``, rad.
    """

    def __init__(self, model: mujoco.MjModel, layout: MjLayout, theta0: Vector) -> None:
        m = len(layout.arm_dof)
        self.model, self.m = model, m
        self.theta0 = np.asarray(theta0, dtype=float).copy()
        adr = np.asarray(model.tendon_adr[: 2 * m], dtype=int)
        self._slots = adr[:, None] + np.arange(m)[None, :]  # (2m, m) into wrap_prm
        # the model's arrays (views of its memory, fetched once: each fetch costs ~1 µs)
        self._prm, self._k = model.wrap_prm, model.tendon_stiffness
        self._b, self._rest = model.tendon_damping, model.tendon_lengthspring
        self._B: Matrix | None = None
        self._sym, self._L = np.zeros((m, m)), np.zeros((m, m))  # scratch

    def set_stiffness(self, K_j: Matrix) -> None:
        """Write K_j ``(m, m)``, N·m/rad (its symmetric part), keeping B_j's terms.

        K_j's terms are its Cholesky factor's columns with unit stiffness when K_j is
        positive definite, else its eigenvectors with the eigenvalues as stiffnesses."""
        m, K = self.m, np.asarray(K_j, dtype=float)
        if write_stiffness_terms(
            K, self.theta0, self._slots[:m], self._prm, self._k, self._b, self._rest,
            self._sym, self._L,
        ):  # fmt: skip
            return  # the Cholesky terms, one compiled call
        lam, U = np.linalg.eigh(sym(K))  # indefinite or singular: the eigen split
        self._prm[self._slots[:m]] = U.T
        self._k[:m] = lam
        self._b[:m] = 0.0
        self._rest[:m] = (U.T @ self.theta0)[:, None]

    def set(self, K_j: Matrix, B_j: Matrix) -> None:
        """Write K_j (N·m/rad) and B_j (N·m·s/rad), both ``(m, m)``; B_j's terms only if B_j
        differs from the last one written."""
        self.set_stiffness(K_j)
        if self._B is not None and (B_j is self._B or np.array_equal(B_j, self._B)):
            return
        m = self.m
        mu, V = rank_one_terms(B_j)
        self._prm[self._slots[m:]] = V.T
        self._k[m : 2 * m] = 0.0
        self._b[m : 2 * m] = mu
        self._rest[m : 2 * m] = (V.T @ self.theta0)[:, None]
        self._B = np.array(B_j, dtype=float)


def set_servo_tendons(
    model: mujoco.MjModel, layout: MjLayout, K_j: Matrix, B_j: Matrix, theta0: Vector
) -> None:
    """Write K_j (N·m/rad) and B_j (N·m·s/rad), both ``(m, m)``, into the model's tendons.

    Tendon i < m carries stiffness term i of K_j; tendon m + i damping term i of B_j.
    The joint coefficients of every tendon are laid out in scenario joint order. (One
    call of :meth:`ServoTendons.set`; keep a :class:`ServoTendons` to update often.)
    """
    ServoTendons(model, layout, theta0).set(K_j, B_j)


def servo_torque(K_j: Matrix, B_j: Matrix, theta0: Vector, theta: Vector, dtheta: Vector) -> Vector:
    """τ = K_j (θ(0) − θ) − B_j θ̇, N·m, ``(m,)``."""
    return np.asarray(K_j @ (theta0 - theta) - B_j @ dtheta, dtype=float)


def clear_servo_tendons(model: mujoco.MjModel) -> None:
    """Zero every tendon's stiffness and damping (for the callback controller)."""
    model.tendon_stiffness[:] = 0.0
    model.tendon_damping[:] = 0.0
