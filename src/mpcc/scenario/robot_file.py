"""The robot file a spatial scenario names: finding it and checking the scenario against it.

A spatial scenario's ``robot.urdf`` is a built-in model name (:data:`BUILTIN_MODELS`, read
offline from an installed package) or a URDF path. Validation reads the file with
Pinocchio (kinematics only) and checks the joint chains, locked joints, tip frames and
virtual-object links against it, so a bad name fails while loading, with a one-line
error naming the key. The model layer (:mod:`mpcc.models.urdf`) builds the robot from the
same file through :func:`full_model`.
"""

from __future__ import annotations

import importlib.metadata as md
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import pinocchio as pin

if TYPE_CHECKING:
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
    from mpcc.scenario.schema import _FieldError  # schema imports this module's users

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


def joint_names(model: pin.Model) -> list[str]:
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
    names = joint_names(model)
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
        if vo_link_index(model, arm.joints, vo.link) == 0:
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


def vo_link_index(model: pin.Model, joints: list[str], link: str) -> int:
    """1-based index of the last chain joint that moves frame ``link`` (0: none does)."""
    parent = int(model.frames[model.getFrameId(link)].parentJoint)
    sup = set(_supports(model, parent))
    k = 0
    for i, j in enumerate(joints, start=1):
        if int(model.getJointId(j)) in sup:
            k = i
    return k
