r"""Step responses of the controlled points: the linearised closed chain, and its measures.

**Prediction.** About the posture, on the allowed motions z = N s, the closed chain obeys

.. math:: M_r\ddot s + B_r\dot s + K_r s = N^T P_i^T F,

with :math:`M_r = N^TM_zN` (:mod:`mpcc.analysis.apparent_inertia`),
:math:`B_r = N^T\mathrm{blkdiag}(B_j,0)N`, :math:`K_r = N^T\mathrm{blkdiag}(K_j,0)N`, for a
step wrench F ``(l,)`` at point i in its body frame. The response of coordinate k of the
point, :math:`y = e_k^TP_iNs`, is a sum of modes (every point is coupled to the others and
to the self-motions through the inertia). Its *dominant* mode is the one with the largest
step residue, :math:`|c^Tv_j\,(V^{-1}z_\infty)_j|` with the state-space eigenvectors V.

**Desired.** The per-point model the user asked for, :math:`\Lambda_i\ddot x + D^*\dot x +
K^*x = F` (l-dimensional).

**Loaded equilibria.** About an equilibrium under a load (a spatial chain carrying the
object's weight through a feed-forward), :math:`K_r` is the tangent stiffness
:math:`N^T\nabla^2\mathcal L\,N` (K_j plus the load's geometric stiffness), passed as
``K_r``.

**Measures of a trace.** Final value, overshoot (peak beyond the final value over the
final value), 2 % settling time, and the natural frequency and damping ratio of the
second-order step response :math:`a\,h(t;\omega,\zeta)` fitted to the trace by least
squares — the same estimator for measured, predicted and desired traces.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.optimize

from mpcc.linalg import sym
from mpcc.types import Matrix, Vector

SETTLING_BAND = 0.02
"""The settling band, relative to the final value."""


class StepMetrics(NamedTuple):
    """Measures of one step response (SI: m or rad, s, rad/s).

    Attributes:
        final: Final value. overshoot: (peak − final)/final, ≥ 0.
        settling_time: Last time outside ±2 % of the final value, s.
        omega: Natural frequency of the fitted second-order response, rad/s.
        zeta: Its damping ratio.
        fit_residual: RMS residual of that fit over |final|.
    """

    final: float
    overshoot: float
    settling_time: float
    omega: float
    zeta: float
    fit_residual: float


class LinearStep(NamedTuple):
    """A linear model's step response.

    Attributes:
        y: The response at the given times ``(k,)``.
        final: Its steady value.
        omega: Natural frequency |λ| of the dominant mode, rad/s.
        zeta: Its damping ratio −Re λ/|λ|.
    """

    y: Vector
    final: float
    omega: float
    zeta: float


def linear_step(M: Matrix, B: Matrix, K: Matrix, g: Vector, c: Vector, t: Vector) -> LinearStep:
    """Step response c·x(t) of M ẍ + B ẋ + K x = g (x(0) = ẋ(0) = 0), M, B, K ``(n, n)``
    with M, K positive definite, at times ``t`` ``(k,)``."""
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ B]])
    x_inf = np.linalg.solve(K, g)
    z_inf = np.concatenate([x_inf, np.zeros(n)])
    lam, V = scipy.linalg.eig(A)
    w = np.linalg.solve(V, -z_inf)  # z(t) = z_inf + V e^{λt} w
    cz = np.concatenate([c, np.zeros(n)]) @ V
    residue = cz * w
    y = float(c @ x_inf) + np.real(np.exp(np.outer(t, lam)) @ residue)
    j = int(np.argmax(np.abs(residue)))
    mag = float(np.abs(lam[j]))
    return LinearStep(y, float(c @ x_inf), mag, float(-lam[j].real / mag))


def closed_chain_step(
    P_i: Matrix,
    N: Matrix,
    M_r: Matrix,
    K_j: Matrix,
    B_j: Matrix,
    F: Vector,
    axis: int,
    t: Vector,
    K_r: Matrix | None = None,
) -> LinearStep:
    """The full linearised closed chain's response of coordinate ``axis`` of a point to a
    step wrench F ``(l,)`` there (point rows P_i ``(l, m + l)``, allowed motions N
    ``(m + l, d)``, M_r ``(d, d)``, joint K_j and B_j ``(m, m)``).

    Args:
        K_r: The stiffness on the allowed motions ``(d, d)`` in the basis N, when it is
            not :math:`N^TK_jN` (a loaded equilibrium adds the load's geometric
            stiffness); ``None``: :math:`N^TK_jN`.
    """
    m = K_j.shape[0]
    Nt = N[:m]
    PN = P_i @ N
    K = sym(Nt.T @ K_j @ Nt) if K_r is None else K_r
    return linear_step(M_r, sym(Nt.T @ B_j @ Nt), K, PN.T @ F, PN[axis], t)


def second_order_step(t: Vector, omega: float, zeta: float) -> Vector:
    """Unit step response of ẍ + 2ζω ẋ + ω² x = ω², at times ``t`` ``(k,)``."""
    z = zeta if abs(zeta - 1.0) > 1e-6 else 1.0 + 1e-6
    root = np.sqrt(complex(z * z - 1.0))
    r1, r2 = omega * (-z + root), omega * (-z - root)
    return np.real(1.0 + (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r1 - r2))


def trace_metrics(t: Vector, y: Vector, final: float, omega0: float, zeta0: float) -> StepMetrics:
    """The measures of a step trace y ``(k,)`` at times t, final value ``final``; the fit
    starts from (omega0, zeta0)."""
    e = y / final
    overshoot = max(0.0, float(e.max()) - 1.0)
    out = np.nonzero(np.abs(e - 1.0) > SETTLING_BAND)[0]
    settle = float(t[min(out[-1] + 1, len(t) - 1)]) if out.size else float(t[0])

    def residual(p: Vector) -> Vector:
        return np.asarray(p[2] * second_order_step(t, float(np.exp(p[0])), float(p[1])) - e)

    fit = scipy.optimize.least_squares(
        residual,
        [np.log(omega0), min(max(zeta0, 0.02), 4.9), 1.0],
        bounds=([-np.inf, 0.01, 0.5], [np.inf, 5.0, 2.0]),
        x_scale=[1.0, 0.1, 0.1],
    )
    rms = float(np.sqrt(np.mean(fit.fun**2)))
    return StepMetrics(final, overshoot, settle, float(np.exp(fit.x[0])), float(fit.x[1]), rms)
