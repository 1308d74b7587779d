"""Checking a spatial scenario's arms against their robot files.

Two forms (:mod:`mpcc.scenario.spatial`): a top-level ``robot`` (one URDF holding both
arms, as Baxter) or an ``arms[k].robot`` per arm (its own URDF, base pose and locked
joints; two Pandas). Validation reads each file (:mod:`mpcc.scenario.robots`) and checks
the joint chains, locked joints, tip frames, virtual-object links and joint limits, so a
bad name fails while loading, with a one-line error naming the key.

In the per-arm form both arms may use the same URDF and the same joint names: once
checked, the arm's ``joints``, ``tip.frame`` and its virtual objects' ``link`` are
rewritten arm-qualified (``arm1/panda_joint1``), the names of the combined model that
:mod:`mpcc.models.urdf` builds, so everything downstream and every output keeps the arms
apart. A relative ``urdf`` path is rewritten to the absolute path it resolved to.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import pinocchio as pin

from mpcc.scenario.joint_limits import outside_limits
from mpcc.scenario.robots import (
    BUILTIN_ROBOTS,
    RobotFileError,
    read_model,
    resolve_urdf,
)

if TYPE_CHECKING:
    from mpcc.scenario.spatial import SpatialArmSpec, SpatialScenario

BUILTIN_MODELS = BUILTIN_ROBOTS
"""The built-in robot names (see :data:`mpcc.scenario.robots.BUILTIN_ROBOTS`)."""


def _field_error(field: str, message: str) -> ValueError:
    from mpcc.scenario.schema import _FieldError  # schema imports this module's users

    return _FieldError(field, message)


def joint_names(model: pin.Model) -> list[str]:
    return [str(n) for n in list(model.names)[1:]]


def _supports(model: pin.Model, joint: int) -> list[int]:
    """Joint ids from the root to ``joint`` (universe excluded)."""
    return [int(j) for j in model.supports[joint]][1:]


def _model_of(urdf: str, field: str, folder: Path | None) -> tuple[pin.Model, str]:
    """The model of ``urdf`` and the resolved name (a built-in's name or an absolute path)."""
    try:
        path = resolve_urdf(urdf, folder)
        model = read_model(str(path))
    except RobotFileError as exc:
        raise _field_error(field, str(exc)) from None
    return model, (urdf if urdf in BUILTIN_ROBOTS else str(path))


class _Robot:
    """One robot file and the keys that name its joints (for messages)."""

    def __init__(self, model: pin.Model, where: str, locked: dict[str, float]) -> None:
        self.model, self.where, self.locked = model, where, locked
        self.names = joint_names(model)

    def unknown(self, field: str, joint: str) -> ValueError:
        return _field_error(field, f"unknown joint {joint!r}; joints are {', '.join(self.names)}")


def check_robot(sc: SpatialScenario, folder: Path | None = None) -> None:
    """Check the robot keys against the robot files; field errors name the key at fault.

    Args:
        folder: The scenario file's folder (relative ``urdf`` paths resolve in it); the
            working directory when None.
    """
    per_arm = [i for i, a in enumerate(sc.arms) if a.robot is not None]
    if sc.robot is not None and per_arm:
        raise _field_error(
            f"arms[{per_arm[0]}].robot",
            "a scenario gives either the top-level robot (one URDF holding both arms) or "
            "arms[k].robot for every arm, not both",
        )
    if sc.robot is None and not per_arm:
        raise _field_error(
            "robot",
            "missing: give robot (one URDF holding both arms) or arms[k].robot (each arm's "
            "own URDF and base pose)",
        )
    if sc.robot is not None:
        model, resolved = _model_of(sc.robot.urdf, "robot.urdf", folder)
        _set(sc.robot, "urdf", resolved)
        rob = _Robot(model, "robot", dict(sc.robot.locked))
        _check_locked(rob, sc, list(range(len(sc.arms))))
        owner: dict[str, str] = {}
        for i in range(len(sc.arms)):
            _check_arm(rob, sc, i, owner)
        _check_shared(rob, sc)
        for i in range(len(sc.arms)):
            _check_chain(rob, sc, i)
        return
    for i, arm in enumerate(sc.arms):
        if arm.robot is None:
            raise _field_error(
                f"arms[{i}].robot",
                f"missing: arm {sc.arms[per_arm[0]].name!r} has its own robot, so every arm "
                "needs one",
            )
        model, resolved = _model_of(arm.robot.urdf, f"arms[{i}].robot.urdf", folder)
        _set(arm.robot, "urdf", resolved)
        rob = _Robot(model, f"arms[{i}].robot", dict(arm.robot.locked))
        _unqualify(sc, i, rob)
        _check_locked(rob, sc, [i])
        _check_arm(rob, sc, i, {})
        _check_chain(rob, sc, i)
    for i in range(len(sc.arms)):
        _qualify(sc, i)


def _set(obj: Any, name: str, value: Any) -> None:
    """Rewrite a field of a frozen, already validated spec (see the module docstring)."""
    object.__setattr__(obj, name, value)


def _check_locked(rob: _Robot, sc: SpatialScenario, arms: list[int]) -> None:
    owner = {j: sc.arms[i].name for i in arms for j in sc.arms[i].joints}
    for j, v in rob.locked.items():
        f = f"{rob.where}.locked.{j}"
        if j not in rob.names:
            raise rob.unknown(f, j)
        if j in owner:
            raise _field_error(f, f"joint {j!r} is in arm {owner[j]!r}, it cannot be locked")
        nq = int(rob.model.joints[rob.model.getJointId(j)].nq)
        if nq != 1:
            raise _field_error(
                f,
                f"joint {j!r} has {nq} coordinates: one value cannot lock it (it is held "
                "at its neutral configuration when not listed)",
            )
        lim = outside_limits(rob.model, j, v)
        if lim is not None and not sc.allow_outside_limits:
            raise _field_error(
                f,
                f"locked joint {j!r} = {v:.6g} is outside its limits {lim} (URDF); set "
                "allow_outside_limits: true to accept it with a warning",
            )


def _check_arm(rob: _Robot, sc: SpatialScenario, i: int, owner: dict[str, str]) -> None:
    """Joint names exist, have one coordinate, belong to one arm; q within the limits."""
    arm = sc.arms[i]
    model = rob.model
    for k, j in enumerate(arm.joints):
        f = f"arms[{i}].joints[{k}]"
        if j not in rob.names:
            raise rob.unknown(f, j)
        jm = model.joints[model.getJointId(j)]
        if jm.nq != 1 or jm.nv != 1:
            raise _field_error(f, f"joint {j!r} has {jm.nv} degrees of freedom, not 1")
        if j in owner:
            raise _field_error(f, f"joint {j!r} is already in arm {owner[j]!r}")
        owner[j] = arm.name
    for k, (j, v) in enumerate(zip(arm.joints, arm.q or [], strict=False)):
        lim = outside_limits(model, j, v)
        if lim is not None and not sc.allow_outside_limits:
            raise _field_error(
                f"arms[{i}].q[{k}]",
                f"arm {arm.name!r} joint {j!r} = {v:.6g} is outside its limits {lim} (URDF); "
                "set allow_outside_limits: true to accept it with a warning",
            )


def _tip_path(rob: _Robot, arm: SpatialArmSpec, i: int) -> list[str]:
    """Joint names from the root to the arm's tip frame (universe excluded)."""
    model = rob.model
    if not model.existFrame(arm.tip.frame):
        raise _field_error(
            f"arms[{i}].tip.frame",
            f"unknown frame {arm.tip.frame!r}; frames moved by the arm's last joint are "
            f"{', '.join(_frames_of(model, arm.joints[-1:])) or '(none)'}",
        )
    parent = int(model.frames[model.getFrameId(arm.tip.frame)].parentJoint)
    return [rob.names[j - 1] for j in _supports(model, parent)]


def _check_shared(rob: _Robot, sc: SpatialScenario) -> None:
    """Refuse joints that move both arms' tips and are not locked (a humanoid's torso)."""
    paths = [set(_tip_path(rob, a, i)) for i, a in enumerate(sc.arms)]
    shared = [j for j in rob.names if j in paths[0] & paths[1] and j not in rob.locked]
    if shared:
        raise _field_error(
            "arms",
            f"joints {', '.join(shared)} move both arms' tips: arms that share joints are not "
            f"supported; lock them ({rob.where}.locked) or give each arm its own robot",
        )


def _check_chain(rob: _Robot, sc: SpatialScenario, i: int) -> None:
    """The chain is exactly the unlocked joints that move the tip, base to tip; every
    other joint on the way is locked; the virtual objects' links are moved by the arm."""
    arm = sc.arms[i]
    path = _tip_path(rob, arm, i)
    loose = [j for j in path if j not in arm.joints and j not in rob.locked]
    if loose:
        raise _field_error(
            f"arms[{i}].joints",
            f"joints {', '.join(loose)} lie between the base and the tip frame "
            f"{arm.tip.frame!r} but are neither in joints nor in {rob.where}.locked",
        )
    moving = [j for j in path if j in arm.joints]
    if moving != list(arm.joints):
        missing = [j for j in arm.joints if j not in moving]
        why = (
            f"joints {', '.join(missing)} do not move the tip frame {arm.tip.frame!r}"
            if missing
            else f"the joints must be listed base to tip: {', '.join(moving)}"
        )
        raise _field_error(f"arms[{i}].joints", why)
    frames = [str(f.name) for f in rob.model.frames]
    for n, vo in enumerate(sc.virtual_objects):
        if vo.arm != arm.name:
            continue
        links = _frames_of(rob.model, arm.joints)
        f = f"virtual_objects[{n}].link"
        if vo.link not in frames:
            raise _field_error(
                f, f"unknown link {vo.link!r}; links of arm {arm.name!r} are {', '.join(links)}"
            )
        if vo_link_index(rob.model, arm.joints, vo.link) == 0:
            raise _field_error(
                f,
                f"link {vo.link!r} is not moved by arm {arm.name!r}'s joints; its links are "
                f"{', '.join(links)}",
            )


def qualified(arm: str, name: str) -> str:
    """A joint or frame name of an arm's own robot in the combined model: ``arm/name``."""
    return f"{arm}/{name}"


def _unqualify(sc: SpatialScenario, i: int, rob: _Robot) -> None:
    """Accept names already qualified by this arm's name (a re-validated scenario)."""
    arm = sc.arms[i]
    p = f"{arm.name}/"

    def own(name: str, known: bool) -> str:
        return name[len(p) :] if name.startswith(p) and not known else name

    _set(arm, "joints", [own(j, j in rob.names) for j in arm.joints])
    _set(arm.tip, "frame", own(arm.tip.frame, rob.model.existFrame(arm.tip.frame)))
    for vo in sc.virtual_objects:
        if vo.arm == arm.name:
            _set(vo, "link", own(vo.link, rob.model.existFrame(vo.link)))


def _qualify(sc: SpatialScenario, i: int) -> None:
    arm = sc.arms[i]
    _set(arm, "joints", [qualified(arm.name, j) for j in arm.joints])
    _set(arm.tip, "frame", qualified(arm.name, arm.tip.frame))
    for vo in sc.virtual_objects:
        if vo.arm == arm.name:
            _set(vo, "link", qualified(arm.name, vo.link))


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


def vo_link_index(model: pin.Model, joints: list[str], link: str) -> int:
    """1-based index of the last chain joint that moves frame ``link`` (0: none does)."""
    parent = int(model.frames[model.getFrameId(link)].parentJoint)
    sup = set(_supports(model, parent))
    k = 0
    for i, j in enumerate(joints, start=1):
        if int(model.getJointId(j)) in sup:
            k = i
    return k
