"""The solver of one ``load-aware`` load step: Newton's method with Broyden's updates on
the step's structured Jacobian (:func:`_broyden`), Powell's hybrid method (scipy ``root``,
MINPACK) from the same start where that diverges (:func:`solve_step_system`), with the
tolerances that accept a step's solution.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack
from scipy.optimize import root

from mpcc.methods.load_aware.step_system import _StepSystem

ACCEPT_RESIDUAL = 1e-9
"""A load step's solution is accepted when its largest (scaled) residual is at most this."""
ROUND_OFF_RESIDUAL = 1e-12
"""... also when MINPACK reports no progress, if the residual is at most this."""
NEWTON_RESIDUAL = 1e-13
"""A load step's Newton iteration stops when its largest (scaled) residual is at most this
(or at most ``ROUND_OFF_RESIDUAL`` when it stops decreasing) ..."""
NEWTON_REFRESH = 1e-4
"""... takes K's derivatives anew once, at the first iterate after its residual is below
this (Broyden's updates of the first ones converge only superlinearly), where the statics
evaluates a stack of points at once (``StaticsBase.stacked``) ..."""
NEWTON_ITERATIONS = 40
"""... and gives up (for Powell's hybrid method) after this many iterations ..."""
NEWTON_DIVERGENCE = 10.0
"""... or when its residual exceeds this many times the smallest so far."""


def solve_step_system(system: _StepSystem, x0: np.ndarray) -> tuple[np.ndarray, int] | None:
    """The root of ``system`` from ``x0`` ``(n + L,)``: by :func:`_broyden`, and where that
    diverges by Powell's hybrid method (scipy ``root``) from the same start, K's
    derivatives differenced afresh, both with :meth:`_StepSystem.jacobian`.

    Returns the root and the iterations (Newton's, plus MINPACK's function evaluations
    where it ran), or None when both fail: Powell's residual above
    :data:`ACCEPT_RESIDUAL`, or MINPACK reporting failure with a residual above
    :data:`ROUND_OFF_RESIDUAL`.
    """
    x, iterations = _broyden(system, x0)
    if x is None:  # Powell's hybrid method from the start, differencing afresh
        system.forget_derivatives()
        sol = root(system.residual, x0, jac=system.jacobian, method="hybr", options={"xtol": 1e-11})
        res = float(np.abs(system.residual(sol.x)).max())
        # MINPACK reports "no progress" when it starts at the root (an unloaded posture
        # under gravity compensation): accept a residual at round-off level too
        if not (sol.success or res <= ROUND_OFF_RESIDUAL) or res > ACCEPT_RESIDUAL:
            return None
        x, iterations = sol.x, iterations + int(sol.nfev)
    return x, iterations


def _broyden(system: _StepSystem, x0: np.ndarray) -> tuple[np.ndarray | None, int]:
    """Newton's method on the step's square system with :meth:`_StepSystem.jacobian`
    corrected by Broyden's rank-one updates: J_k = A(x_k) + E_k, A the KKT matrix at x_k plus
    the (once differenced, refreshed once near the root) ∂K/∂z · (θ − θ_r) and ∂K/∂λ ·
    (θ − θ_r), E_k the secant correction of what A misses (the change of ∂K/∂z; ∂K/∂λ
    where ``exact``'s construction stands in for the closed form), full steps.

    Returns the root (largest residual at most :data:`NEWTON_RESIDUAL`, or at most
    :data:`ROUND_OFF_RESIDUAL` when it stops decreasing) and the number of iterations, or
    None when the residual exceeds :data:`NEWTON_DIVERGENCE` times the smallest so far or
    :data:`NEWTON_ITERATIONS` iterations do not reach it.
    """
    x, E = x0.copy(), np.zeros((x0.size, x0.size))
    smallest = np.inf
    previous: tuple[np.ndarray, np.ndarray, float] | None = None
    refreshed = not system.statics.stacked  # (a refresh costs n point evaluations there)
    for it in range(NEWTON_ITERATIONS):
        refresh = not refreshed and previous is not None and previous[2] < NEWTON_REFRESH
        F = system.residual(x, differences=it > 0, refresh=refresh)
        if refresh:  # derivatives anew near the root: Newton's quadratic convergence
            refreshed, E = True, np.zeros_like(E)
        r = float(np.abs(F).max())
        if not np.isfinite(r) or r > NEWTON_DIVERGENCE * smallest:
            return None, it
        smallest = min(smallest, r)
        if r <= NEWTON_RESIDUAL or (
            previous is not None and r <= ROUND_OFF_RESIDUAL and r > 0.5 * previous[2]
        ):
            return x, it
        J = system.jacobian(x)
        if previous is not None:
            step, F_old, _ = previous
            E += ((F - F_old - (J + E) @ step) / (step @ step))[:, None] * step
        J += E
        _, _, step, info = lapack.dgesv(J, -F)
        if info != 0:
            return None, it
        previous = (step, F.copy(), r)
        x = x + step
    return None, NEWTON_ITERATIONS
