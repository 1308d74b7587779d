r"""Spatial dual-arm robots from a URDF, through Pinocchio.

A spatial scenario names a robot model (``robot.urdf``: a built-in name or a file path)
or one per arm (``arms[k].robot``, appended at its base pose with arm-qualified names), per
arm a chain of one-degree-of-freedom joints and a tip frame. The models are read by
:func:`mpcc.scenario.robots.read_model` (kinematics and inertias only: no meshes, no
geometry model), every joint outside the two chains is locked at its ``locked`` value (0 by
default) with :func:`pinocchio.buildReducedModel`, and the result is a
:class:`~mpcc.models.robot.Robot` in the spatial task space whose joint vector is arm 1's
chain then arm 2's, in the scenario's order (a permutation of the reduced model's order
when they differ).

Built-in robots (:data:`mpcc.scenario.robots.BUILTIN_ROBOTS`, found and checked by the
scenario layer; ``mpcc robots`` lists them) are read offline from the installed
``example-robot-data`` distribution.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from mpcc.errors import ScenarioError
from mpcc.models.robot import ArmChain, Robot
from mpcc.models.task_space import SPATIAL
from mpcc.models.virtual_object import VirtualObject, virtual_object_frame
from mpcc.scenario.joint_limits import LIMIT_TOL, default_lock, joint_unit, outside_limits
from mpcc.scenario.robot_file import joint_names, qualified, vo_link_index
from mpcc.scenario.robots import read_model, resolve_urdf

if TYPE_CHECKING:
    from mpcc.models.system import DualArmSystem
    from mpcc.scenario.spatial import SpatialScenario


def tip_frame(arm: str) -> str:
    """Name of the tip frame of ``arm``."""
    return f"{arm}/tip"


def _rpy(rpy: tuple[float, float, float]) -> np.ndarray:
    return np.asarray(pin.rpy.rpyToMatrix(*map(float, rpy)))


def _prefixed(model: pin.Model, arm: str) -> pin.Model:
    """A copy of ``model`` with every joint and frame name qualified by ``arm``."""
    out = pin.Model(model)
    for i in range(1, out.njoints):
        out.names[i] = qualified(arm, str(out.names[i]))
    for i in range(1, len(out.frames)):
        f = out.frames[i]
        f.name = qualified(arm, str(f.name))
        out.frames[i] = f
    return out


def full_scenario_model(sc: SpatialScenario) -> tuple[pin.Model, dict[str, float]]:
    """The unreduced model holding both arms, and the given locked values (model names).

    The top-level ``robot``: its URDF. Per-arm robots: each arm's URDF with its names
    qualified by the arm's name (``arm1/panda_joint1``), appended at its base placement
    (:func:`pinocchio.appendModel`, arm 1 first).
    """
    if sc.robot is not None:
        return pin.Model(read_model(str(resolve_urdf(sc.robot.urdf)))), dict(sc.robot.locked)
    model = pin.Model()
    given: dict[str, float] = {}
    for arm in sc.arms:
        if arm.robot is None:
            raise ScenarioError("every arm needs its own robot", field="arms")
        own = read_model(str(resolve_urdf(arm.robot.urdf)))
        model = pin.appendModel(
            model, _prefixed(own, arm.name), 0, object_placement(arm.robot.base)
        )
        given.update({qualified(arm.name, j): float(v) for j, v in arm.robot.locked.items()})
    return model, given


def locked_joints(
    model: pin.Model, sc: SpatialScenario, given: dict[str, float]
) -> dict[str, float]:
    """Every joint outside the two chains and the value it is locked at (model names;
    rad or m): the ``locked`` value, else 0 (the nearest limit when 0 is outside them)."""
    chain = {j for a in sc.arms for j in a.joints}
    return {
        n: float(given[n]) if n in given else default_lock(model, n)
        for n in joint_names(model)
        if n not in chain
    }


def build_spatial_robot(sc: SpatialScenario) -> tuple[Robot, dict[str, int]]:
    """The reduced robot of a spatial scenario, and each virtual object's link index.

    Returns:
        The robot (joint vector: the arms' chains in scenario order) with a tip frame per
        arm and a frame per virtual object, and, per virtual object, the 1-based index of
        the chain joint its link follows (the paper's link j: joints j+1.. are distal).
        The locked joints and their values are ``robot.locked``.
    """
    model, given = full_scenario_model(sc)
    locked = locked_joints(model, sc, given)
    notes = [
        f"locked joint {name} = {value:.6g} is outside its limits {lim} (URDF)"
        for name, value in locked.items()
        if (lim := outside_limits(model, name, value)) is not None
    ]
    q_ref, lock = _locking(model, locked)
    # Frames for the tips and virtual objects, on the full model: the reduction carries
    # them onto the nearest unlocked joint with their placements composed.
    for arm in sc.arms:
        _add_frame(model, tip_frame(arm.name), arm.tip.frame, arm.tip.rpy, arm.tip.offset)
    links: dict[str, int] = {}
    arms_by_name = {a.name: a for a in sc.arms}
    for vo in sc.virtual_objects:
        _add_frame(model, virtual_object_frame(vo.name), vo.link, vo.rpy, vo.point)
        links[vo.name] = vo_link_index(model, arms_by_name[vo.arm].joints, vo.link)
    reduced = pin.buildReducedModel(model, lock, q_ref) if lock else model
    chains, order = _chains(reduced, sc)
    reduced.gravity = pin.Motion(np.asarray(sc.gravity, dtype=float), np.zeros(3))
    robot = Robot(reduced, chains, SPATIAL, order)
    robot.locked = locked
    robot.limit_notes = notes
    return robot, links


def _locking(model: pin.Model, locked: dict[str, float]) -> tuple[np.ndarray, list[int]]:
    """The reference configuration the reduction locks at (the locked values, neutral
    elsewhere) and the locked joints' ids."""
    q_ref = pin.neutral(model)
    lock = []
    for name, value in locked.items():
        jm = model.joints[int(model.getJointId(name))]
        if jm.nq == 1:  # others (a free or spherical joint) stay at their neutral value
            q_ref[jm.idx_q] = value
        lock.append(int(model.getJointId(name)))
    return q_ref, lock


def _add_frame(model: pin.Model, name: str, parent: str, rpy: Any, offset: Any) -> None:
    """An operational frame ``name`` at ``offset`` (m) and ``rpy`` (rad) in frame ``parent``."""
    base = model.frames[model.getFrameId(parent)]
    local = pin.SE3(_rpy(rpy), np.asarray(offset, dtype=float))
    model.addFrame(
        pin.Frame(
            name,
            base.parentJoint,
            model.getFrameId(parent),
            base.placement * local,
            pin.FrameType.OP_FRAME,
        )
    )


def _chains(reduced: pin.Model, sc: SpatialScenario) -> tuple[list[ArmChain], list[int]]:
    """Each arm's chain in the reduced model (scenario order) and the velocity indices
    of the chains' joints in that order."""
    chains: list[ArmChain] = []
    order: list[int] = []
    start = 0
    for arm in sc.arms:
        ids = tuple(int(reduced.getJointId(j)) for j in arm.joints)
        order += [int(reduced.joints[j].idx_v) for j in ids]
        n = len(ids)
        chains.append(ArmChain(arm.name, slice(start, start + n), tip_frame(arm.name), ids))
        start += n
    if reduced.nv != start:
        raise ScenarioError(
            f"the reduced model has {reduced.nv} joints, the chains {start}", field="robot"
        )
    return chains, order


def posture_limit_warnings(robot: Robot, joints: list[str], q: np.ndarray) -> list[str]:
    """A warning per chain joint whose value in ``q`` ``(m,)`` (rad or m) is outside its
    position limits (:data:`~mpcc.scenario.robot_file.LIMIT_TOL`), then the locked joints'
    (``Robot.limit_notes``)."""
    lo, hi = robot.position_limits()
    out = []
    for k, name in enumerate(joints):
        v = float(q[k])
        if not lo[k] - LIMIT_TOL <= v <= hi[k] + LIMIT_TOL:
            unit = joint_unit(robot.model, name) if robot.model.existJointName(name) else "rad"
            out.append(
                f"joint {name} = {v:.6g} {unit} is outside its limits [{lo[k]:.6g}, "
                f"{hi[k]:.6g}] {unit} (URDF): the robot cannot take this posture"
            )
    return out + list(robot.limit_notes)


def object_placement(pose: tuple[float, ...]) -> pin.SE3:
    """The world placement of ``[x, y, z, rx, ry, rz]`` (m; rotation vector, rad)."""
    p = np.asarray(pose, dtype=float)
    return pin.SE3(np.asarray(pin.exp3(p[3:])), p[:3].copy())


def build_spatial_system(sc: SpatialScenario) -> DualArmSystem:
    """The dual-arm system of a spatial scenario (not yet closed: see ``close_chain``)."""
    from mpcc.models.system import DualArmSystem

    robot, links = build_spatial_robot(sc)
    names = sc.arm_names
    from mpcc.models.build import build_grasps

    grasps = build_grasps(sc.grasps, names, SPATIAL)
    vos = [
        VirtualObject(v.name, names.index(v.arm), links[v.name], virtual_object_frame(v.name))
        for v in sc.virtual_objects
    ]
    return DualArmSystem(robot, object_placement(sc.object.pose), grasps, vos)


def reach_poses(
    robot: Robot,
    q0: np.ndarray,
    goals: list[tuple[str, str, np.ndarray, str, np.ndarray]],
    *,
    iterations: int = 3000,
    damping: float = 1e-4,
    gain: float = 0.5,
    posture_gain: float = 0.02,
) -> np.ndarray:
    r"""Inverse kinematics of tip poses (how the built-in spatial postures were made).

    Per goal ``(arm, position_frame, position, orientation_frame, rotation)``: the world
    position ``(3,)`` (m) of one frame and the world rotation ``(3, 3)`` of another (e.g.
    a fingertip's position and its gripper's orientation). Each iteration takes, per arm,
    the damped least-squares step :math:`\Delta q = J^T (J J^T + \lambda I)^{-1} e` on
    :math:`e = [p^* - p;\ \log(R^* R^T)]` (world axes) plus a pull
    ``posture_gain`` towards ``q0`` in the null space of J, scaled by ``gain``.

    Args:
        robot: A spatial robot.
        q0: ``(m,)`` start posture, also the posture the null space is pulled towards, rad.
        goals: One per arm to move.

    Returns:
        ``(m,)`` joint values, rad. Not checked: compare the frames with the goals.
    """
    q = np.asarray(q0, dtype=float).copy()
    for _ in range(iterations):
        steps = []
        for arm_name, pos_frame, p_goal, rot_frame, r_goal in goals:
            cols = robot.arm(arm_name).joints
            p = robot.placement(q, pos_frame).translation
            rot = robot.placement(q, rot_frame).rotation
            J = np.vstack(
                [
                    robot.jacobian(q, pos_frame, "local_world_aligned")[:3, cols],
                    robot.jacobian(q, rot_frame, "local_world_aligned")[3:, cols],
                ]
            )
            e = np.r_[np.asarray(p_goal) - p, pin.log3(np.asarray(r_goal) @ rot.T)]
            dq = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), e)
            null = np.eye(J.shape[1]) - np.linalg.pinv(J) @ J
            dq = dq + posture_gain * null @ (q0[cols] - q[cols])
            steps.append((cols, dq))
        for cols, dq in steps:
            q[cols] += gain * dq
    return q
