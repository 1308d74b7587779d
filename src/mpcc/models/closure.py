r"""Closing the kinematic chain: bring each tip onto its grasp point, within the limits.

The scenario's joint angles must put each arm's tip on its grasp point (within
:data:`CLOSURE_TOL` = 1e-6 m). When they do not, :func:`close_chain` solves each arm's
tip-position constraint by bounded least squares from the given angles
(:func:`mpcc.models.ik.solve_tip`), never leaving the joints' position limits (the URDF's;
planar arms have none), and reports that it did; when no posture within the limits closes
the chain it raises :class:`mpcc.ClosureError` naming the arm and the joints held at
their limits. It never lets a computation run on an open chain.

A joint the given angles already put outside its limits (a scenario that allows it) may
move back towards its range but not further out. Arms without given angles are posed by
:mod:`mpcc.models.posture`, whose findings :class:`Closure` carries too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mpcc.errors import ClosureError
from mpcc.models.grasp import Grasp
from mpcc.models.ik import Limits, TipGoal, joint_name, n_position_rows, position_limits, solve_tip
from mpcc.models.robot import Robot
from mpcc.types import Vector

CLOSURE_TOL = 1e-6
"""Largest tip-to-grasp-point distance accepted as closed, m."""

AT_LIMIT = 1e-9
"""A joint this close to a limit (rad or m) is reported as held at it."""


@dataclass(frozen=True)
class ArmPosture:
    """How the posture finder posed one arm (see :mod:`mpcc.models.posture`).

    Attributes:
        arm: The arm's name.
        start: The start the chosen posture came from (``"q_init"``, ``"middle of the
            ranges"`` or ``"restart k"``).
        starts: Starts tried.
        closed: Starts that closed the chain within the limits.
        residual: Tip position error at the chosen posture, m.
        axis_error: The approach axis's residual max(0, cos α - z·n) (unitless; 0 inside
            its cone), or None for an arm without an axis goal (planar).
        margin: Smallest normalised distance to a limit, min_i min(q_i - lo_i,
            hi_i - q_i) / (hi_i - lo_i), in [0, 0.5] (0.5 without limits).
        sigma_min: Smallest singular value of the arm's point map (m/rad for
            translation rows, unitless for rotation rows).
        score: min(2 margin, min(1, sigma_min / sigma_0)).
    """

    arm: str
    start: str
    starts: int
    closed: int
    residual: float
    axis_error: float | None
    margin: float
    sigma_min: float
    score: float


@dataclass(frozen=True)
class Closure:
    """How the chain was closed.

    Attributes:
        q: Joint angles used, (m,) rad.
        solved: True when inverse kinematics moved the joints.
        gap_before: Largest tip-to-grasp distance at the scenario's angles, m (for arms
            without given angles: at the finder's first start).
        gap_after: The same at ``q``, m.
        max_joint_change: Largest |Δq| that inverse kinematics applied to given angles,
            rad.
        found: One entry per arm whose posture the finder chose (no given ``q``).
    """

    q: Vector
    solved: bool
    gap_before: float
    gap_after: float
    max_joint_change: float
    found: tuple[ArmPosture, ...] = ()


def tip_gaps(robot: Robot, q: Vector, object_pose: pin.SE3, grasps: list[Grasp]) -> list[Vector]:
    """Per grasp, the grasp point minus the tip position, in world axes (task rows), m."""
    n_pos = n_position_rows(robot)
    out = []
    for g in grasps:
        target = object_pose.act(g.point)
        tip = robot.placement(q, robot.arms[g.arm].tip).translation
        out.append((target - tip)[:n_pos])
    return out


def widened(limits: Limits, q: Vector) -> Limits:
    """``limits`` widened to hold ``q`` (m,): a joint outside its range may come back."""
    q = np.asarray(q, dtype=float)
    return Limits(np.minimum(limits.lower, q), np.maximum(limits.upper, q))


def limit_report(robot: Robot, arm_index: int, q: Vector, limits: Limits) -> str:
    """``"; joint j is at its upper limit 2.618 (limits [-0.05, 2.618])"`` for each of the
    arm's joints held at a limit at ``q``, or ``""``."""
    arm = robot.arms[arm_index]
    parts = []
    for i, k in enumerate(range(arm.joints.start, arm.joints.stop)):
        lo, hi = limits.lower[k], limits.upper[k]
        side = "lower" if q[k] <= lo + AT_LIMIT else "upper" if q[k] >= hi - AT_LIMIT else ""
        if side:
            value = lo if side == "lower" else hi
            parts.append(
                f"joint {joint_name(robot, arm, i)} is at its {side} limit {value:.4g} "
                f"(limits [{lo:.4g}, {hi:.4g}])"
            )
    return "; " + ", ".join(parts) if parts else ""


def close_chain(
    robot: Robot,
    q0: Vector,
    object_pose: pin.SE3,
    grasps: list[Grasp],
    *,
    limits: Limits | None = None,
) -> Closure:
    """Joint angles near ``q0``, within the position limits, that put every tip on its
    grasp point.

    Args:
        limits: Position limits (default: the robot model's, :func:`position_limits`).

    Raises:
        ClosureError: an arm cannot reach its grasp point within its limits.
    """
    q0 = np.asarray(q0, dtype=float)
    gaps = tip_gaps(robot, q0, object_pose, grasps)
    before = max(float(np.linalg.norm(e)) for e in gaps)
    if before <= CLOSURE_TOL:
        return Closure(q0.copy(), False, before, before, 0.0)
    bounds = widened(position_limits(robot) if limits is None else limits, q0)
    q = q0.copy()
    for g in grasps:
        goal = TipGoal(object_pose.act(g.point))
        q = solve_tip(robot, robot.arms[g.arm], q, goal, bounds)
    gaps = tip_gaps(robot, q, object_pose, grasps)
    after = max(float(np.linalg.norm(e)) for e in gaps)
    if after > CLOSURE_TOL:
        k = int(np.argmax([np.linalg.norm(e) for e in gaps]))
        arm = robot.arms[grasps[k].arm]
        limited = np.isfinite(np.r_[bounds.lower[arm.joints], bounds.upper[arm.joints]]).any()
        raise ClosureError(
            f"arm {arm.name!r} cannot reach its grasp point"
            + (" within its joint limits" if limited else "")
            + f": the tip stays {after:.3g} m away after inverse kinematics from the given q"
            + limit_report(robot, grasps[k].arm, q, bounds),
            field=grasps[k].field,
        )
    return Closure(q, True, before, after, float(np.abs(q - q0).max()))
