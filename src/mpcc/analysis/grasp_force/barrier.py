r"""The compiled barrier method on the internal-force coordinates z (numba).

The problem, for loads :math:`w_1..w_{n_v}` and the constraint blocks b of every contact
(:mod:`.fast` builds them), is

.. math::

    \min_z\; c^T z + \tfrac12 z^T Q z \quad\text{s.t.}\quad
    y_{jb}(z) = M_b z + m_{jb} \in \mathcal K_b,\qquad
    m_{jb} = -P_b G^+ w_j - q_b,

with :math:`\mathcal K_b` the ray :math:`y_0 \ge 0` (a least normal force) or the
second-order cone :math:`y_0 \ge \|y_{1:}\|` (a friction cone, up to 4 components).
Barrier: :math:`\phi = -\sum \log y_0 - \sum \log(y_0^2 - \|y_{1:}\|^2)`, of degree
:math:`\vartheta` = 1 per ray and 2 per cone, so that after centring
:math:`t(c^Tz+\dots) + \phi` the objective is within :math:`\vartheta/t` of the optimum.
Phase I minimises s with :math:`y_0 + s` in place of :math:`y_0` from z = 0 and stops at
the first s < 0 (a strictly feasible z); a centred s whose lower bound
:math:`s - \vartheta/t` is positive proves the problem infeasible.
"""

from __future__ import annotations

import numpy as np
from numba import njit

OK, INFEASIBLE, NOT_CONVERGED = 0, 1, 2
"""Status codes of :func:`barrier_solve`."""

MAX_NEWTON = 1000
"""Newton steps allowed per solve (phases I and II together; a single load takes ~20)."""

MAX_CENTRING = 40
"""Newton steps per centring call; in phase II a centring that needs more (far from the
path, or stalled by round-off) hands over to the next, larger t; in phase I it goes on at
the same t (infeasibility is only concluded at a centre)."""


@njit(cache=True, error_model="numpy")
def _offsets(PG, q, W, off):  # type: ignore[no-untyped-def]
    """off[j, b, i] = -(P_b G^+ w_j)_i - q_b,i for every load j and block b."""
    nv, nb, l = W.shape[0], PG.shape[0], W.shape[1]
    for j in range(nv):
        for b in range(nb):
            for i in range(4):
                acc = -q[b, i]
                for k in range(l):
                    acc -= PG[b, i, k] * W[j, k]
                off[j, b, i] = acc


@njit(cache=True, error_model="numpy", inline="always")
def _slacks(x, nx, M, off, kind, size, y, j, b):  # type: ignore[no-untyped-def]
    """y = M_b x + m_jb into y; returns y_0 for a ray, y_0² - ‖y_1:‖² for a cone."""
    n = size[b]
    for i in range(n):
        acc = off[j, b, i]
        for k in range(nx):
            acc += M[b, i, k] * x[k]
        y[i] = acc
    if kind[b] == 0:
        return y[0]
    D = y[0] * y[0]
    for i in range(1, n):
        D -= y[i] * y[i]
    return D if y[0] > 0.0 else -1.0


@njit(cache=True, error_model="numpy", inline="always")
def _inside(x, nx, M, off, kind, size, y, R):  # type: ignore[no-untyped-def]
    """Whether x is strictly inside every block's cone and the ball."""
    if _ball(x, M.shape[2] - 1, R) <= 0.0:
        return False
    for j in range(off.shape[0]):
        for b in range(M.shape[0]):
            if _slacks(x, nx, M, off, kind, size, y, j, b) <= 0.0:
                return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _ball(x, d, R):  # type: ignore[no-untyped-def]
    """R² - ‖z‖², the slack of the ball that bounds z (see :data:`BALL`)."""
    r2 = 0.0
    for k in range(d):
        r2 += x[k] * x[k]
    return R * R - r2


@njit(cache=True, error_model="numpy", inline="always")
def _barrier_value(x, nx, M, off, kind, size, y, R):  # type: ignore[no-untyped-def]
    """The barrier -Σ log(ray) - Σ log(cone) - log(R² - ‖z‖²) at x; inf outside."""
    D = _ball(x, M.shape[2] - 1, R)
    if D <= 0.0:
        return np.inf
    v = -np.log(D)
    for j in range(off.shape[0]):
        for b in range(M.shape[0]):
            D = _slacks(x, nx, M, off, kind, size, y, j, b)
            if D <= 0.0:
                return np.inf
            v -= np.log(D)
    return v


@njit(cache=True, error_model="numpy", inline="always")
def _derivatives(x, nx, M, MJM, off, kind, size, g, H, y, a, R):  # type: ignore[no-untyped-def]
    """The barrier's gradient and Hessian at the strictly feasible x into g, H:
    a ray adds -a/y_0 and a aᵀ/y_0² (a = M_b,0); a cone, with D = yᵀJy and a = M_bᵀ J y,
    adds -2a/D and -2 M_bᵀJM_b/D + 4 a aᵀ/D²; the ball, with B = R² - ‖z‖², adds 2z/B
    and 2I/B + 4 z zᵀ/B²."""
    d = M.shape[2] - 1
    B = _ball(x, d, R)
    for k in range(nx):
        g[k] = 2.0 * x[k] / B if k < d else 0.0
        for m in range(nx):
            H[k, m] = 4.0 * x[k] * x[m] / (B * B) if (k < d and m < d) else 0.0
        if k < d:
            H[k, k] += 2.0 / B
    for j in range(off.shape[0]):
        for b in range(M.shape[0]):
            D = _slacks(x, nx, M, off, kind, size, y, j, b)
            if kind[b] == 0:
                for k in range(nx):
                    ak = M[b, 0, k] / D
                    g[k] -= ak
                    for m in range(nx):
                        H[k, m] += ak * M[b, 0, m] / D
                continue
            for k in range(nx):
                acc = M[b, 0, k] * y[0]
                for i in range(1, size[b]):
                    acc -= M[b, i, k] * y[i]
                a[k] = acc / D
            for k in range(nx):
                g[k] -= 2.0 * a[k]
                for m in range(nx):
                    H[k, m] += 4.0 * a[k] * a[m] - 2.0 * MJM[b, k, m] / D


@njit(cache=True, error_model="numpy", inline="always")
def _objective(x, nx, phase1, c, Q):  # type: ignore[no-untyped-def]
    if phase1:
        return x[nx - 1]
    v = 0.0
    for k in range(nx):
        v += c[k] * x[k]
        for m in range(nx):
            v += 0.5 * x[k] * Q[k, m] * x[m]
    return v


@njit(cache=True, error_model="numpy", inline="always")
def _cholesky(H, nx, Lc):  # type: ignore[no-untyped-def]
    """H = Lc Lcᵀ; False when H is not positive definite."""
    for i in range(nx):
        for j in range(i + 1):
            s = H[i, j]
            for k in range(j):
                s -= Lc[i, k] * Lc[j, k]
            if i == j:
                if s <= 0.0:
                    return False
                Lc[i, i] = np.sqrt(s)
            else:
                Lc[i, j] = s / Lc[j, j]
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _regularised_cholesky(H, nx, Lc):  # type: ignore[no-untyped-def]
    """Cholesky of H, else of H + δI with δ from 1e-12 of the largest diagonal entry up
    by 100 at a time (the barrier's Hessian is singular where a direction leaves every
    block unchanged, e.g. phase I's s against a squeeze that lowers every y_0 alike)."""
    if _cholesky(H, nx, Lc):
        return True
    big = 0.0
    for k in range(nx):
        big = max(big, abs(H[k, k]))
    ridge = 1e-12 * big + 1e-300
    for _ in range(8):
        for k in range(nx):
            H[k, k] += ridge
        if _cholesky(H, nx, Lc):
            return True
        ridge *= 100.0
    return False


@njit(cache=True, error_model="numpy", inline="always")
def _cho_solve(Lc, nx, rhs, out):  # type: ignore[no-untyped-def]
    """out = (Lc Lcᵀ)⁻¹ rhs."""
    for i in range(nx):
        s = rhs[i]
        for k in range(i):
            s -= Lc[i, k] * out[k]
        out[i] = s / Lc[i, i]
    for i in range(nx - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, nx):
            s -= Lc[k, i] * out[k]
        out[i] = s / Lc[i, i]


BALL = 1e6
"""The internal force is kept in the ball ‖z‖ ≤ BALL × the problem's force scale (the
largest load-part or f_min term, N): it bounds phase I, whose s is otherwise unbounded
below along a squeeze while a contact the squeeze cannot reach stays infeasible. Its
barrier term counts in ϑ; an optimum beyond a millionfold the load is no grasp."""

NEWTON_TOL = 1e-10
"""Centring stops when half the squared Newton decrement is below this (dimensionless:
the barrier is self-concordant)."""


@njit(cache=True, error_model="numpy")
def _centre(x, nx, phase1, t, M, MJM, off, kind, size, c, Q, budget, s_min, ws, R):  # type: ignore[no-untyped-def]
    """Newton's method on t·objective + barrier from the strictly feasible x (in place):
    backtracking (Armijo, 1/4) while the Newton decrement λ ≥ 1/4, the full step after
    (for a self-concordant function it stays feasible and converges quadratically; a step
    that leaves the cones by round-off is halved). Returns the steps
    taken, or -1 when the Hessian broke down. In phase I it returns as soon as
    s = x[nx-1] < 0, and its steps stop at s = s_min < 0 (s is unbounded below when the
    grasp can squeeze without limit)."""
    g, H, dx, xn, Lc, y, a = ws
    last = np.inf
    for it in range(budget):
        _derivatives(x, nx, M, MJM, off, kind, size, g, H, y, a, R)
        if phase1:
            g[nx - 1] += t
        else:
            for k in range(nx):
                acc = c[k]
                for m in range(nx):
                    acc += Q[k, m] * x[m]
                    H[k, m] += t * Q[k, m]
                g[k] += t * acc
        if not _regularised_cholesky(H, nx, Lc):
            return -1
        _cho_solve(Lc, nx, g, dx)
        dec = 0.0
        for k in range(nx):
            dec += g[k] * dx[k]
        if 0.5 * dec <= NEWTON_TOL or (dec < 0.0625 and dec > 0.25 * last):
            return it  # centred, or the decrement stopped falling quadratically (round-off)
        last = dec
        step, f0 = 1.0, np.inf
        if dec >= 0.0625:  # damped phase: backtracking on the value
            f0 = _barrier_value(x, nx, M, off, kind, size, y, R) + t * _objective(
                x, nx, phase1, c, Q
            )
        for _ in range(60):
            for k in range(nx):
                xn[k] = x[k] - step * dx[k]
            if phase1 and xn[nx - 1] < s_min:
                step *= 0.5
                continue
            if f0 == np.inf:  # λ < 1/4: the full step converges quadratically
                if _inside(xn, nx, M, off, kind, size, y, R):
                    break
            elif (
                _barrier_value(xn, nx, M, off, kind, size, y, R)
                + t * _objective(xn, nx, phase1, c, Q)
                <= f0 - 0.25 * step * dec
            ):
                break
            step *= 0.5
        else:
            return it + 1  # no step decreases it: centred to round-off
        for k in range(nx):
            x[k] = xn[k]
        if phase1 and x[nx - 1] < 0.0:
            return it + 1
        if it + 1 >= MAX_CENTRING:
            return it + 1
    return budget


@njit(cache=True, error_model="numpy")
def _phase1(x, d, M, MJM, off, kind, size, theta, scale, ws, R):  # type: ignore[no-untyped-def]
    """A strictly feasible z into x[:d] from z = 0; returns (status, Newton steps)."""
    x[:] = 0.0
    worst = -np.inf
    for j in range(off.shape[0]):
        for b in range(M.shape[0]):
            v = -off[j, b, 0]
            if kind[b] == 1:
                r = 0.0
                for i in range(1, size[b]):
                    r += off[j, b, i] ** 2
                v += np.sqrt(r)
            worst = max(worst, v)
    if worst < -1e-9 * scale:
        return OK, 0
    x[d] = worst + 0.1 * scale + 1e-9
    t, steps = theta / x[d], 0
    dummy = ws[1]  # Q is unused in phase I
    while steps < MAX_NEWTON:
        taken = _centre(
            x, d + 1, True, t, M, MJM, off, kind, size, x, dummy, MAX_NEWTON - steps,
            -0.1 * scale, ws, R,
        )  # fmt: skip
        if taken < 0:
            return NOT_CONVERGED, steps
        steps += taken
        if x[d] < 0.0:
            return OK, steps
        if taken >= MAX_CENTRING:
            continue  # not centred yet: the bound below would not hold
        if x[d] - theta / t > 0.0 or theta / t < 1e-13 * scale:
            return INFEASIBLE, steps
        t *= 10.0
    return NOT_CONVERGED, steps


T_START = 10.0
"""Phase II starts at t = T_START ϑ / |objective at the phase-I point|: the barrier's
bound on the gap starts at a tenth of the objective."""

T_FACTOR = 50.0
"""The barrier parameter's growth per centring. Each centring starts from the tangent
predictor along the central path z*(t) in the variable 1/t, on which the path is nearly
straight near the optimum (z* = z_opt + O(1/t)): z + t (1 - t/t') dz/dt, with
dz/dt = -H⁻¹∇(objective)."""


@njit(cache=True, error_model="numpy")
def _predict(x, d, t, t_new, M, off, kind, size, c, Q, ws, R):  # type: ignore[no-untyped-def]
    """Move x along the central path's tangent, in 1/t, from t to t_new (the step halved
    until strictly inside)."""
    g, _, dx, xn, Lc, y, _ = ws
    for k in range(d):  # Lc holds the factor of the last Newton step's Hessian
        acc = c[k]
        for m in range(d):
            acc += Q[k, m] * x[m]
        g[k] = acc
    _cho_solve(Lc, d, g, dx)
    step = t * (1.0 - t / t_new)
    for _ in range(30):
        for k in range(d):
            xn[k] = x[k] - step * dx[k]
        if _inside(xn, d, M, off, kind, size, y, R):
            for k in range(d):
                x[k] = xn[k]
            return
        step *= 0.5


@njit(cache=True, error_model="numpy")
def barrier_solve(M, MJM, PG, q, kind, size, W, c, cw, Q, rel_gap, floor, z, off, x, ws):  # type: ignore[no-untyped-def]
    """Minimise cᵀz + ½zᵀQz over the blocks' cones for every load in W ``(n_v, l)``.

    Args:
        M: ``(n_b, 4, d + 1)`` the blocks' z-maps, the last column phase I's s (1 in
            row 0); MJM ``(n_b, d + 1, d + 1)``: M_bᵀ J M_b; PG ``(n_b, 4, l)`` the
            load maps :math:`P_b G^+`; q ``(n_b, 4)`` the shifts; kind ``(n_b,)`` 0 ray,
            1 cone; size ``(n_b,)`` the components used (≤ 4).
        c, Q: The objective ``(d,)``, ``(d, d)``; cw ``(l,)``: its value at z = 0 is
            cw · w_1 (for the relative gap).
        rel_gap: Stop when the barrier's bound on the suboptimality, ϑ/t, is below
            rel_gap · max(|objective|, floor).
        z: Output ``(d,)``.
        off, x, ws: Scratch: ``(n_v, n_b, 4)``, ``(d + 1,)`` and the tuple
            (g, H, dx, xn, Lc, y, a) of shapes n, (n, n), n, n, (n, n), 4, n, n = d + 1.

    Returns:
        (status, Newton steps), status one of OK, INFEASIBLE, NOT_CONVERGED.
    """
    d = M.shape[2] - 1
    _offsets(PG, q, W, off)
    scale = max(np.max(np.abs(off)), 1e-9)  # the force scale (N), for phase I
    const = 0.0
    for k in range(W.shape[1]):
        const += cw[k] * W[0, k]
    theta = 1.0  # the ball
    for b in range(M.shape[0]):
        theta += (1.0 + kind[b]) * W.shape[0]
    R = BALL * scale
    status, steps = _phase1(x, d, M, MJM, off, kind, size, theta, scale, ws, R)
    if status != OK:
        return status, steps
    t = T_START * theta / max(abs(const + _objective(x, d, False, c, Q)), floor)
    while steps < MAX_NEWTON:
        taken = _centre(
            x, d, False, t, M, MJM, off, kind, size, c, Q, MAX_NEWTON - steps, 0.0, ws, R
        )
        if taken < 0:
            return NOT_CONVERGED, steps
        steps += taken
        value = const + _objective(x, d, False, c, Q)
        if theta / t <= rel_gap * max(abs(value), floor):
            z[:] = x[:d]
            return OK, steps
        _predict(x, d, t, T_FACTOR * t, M, off, kind, size, c, Q, ws, R)
        t *= T_FACTOR
    z[:] = x[:d]
    return NOT_CONVERGED, steps
