"""The path of stable equilibria from no load to the full load: the loaded equilibrium
(:func:`solve`) and the load factor of a limit point (:func:`limit_factor`), by
continuation along the load factor s (the load times s, s from 0 to 1) with adaptive
steps, each step Newton's method on the KKT conditions of
:class:`~mpcc.analysis.statics_base.StaticsBase` from the previous equilibrium.

A step is accepted only when Newton lands near its own first (linear) step, so the path
is followed continuously and never jumps to another branch across a limit point (where
the chain buckles or snaps through).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mpcc.errors import MethodError
from mpcc.types import Vector

if TYPE_CHECKING:
    from mpcc.analysis.statics_base import StaticsBase
    from mpcc.analysis.statics_records import Equilibrium


def solve(statics: StaticsBase, z0: Vector | None = None, *, max_steps: int = 400) -> Equilibrium:
    """The stable equilibrium of ``statics`` on the path from the unloaded reference.

    Newton's method from ``z0`` ``(n,)`` first (when given); else continuation along the
    load factor with adaptive steps (:func:`follow_path`), at most ``max_steps`` of them.

    Raises:
        MethodError: the path ends before the full load: a limit point (the chain
            buckles or snaps through) or the load exceeds what this stiffness holds.
    """
    if z0 is not None:
        eq = statics.newton(z0)
        if eq is not None:
            return eq
    if statics.load.is_zero and not statics.tau_ff.any():
        return statics.equilibrium(
            statics.z_ref.copy(), np.zeros(len(statics.constraint(statics.z_ref))), 0
        )
    eq, done = follow_path(statics, max_steps)
    if eq is not None:
        return eq
    force = float(np.linalg.norm(statics.load.object[: statics.force_rows])) * done
    at = f" (an object force of {force:.3g} N)" if force > 0 else ""
    raise MethodError(
        f"no stable static equilibrium under the declared load: the path from no load "
        f"ends at {100 * done:.3g} % of it{at}, a limit point (the chain buckles or snaps "
        "through) or more than this stiffness holds",
        field="load",
    )


def follow_path(statics: StaticsBase, max_steps: int) -> tuple[Equilibrium | None, float]:
    """Continuation from the unloaded reference: the equilibrium at the full load, or
    None and the load factor where the path ends (see the module docstring).

    Steps start at 1/8 of the load, double after a success up to 1/4 and halve after a
    failure down to 1e-5; a step fails when Newton does not converge to a stable
    equilibrium, moves z by more than 0.1 in a coordinate, or lands more than 25 % of its
    first step away from that first step.
    """
    done, step = 0.0, 0.125
    z = statics.z_ref.copy()
    lam: Vector | None = None
    for _ in range(max_steps):
        target = min(1.0, done + step)
        part = statics.scaled(target)
        eq, first = part.newton_with_first_step(z, lam)
        if eq is not None:
            # Newton's own first step is the linear prediction when it started from λ
            predicted = (
                first
                if lam is not None and first is not None
                else part.first_step(z, eq.contact_forces if lam is None else lam)
            )
            moved = eq.z - z
            if np.abs(moved).max() > 0.1 or np.linalg.norm(moved - predicted) > 0.25 * (
                np.linalg.norm(predicted) + 1e-9
            ):
                eq = None  # too far or too nonlinear for one step: refine
        if eq is None:
            step /= 2
            if step < 1e-5:
                break
            continue
        z, lam, done = eq.z, eq.contact_forces, target
        if done >= 1.0:
            return eq, done
        step = min(2 * step, 0.25)
    return None, done


def limit_factor(statics: StaticsBase, max_steps: int = 400) -> float | None:
    """The load factor s at which the path of stable equilibria from no load ends (a
    limit point: the chain buckles or snaps through), or None when it reaches the full
    load; the critical load is s times the load. Resolved to the continuation's
    smallest step (1e-5 of the load)."""
    if statics.load.is_zero and not statics.tau_ff.any():
        return None
    eq, done = follow_path(statics, max_steps)
    return None if eq is not None else done
