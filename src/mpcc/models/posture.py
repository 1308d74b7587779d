r"""The posture finder: joint angles for arms whose scenario gives none.

An arm without ``q`` is posed by limit-aware inverse kinematics
(:func:`mpcc.models.ik.solve_tip`): its tip origin on the grasp point, and its z axis (the
tool's approach axis) within :attr:`PostureOptions.approach_cone` (45°) of the contact's
inward normal, so that the tool meets the face from outside. The scenario gives no grasp
orientation beyond that: within the cone, and about the normal, the finder chooses it,
and the tip's orientation at the found posture *is* the grasp (as for given angles).

Every start is solved in four stages: three with a pull of weight w = 0.1, 0.01,
0.001 m per joint range towards the middle of the ranges (towards ``q_init`` when the
scenario gives one, so the finder stays near the user's posture), then the closure alone
from where they ended, all within the position limits.

Starts: ``q_init`` when the scenario gives one, else the middle of the ranges (not the
URDF's neutral pose, which can lie on a limit); then :attr:`PostureOptions.restarts`
seeded ones: uniform in the ranges less 10 % at each end, or, with ``q_init``, normal
around it (σ = 0.25 rad, clipped), so the finder stays on the user's branch. The
generator is seeded with :attr:`PostureOptions.seed`: the result is deterministic.

Of the starts that close (tip within :data:`~mpcc.models.closure.CLOSURE_TOL`, approach
axis inside its cone within :data:`AXIS_TOL`), the one with the highest score wins:

.. math::

   s = \min\Big(2\mu,\ \min\big(1, \sigma_{min}/\sigma_0\big)\Big), \qquad
   \mu = \min_i \frac{\min(q_i - q_{lo,i},\ q_{hi,i} - q_i)}{q_{hi,i} - q_{lo,i}}

with μ ∈ [0, 1/2] the smallest normalised margin to a limit and σ_min the smallest
singular value of the arm's point map (its contact's transmitted rows H J, stacked with
the Jacobian of each virtual object on the arm, in the arm's joints; m/rad for
translation rows), σ_0 = :attr:`PostureOptions.sigma_0`. The score is limited by
whichever is worse: closeness to a limit, or closeness to a singularity.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from mpcc.errors import ClosureError
from mpcc.models.closure import (
    CLOSURE_TOL,
    ArmPosture,
    Closure,
    close_chain,
    limit_report,
)
from mpcc.models.grasp import Grasp
from mpcc.models.ik import Limits, TipGoal, middle, position_limits, solve_tip, tip_residual
from mpcc.models.system import DualArmSystem
from mpcc.types import Matrix, Vector

AXIS_TOL = 1e-9
"""Largest cos α - z·n of a tip's approach axis accepted as inside its cone."""

_CENTRING = (0.1, 0.01, 0.001, 0.0)


@dataclass(frozen=True)
class PostureOptions:
    """Settings of the posture finder.

    Attributes:
        restarts: Seeded starts after the first.
        seed: Seed of the restarts' random generator.
        sigma_0: Singular value of the point map above which the score ignores it, m/rad.
        approach_cone: Half-angle α of the cone about the inward normal that holds the
            tip's z axis, rad.
    """

    restarts: int = 8
    seed: int = 0
    sigma_0: float = 0.05
    approach_cone: float = np.pi / 4


def tip_goal(system: DualArmSystem, grasp: Grasp, cone: float) -> TipGoal:
    """The goal of ``grasp``'s tip: the contact point and, spatial arms, the inward normal
    whose cone of half-angle ``cone`` (rad) holds the approach axis (world axes)."""
    world = grasp.world_placement(system.object_pose)
    point = np.asarray(world.translation).copy()
    if system.task.dim != 6:
        return TipGoal(point)
    return TipGoal(point, np.asarray(world.rotation)[:, 2].copy(), float(np.cos(cone)))


def point_map(system: DualArmSystem, q: Vector, k: int) -> Matrix:
    """Arm ``k``'s point map at ``q``: its contact's rows H J stacked with the Jacobian of
    each virtual object on it, restricted to its joints, ``(rows, n_k)``."""
    robot = system.robot
    cols = robot.arms[k].joints
    g = next(g for g in system.grasps if g.arm == k)
    rows = [g.contact.H @ g.tip_jacobian(robot, q, system.object_pose)[:, cols]]
    rows += [v.jacobian(robot, q)[:, cols] for v in system.virtual_objects if v.arm == k]
    return np.vstack(rows)


def posture_score(
    system: DualArmSystem, q: Vector, k: int, limits: Limits, sigma_0: float
) -> tuple[float, float, float]:
    """``(margin μ, sigma_min, score)`` of arm ``k`` at ``q`` (module docstring)."""
    cols = system.robot.arms[k].joints
    lo, hi, x = limits.lower[cols], limits.upper[cols], np.asarray(q)[cols]
    bounded = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    margin = 0.5
    if bounded.any():
        gap = np.minimum(x - lo, hi - x)[bounded] / (hi - lo)[bounded]
        margin = float(max(0.0, gap.min()))
    sigma = float(np.linalg.svd(point_map(system, q, k), compute_uv=False).min())
    return margin, sigma, min(2 * margin, min(1.0, sigma / sigma_0))


def _starts(
    limits: Limits, k_cols: slice, q_init: Vector | None, options: PostureOptions, k: int
) -> list[tuple[str, Vector]]:
    lo, hi = limits.lower[k_cols], limits.upper[k_cols]
    finite = np.isfinite(lo) & np.isfinite(hi)
    lo_f, hi_f = np.where(finite, lo, -np.pi), np.where(finite, hi, np.pi)
    rng = np.random.default_rng([options.seed, k])
    if q_init is not None:
        first = np.asarray(q_init, dtype=float)
        out = [("q_init", first)]
        draws = [first + rng.normal(0.0, 0.25, first.size) for _ in range(options.restarts)]
    else:
        out = [("middle of the ranges", 0.5 * (lo_f + hi_f))]
        span = hi_f - lo_f
        draws = [rng.uniform(lo_f + 0.1 * span, hi_f - 0.1 * span) for _ in range(options.restarts)]
    out += [(f"restart {i + 1}", np.clip(d, lo, hi)) for i, d in enumerate(draws)]
    return out


def _solve_start(
    system: DualArmSystem, k: int, x: Vector, goal: TipGoal, limits: Limits, centre: Vector
) -> tuple[Vector, float, float | None]:
    """One start through the four stages: the posture, its tip gap (m) and its
    approach-axis residual max(0, cos α - z·n) (None without an axis)."""
    arm = system.robot.arms[k]
    for w in _CENTRING:
        x = solve_tip(system.robot, arm, x, goal, limits, centre=centre, weight=w)
    r = tip_residual(system.robot, arm, x, goal)
    n_pos = r.size if goal.axis is None else r.size - 1
    axis_err = None if goal.axis is None else float(r[n_pos])
    return x, float(np.linalg.norm(r[:n_pos])), axis_err


def find_arm(
    system: DualArmSystem,
    k: int,
    q: Vector,
    q_init: ArrayLike | None,
    options: PostureOptions,
) -> tuple[Vector, ArmPosture, float]:
    """Pose arm ``k`` (the others held at ``q``): the best-scoring closed start.

    Returns:
        The full joint vector with arm ``k`` posed, its report, and the tip gap at the
        first start (m).

    Raises:
        ClosureError: no start closes the chain within the limits.
    """
    robot = system.robot
    arm = robot.arms[k]
    grasp = next(g for g in system.grasps if g.arm == k)
    goal = tip_goal(system, grasp, options.approach_cone)
    limits = position_limits(robot)
    init = None if q_init is None else np.asarray(q_init, dtype=float)
    starts = _starts(limits, arm.joints, init, options, k)
    closed: list[tuple[float, Vector, ArmPosture]] = []
    tried: list[tuple[float, float, Vector]] = []  # (gap + axis residual, gap, posture)
    first_gap = 0.0
    for i, (label, x0) in enumerate(starts):
        x = np.asarray(q, dtype=float).copy()
        x[arm.joints] = x0
        if i == 0:
            first_gap = float(np.linalg.norm(tip_residual(robot, arm, x, TipGoal(goal.point))))
        centre = middle(limits, x)[arm.joints]
        if init is not None:
            centre = np.clip(init, limits.lower[arm.joints], limits.upper[arm.joints])
        x, gap, axis_err = _solve_start(system, k, x, goal, limits, centre)
        tried.append((gap + (axis_err or 0.0), gap, x))
        if gap <= CLOSURE_TOL and (axis_err is None or axis_err <= AXIS_TOL):
            margin, sigma, score = posture_score(system, x, k, limits, options.sigma_0)
            p = ArmPosture(arm.name, label, len(starts), 0, gap, axis_err, margin, sigma, score)
            closed.append((score, x, p))
    if not closed:
        _, gap, x = min(tried, key=lambda t: t[0])
        what = (
            f"(z axis within {np.degrees(options.approach_cone):.3g}° of the inward normal) "
            if goal.axis is not None
            else ""
        )
        raise ClosureError(
            f"arm {arm.name!r} cannot reach its grasp point {what}within its joint limits "
            f"from {len(starts)} starts: the closest leaves the tip {gap:.3g} m away"
            + limit_report(robot, k, x, limits),
            field=grasp.field,
        )
    _, x, p = max(closed, key=lambda t: t[0])  # the first of equal scores
    return x, replace(p, closed=len(closed)), first_gap


def close_system(
    system: DualArmSystem,
    q: Sequence[ArrayLike | None],
    q_init: Sequence[ArrayLike | None] | None = None,
    options: PostureOptions | None = None,
) -> Closure:
    """Close the chain: arms with given angles from them (:func:`close_chain`), the
    others by the posture finder.

    Args:
        q: Per arm, its given joint values ``(n_k,)`` or None.
        q_init: Per arm, the finder's first start or None (used for arms without ``q``).
    """
    options = options or PostureOptions()
    robot = system.robot
    q_init = q_init or [None] * len(q)
    full = np.zeros(robot.n_joints)
    limits = position_limits(robot)
    mid = middle(limits, np.zeros(robot.n_joints))
    for arm, qk in zip(robot.arms, q, strict=True):
        full[arm.joints] = mid[arm.joints] if qk is None else np.asarray(qk, dtype=float)
    given = [g for g in system.grasps if q[g.arm] is not None]
    closure = Closure(full, False, 0.0, 0.0, 0.0)
    if given:
        closure = close_chain(robot, full, system.object_pose, given)
    x, found, before = closure.q, [], closure.gap_before
    for k, qk in enumerate(q):
        if qk is None:
            x, posture, gap0 = find_arm(system, k, x, q_init[k], options)
            found.append(posture)
            before = max(before, gap0)
    if not found:
        return closure
    after = max(closure.gap_after, *(p.residual for p in found))
    return Closure(x, True, before, after, closure.max_joint_change, tuple(found))


def found_postures_note(found: tuple[ArmPosture, ...]) -> str:
    """One line for the user: which arms the finder posed, and how well."""
    parts = [
        f"{p.arm} (from {p.start}, {p.closed} of {p.starts} starts closed; limit margin "
        f"{p.margin:.3g}, sigma_min {p.sigma_min:.3g})"
        for p in found
    ]
    return (
        "no q given for " + ", ".join(parts) + ": the posture finder chose the joint angles "
        "within the limits; `mpcc close` writes them into the scenario"
    )
