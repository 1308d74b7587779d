r"""Method ``load-aware``: K_j whose *tangent* compliance under the declared load is C*.

A load changes the stiffness the chain shows: at the loaded equilibrium the tangent
stiffness on the allowed motions is :math:`N^T(\mathrm{blkdiag}(K_j, 0) + K_{geo})N`, with
:math:`K_{geo}` the geometric stiffness of the loads and the contact forces
(:mod:`mpcc.analysis.statics`).

At a candidate equilibrium (z, λ) the wanted stiffness is explicit: build the ``exact``
target :math:`K_s^*` there (C* at the controlled points, posture and internal stiffness
as in ``exact``) in the allowed joint motions Q and subtract the geometric part,
:math:`Q^T K_j Q = K_s^* - T^T K_{geo}(z, \lambda) T` (computed in closed form without
the bases, :class:`~mpcc.methods.load_aware.closed_form._ClosedForm`). The equilibrium
conditions with that K_j(z, λ) are a square nonlinear system in (z, λ) alone, solved by
Newton's method with Broyden's updates of a structured Jacobian (the KKT matrix plus
∂K/∂z · (θ − θ_r), by forward differences in one stacked evaluation, and ∂K/∂λ · (θ − θ_r),
exact), Powell's hybrid method (scipy ``root``) where that diverges, first for the full
load from the unloaded reference and the contact forces that hold the load there, and, if
that fails, along a ramp of the load from zero, each step starting from the previous
equilibrium (a plain fixed-point iteration on K_j converged too slowly past a few
newtons). The tangent compliance at the final equilibrium then equals C*. If the geometric
part exceeds the target along some motion, K_j is not positive definite (the servo would
have to push back with negative stiffness) and a warning says so.

The package, a module a concept: :mod:`~mpcc.methods.load_aware.method` (the method and
its load ramp), :mod:`~mpcc.methods.load_aware.closed_form` (K(z, λ) without the bases),
:mod:`~mpcc.methods.load_aware.step_system` (a load step's square system and Jacobian),
:mod:`~mpcc.methods.load_aware.step_solver` (Newton–Broyden, Powell's fallback, the
tolerances). Names with a leading underscore are shared among these modules only, not part
of :mod:`mpcc`'s API.
"""

from mpcc.methods.load_aware.method import TANGENT_WARNING, LoadAwareMethod
from mpcc.methods.load_aware.step_solver import (
    ACCEPT_RESIDUAL,
    NEWTON_DIVERGENCE,
    NEWTON_ITERATIONS,
    NEWTON_REFRESH,
    NEWTON_RESIDUAL,
    ROUND_OFF_RESIDUAL,
)
from mpcc.methods.load_aware.step_system import FD_STEP

__all__ = [
    "ACCEPT_RESIDUAL",
    "FD_STEP",
    "NEWTON_DIVERGENCE",
    "NEWTON_ITERATIONS",
    "NEWTON_REFRESH",
    "NEWTON_RESIDUAL",
    "ROUND_OFF_RESIDUAL",
    "TANGENT_WARNING",
    "LoadAwareMethod",
]
