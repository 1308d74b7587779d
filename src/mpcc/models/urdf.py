r"""Spatial dual-arm robots from a URDF, through Pinocchio.

A spatial scenario names a robot model (``robot.urdf``: a built-in name or a file path),
per arm a chain of one-degree-of-freedom joints and a tip frame. The model is read with
:func:`pinocchio.buildModelFromUrdf` (kinematics and inertias only: no meshes, no geometry
model), every joint outside the two chains is locked at its ``robot.locked`` value (0 by
default) with :func:`pinocchio.buildReducedModel`, and the result is a
:class:`~mpcc.models.robot.Robot` in the spatial task space whose joint vector is arm 1's
chain then arm 2's, in the scenario's order (a permutation of the reduced model's order
when they differ).

Built-in models (:data:`BUILTIN_MODELS`) are read offline from installed packages:
``baxter`` is Rethink Robotics' Baxter from the ``example-robot-data`` distribution
(7 revolute joints per arm; head pan and the four gripper fingers are locked).
"""

from __future__ import annotations

import importlib.metadata as md
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from mpcc.errors import ScenarioError
from mpcc.models.robot import ArmChain, Robot
from mpcc.models.task_space import SPATIAL
from mpcc.models.virtual_object import VirtualObject, virtual_object_frame

if TYPE_CHECKING:
    from mpcc.models.system import DualArmSystem
    from mpcc.scenario.spatial import SpatialScenario

BUILTIN_MODELS = {
    "baxter": (
        "example-robot-data",
        "share/example-robot-data/robots/baxter_description/urdf/baxter.urdf",
    ),
}
"""Built-in robot models: name → (distribution, the end of its URDF's path among the
distribution's files, found with :func:`importlib.metadata.files`)."""


def _field_error(field: str, message: str) -> ValueError:
    from mpcc.scenario.schema import _FieldError

    return _FieldError(field, message)


def resolve_urdf(name: str) -> Path:
    """The URDF file of a built-in model name or a path.

    Raises:
        ValueError: (a field error on ``robot.urdf``) neither a built-in nor a file.
    """
    if name in BUILTIN_MODELS:
        dist, suffix = BUILTIN_MODELS[name]
        try:
            files = md.files(dist) or []
        except md.PackageNotFoundError:
            raise _field_error(
                "robot.urdf", f"built-in model {name!r} needs the {dist!r} package installed"
            ) from None
        for f in files:
            if str(f).replace("\\", "/").endswith(suffix):
                return Path(str(f.locate()))
        raise _field_error("robot.urdf", f"the {dist!r} package has no {suffix}")
    path = Path(name)
    if path.is_file():
        return path
    raise _field_error(
        "robot.urdf",
        f"no such file {name!r}, and no built-in model has that name; built-ins are "
        f"{', '.join(BUILTIN_MODELS)}",
    )


@lru_cache(maxsize=8)
def _read_model(path: str) -> pin.Model:
    try:
        return pin.buildModelFromUrdf(path)
    except (RuntimeError, ValueError) as exc:
        first = (str(exc).strip().splitlines() or ["cannot parse"])[0]
        raise _field_error("robot.urdf", f"cannot read URDF {path!r}: {first}") from None


def full_model(name: str) -> pin.Model:
    """A fresh copy of the full (unreduced) model of ``robot.urdf`` = ``name``."""
    return pin.Model(_read_model(str(resolve_urdf(name))))


def _joint_names(model: pin.Model) -> list[str]:
    return [str(n) for n in list(model.names)[1:]]


def _supports(model: pin.Model, joint: int) -> list[int]:
    """Joint ids from the root to ``joint`` (universe excluded)."""
    return [int(j) for j in model.supports[joint]][1:]


def check_robot(sc: SpatialScenario) -> None:
    """Check the robot keys against the model; field errors name the key at fault.

    Checks that every chain joint exists and has one degree of freedom, that no joint is
    in both chains or both in a chain and locked, that locked joints exist, that each
    chain's joints are exactly the unlocked joints that move its tip frame (base to tip),
    and that each virtual object's link is moved by its arm's joints.
    """
    model = _read_model(str(resolve_urdf(sc.robot.urdf)))
    names = _joint_names(model)
    owner: dict[str, str] = {}
    for i, arm in enumerate(sc.arms):
        for k, j in enumerate(arm.joints):
            f = f"arms[{i}].joints[{k}]"
            if j not in names:
                raise _field_error(f, f"unknown joint {j!r}; joints are {', '.join(names)}")
            jm = model.joints[model.getJointId(j)]
            if jm.nq != 1 or jm.nv != 1:
                raise _field_error(f, f"joint {j!r} has {jm.nv} degrees of freedom, not 1")
            if j in owner:
                raise _field_error(f, f"joint {j!r} is already in arm {owner[j]!r}")
            owner[j] = arm.name
    for j in sc.robot.locked:
        if j not in names:
            raise _field_error(
                f"robot.locked.{j}", f"unknown joint {j!r}; joints are {', '.join(names)}"
            )
        if j in owner:
            raise _field_error(
                f"robot.locked.{j}", f"joint {j!r} is in arm {owner[j]!r}, it cannot be locked"
            )
    frames = [str(f.name) for f in model.frames]
    for i, arm in enumerate(sc.arms):
        if not model.existFrame(arm.tip.frame):
            raise _field_error(
                f"arms[{i}].tip.frame",
                f"unknown frame {arm.tip.frame!r}; frames moved by the arm's last joint are "
                f"{', '.join(_frames_of(model, arm.joints[-1:])) or '(none)'}",
            )
        parent = int(model.frames[model.getFrameId(arm.tip.frame)].parentJoint)
        moving = [names[j - 1] for j in _supports(model, parent) if names[j - 1] in arm.joints]
        others = [
            names[j - 1]
            for j in _supports(model, parent)
            if names[j - 1] in owner and names[j - 1] not in arm.joints
        ]
        if others:
            raise _field_error(
                f"arms[{i}].tip.frame",
                f"frame {arm.tip.frame!r} is also moved by arm {owner[others[0]]!r}'s joints",
            )
        if moving != list(arm.joints):
            missing = [j for j in arm.joints if j not in moving]
            why = (
                f"joints {', '.join(missing)} do not move the tip frame {arm.tip.frame!r}"
                if missing
                else f"the joints must be listed base to tip: {', '.join(moving)}"
            )
            raise _field_error(f"arms[{i}].joints", why)
    arm_index = {a.name: i for i, a in enumerate(sc.arms)}
    for i, vo in enumerate(sc.virtual_objects):
        arm = sc.arms[arm_index[vo.arm]]
        links = _frames_of(model, arm.joints)
        f = f"virtual_objects[{i}].link"
        if vo.link not in frames:
            raise _field_error(
                f, f"unknown link {vo.link!r}; links of arm {arm.name!r} are {', '.join(links)}"
            )
        if _vo_link_index(model, arm.joints, vo.link) == 0:
            raise _field_error(
                f,
                f"link {vo.link!r} is not moved by arm {arm.name!r}'s joints; its links are "
                f"{', '.join(links)}",
            )


def _frames_of(model: pin.Model, joints: list[str]) -> list[str]:
    """Body frames whose nearest chain ancestor is one of ``joints`` (links they move)."""
    out = []
    ids = {int(model.getJointId(j)) for j in joints if model.existJointName(j)}
    for fr in model.frames:
        if fr.type != pin.FrameType.BODY:
            continue
        if ids & set(_supports(model, int(fr.parentJoint))):
            out.append(str(fr.name))
    return out


def _vo_link_index(model: pin.Model, joints: list[str], link: str) -> int:
    """1-based index of the last chain joint that moves frame ``link`` (0: none does)."""
    parent = int(model.frames[model.getFrameId(link)].parentJoint)
    sup = set(_supports(model, parent))
    k = 0
    for i, j in enumerate(joints, start=1):
        if int(model.getJointId(j)) in sup:
            k = i
    return k


def tip_frame(arm: str) -> str:
    """Name of the tip frame of ``arm``."""
    return f"{arm}/tip"


def _rpy(rpy: tuple[float, float, float]) -> np.ndarray:
    return np.asarray(pin.rpy.rpyToMatrix(*map(float, rpy)))


def build_spatial_robot(sc: SpatialScenario) -> tuple[Robot, dict[str, int]]:
    """The reduced robot of a spatial scenario, and each virtual object's link index.

    Returns:
        The robot (joint vector: the arms' chains in scenario order) with a tip frame per
        arm and a frame per virtual object, and, per virtual object, the 1-based index of
        the chain joint its link follows (the seed's link j: joints j+1.. are distal).
    """
    model = full_model(sc.robot.urdf)
    chain = {j for a in sc.arms for j in a.joints}
    q_ref = pin.neutral(model)
    lock = []
    for name in _joint_names(model):
        jid = int(model.getJointId(name))
        if name in chain:
            continue
        jm = model.joints[jid]
        value = sc.robot.locked.get(name, 0.0)
        if jm.nq == 1:
            q_ref[jm.idx_q] = value
        lock.append(jid)
    # Frames for the tips and virtual objects, on the full model: the reduction carries
    # them onto the nearest unlocked joint with their placements composed.
    for arm in sc.arms:
        base = model.frames[model.getFrameId(arm.tip.frame)]
        local = pin.SE3(_rpy(arm.tip.rpy), np.asarray(arm.tip.offset, dtype=float))
        model.addFrame(
            pin.Frame(
                tip_frame(arm.name),
                base.parentJoint,
                model.getFrameId(arm.tip.frame),
                base.placement * local,
                pin.FrameType.OP_FRAME,
            )
        )
    links: dict[str, int] = {}
    arms_by_name = {a.name: a for a in sc.arms}
    for vo in sc.virtual_objects:
        base = model.frames[model.getFrameId(vo.link)]
        local = pin.SE3(_rpy(vo.rpy), np.asarray(vo.point, dtype=float))
        model.addFrame(
            pin.Frame(
                virtual_object_frame(vo.name),
                base.parentJoint,
                model.getFrameId(vo.link),
                base.placement * local,
                pin.FrameType.OP_FRAME,
            )
        )
        links[vo.name] = _vo_link_index(model, arms_by_name[vo.arm].joints, vo.link)
    reduced = pin.buildReducedModel(model, lock, q_ref) if lock else model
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
    reduced.gravity = pin.Motion(np.asarray(sc.gravity, dtype=float), np.zeros(3))
    return Robot(reduced, chains, SPATIAL, order), links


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
