r"""Limit-aware inverse kinematics of one arm's tip (bounded least squares).

One arm's tip is brought onto a goal: its origin onto a world point and, when asked, its
z axis (the tool's approach axis) into a cone of half-angle α about a world direction n.
The joints stay inside box bounds (the URDF's position limits): the problem

.. math::

   \min_{q_{lo} \le q \le q_{hi}} \tfrac12 \|r(q)\|^2, \qquad
   r(q) = \big[\,p^* - p(q);\ \ \max(0,\ \cos\alpha - z(q) \cdot n);\ \
   w\,(q - q_c) / (q_{hi} - q_{lo})\,\big]

is solved by projected Levenberg–Marquardt steps (:func:`_projected_gauss_newton`: a
joint at a bound that the step would push further out is held there, every iterate is
clipped into the bounds, and a step is kept only when it lowers the cost) with the
analytic Jacobian
:math:`\partial p / \partial q = J_v`,
:math:`\partial (z \cdot n) / \partial q = (z \times n)^T J_\omega` (world axes).
The last block, a pull of weight ``w`` (m) towards a posture :math:`q_c` scaled by each
joint's range, is optional: the posture finder uses it to stay clear of
the limits, the chain closure does not.

Position limits are the robot model's (:meth:`mpcc.models.robot.Robot.position_limits`:
the URDF's, ±inf where a joint has none, e.g. planar arms and continuous joints).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from mpcc.models.robot import ArmChain, PositionLimits, Robot
from mpcc.types import Vector

Limits = PositionLimits
"""Position limits in the robot's joint order (lower, upper), ``±inf`` where none."""


class TipGoal(NamedTuple):
    """Where one arm's tip must be, in world axes.

    Attributes:
        point: ``(3,)`` the tip origin's goal, m (planar arms: z ignored).
        axis: ``(3,)`` unit direction n the tip's z axis must lie near, or None
            (position only).
        cos_cone: cos α of the cone's half-angle α about ``axis``.
    """

    point: Vector
    axis: Vector | None = None
    cos_cone: float = 0.5


def position_limits(robot: Robot) -> Limits:
    """The robot's position limits (:meth:`mpcc.models.robot.Robot.position_limits`)."""
    return robot.position_limits()


def middle(limits: Limits, default: Vector) -> Vector:
    """The middle of each joint's range, ``default`` where a joint has no limits."""
    finite = np.isfinite(limits.lower) & np.isfinite(limits.upper)
    lo, hi = np.where(finite, limits.lower, 0.0), np.where(finite, limits.upper, 0.0)
    return np.where(finite, 0.5 * (lo + hi), np.asarray(default, dtype=float))


def joint_name(robot: Robot, arm: ArmChain, i: int) -> str:
    """The model's name of the arm's joint ``i`` (0-based)."""
    return str(robot.model.names[arm.link_joints[i]])


def n_position_rows(robot: Robot) -> int:
    """Position coordinates of a tip goal: 2 for planar arms, 3 for spatial ones."""
    return 2 if robot.task.dim == 3 else 3


def tip_residual(robot: Robot, arm: ArmChain, q: Vector, goal: TipGoal) -> Vector:
    """``[p* - p; max(0, cos α - z·n)]`` at the full joint vector ``q`` (m,): m, and
    unitless (the second only with an axis)."""
    n_pos = n_position_rows(robot)
    tip = robot.placement(q, arm.tip)
    out = [np.asarray(goal.point)[:n_pos] - np.asarray(tip.translation)[:n_pos]]
    if goal.axis is not None:
        z = np.asarray(tip.rotation)[:, 2]
        out.append(np.array([max(0.0, goal.cos_cone - float(z @ goal.axis))]))
    return np.concatenate(out)


def _tip_jacobian(robot: Robot, arm: ArmChain, q: Vector, goal: TipGoal) -> np.ndarray:
    """d(tip_residual)/d(q of the arm), ``(rows, n)``."""
    n_pos = n_position_rows(robot)
    j = robot.jacobian(q, arm.tip, "local_world_aligned")[:, arm.joints]
    rows = [-j[:n_pos]]
    if goal.axis is not None:
        z = np.asarray(robot.placement(q, arm.tip).rotation)[:, 2]
        active = goal.cos_cone - float(z @ goal.axis) > 0
        row = -np.cross(z, goal.axis) @ j[3:6] if active else np.zeros(j.shape[1])
        rows.append(row[None, :])  # d(z . n) = (z x n) . w
    return np.vstack(rows)


def solve_tip(
    robot: Robot,
    arm: ArmChain,
    q: Vector,
    goal: TipGoal,
    bounds: Limits,
    *,
    centre: Vector | None = None,
    weight: float = 0.0,
) -> Vector:
    """Joint values of ``arm`` within ``bounds`` that bring its tip onto ``goal``.

    Args:
        q: ``(m,)`` full joint vector; the arm's entries are the start (clipped into the
            bounds), the others are held.
        bounds: Limits for the arm's joints (the full ``(m,)`` vectors).
        centre: ``(n,)`` posture the optional pull draws the arm towards, rad.
        weight: Weight w of that pull, m per joint range (0: none).

    Returns:
        ``(m,)`` joint vector with the arm's entries solved (not checked: compare
        :func:`tip_residual` with the tolerance you need).
    """
    cols = arm.joints
    lo, hi = bounds.lower[cols], bounds.upper[cols]
    full = np.asarray(q, dtype=float).copy()
    span = np.where(np.isfinite(hi - lo), hi - lo, 2 * np.pi)

    def fun(x: np.ndarray) -> np.ndarray:
        full[cols] = x
        r = -tip_residual(robot, arm, full, goal)
        if weight > 0 and centre is not None:
            r = np.concatenate([r, weight * (x - centre) / span])
        return r

    def jac(x: np.ndarray) -> np.ndarray:
        full[cols] = x
        j = -_tip_jacobian(robot, arm, full, goal)
        if weight > 0 and centre is not None:
            j = np.vstack([j, np.diag(weight / span)])
        return j

    x = _projected_gauss_newton(fun, jac, np.clip(full[cols], lo, hi), lo, hi)
    out = np.asarray(q, dtype=float).copy()
    out[cols] = x
    return out


def _projected_gauss_newton(
    fun: Callable[[np.ndarray], np.ndarray],
    jac: Callable[[np.ndarray], np.ndarray],
    x: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    *,
    iterations: int = 200,
    tol: float = 1e-24,
) -> np.ndarray:
    r"""Minimise ½‖fun(x)‖² over lo ≤ x ≤ hi from ``x`` (inside the bounds).

    Each step solves :math:`(J_f^T J_f + \lambda I)\,\delta = -J_f^T r` on the free
    joints f (those not at a bound with the gradient pointing out of it), clips
    x + δ into the bounds and keeps it if the cost drops; otherwise λ grows tenfold
    (from 1e-12, at most 1e6). Stops when the cost is below ``tol`` (m²), when a step
    lowers it by less than 1e-10 of itself, when λ saturates or after ``iterations``
    steps.
    """
    r = fun(x)
    cost = float(r @ r)
    lam, stalled = 1e-12, False
    for _ in range(iterations):
        if cost <= tol:
            break
        j = jac(x)
        g = j.T @ r
        held = ((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0))
        free = ~held
        jf = j[:, free]
        a = jf.T @ jf
        while lam <= 1e6:
            step = np.zeros_like(x)
            step[free] = -np.linalg.solve(a + lam * np.eye(a.shape[0]), g[free])
            x_new = np.clip(x + step, lo, hi)
            r_new = fun(x_new)
            c_new = float(r_new @ r_new)
            if c_new < cost:
                stalled = cost - c_new <= 1e-10 * cost
                x, r, cost = x_new, r_new, c_new
                lam = max(lam / 10, 1e-12)
                break
            lam *= 10
        else:
            break
        if stalled:
            break
    return x
