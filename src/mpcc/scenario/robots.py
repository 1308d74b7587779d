"""Robot models by name or path: the built-in catalogue, finding a URDF and reading it.

A spatial scenario's ``urdf`` (top-level ``robot.urdf`` or an arm's ``arms[k].robot.urdf``)
is a built-in robot's name (:data:`BUILTIN_ROBOTS`, URDFs of the installed
``example-robot-data`` distribution, found with :mod:`importlib.metadata` and read offline)
or a URDF path, relative to the scenario file's folder. The file is read with Pinocchio
(kinematics and inertias; meshes are never opened). A ``continuous`` joint is read as a
``revolute`` one without position limits, so every joint has one coordinate.
"""

from __future__ import annotations

import importlib.metadata as md
import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import pinocchio as pin

DISTRIBUTION = "example-robot-data"
"""The distribution the built-in robots' URDFs come from."""

_ROBOTS = "share/example-robot-data/robots/"


class ArmSuggestion(NamedTuple):
    """One arm of a built-in robot: what ``arms[k]`` can name.

    Attributes:
        label: The arm's name in the robot (``left``, ``right``, ``arm``).
        joints: Its joint chain, base to tip (URDF names).
        tip: A tip frame (a flange or tool frame of the URDF).
        lock: Joints between the robot's root and this arm's base (a torso, a lift):
            they must be locked (``locked``) for the arm to be a chain of its own.
    """

    label: str
    joints: tuple[str, ...]
    tip: str
    lock: tuple[str, ...] = ()


class BuiltinRobot(NamedTuple):
    """A built-in robot: its URDF (path end among the distribution's files) and arms."""

    urdf: str
    arms: tuple[ArmSuggestion, ...]
    description: str


def _chain(prefix: str, n: int, suffix: str = "") -> tuple[str, ...]:
    return tuple(f"{prefix}{i}{suffix}" for i in range(1, n + 1))


_UR = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", *_chain("wrist_", 3, "_joint"))
_PR2 = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "upper_arm_roll_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
)
_BAXTER = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")

BUILTIN_ROBOTS: dict[str, BuiltinRobot] = {
    "baxter": BuiltinRobot(
        "baxter_description/urdf/baxter.urdf",
        tuple(
            ArmSuggestion(side, tuple(f"{side}_{j}" for j in _BAXTER), f"{side}_gripper")
            for side in ("left", "right")
        ),
        "Rethink Robotics Baxter, two 7-joint arms",
    ),
    "talos": BuiltinRobot(
        "talos_data/robots/talos_reduced.urdf",
        tuple(
            ArmSuggestion(
                side,
                _chain(f"arm_{side}_", 7, "_joint"),
                f"wrist_{side}_ft_tool_link",
                ("torso_1_joint", "torso_2_joint"),
            )
            for side in ("left", "right")
        ),
        "PAL Robotics TALOS humanoid (reduced), two 7-joint arms on a 2-joint torso",
    ),
    "panda": BuiltinRobot(
        "panda_description/urdf/panda.urdf",
        (ArmSuggestion("arm", _chain("panda_joint", 7), "panda_hand_tcp"),),
        "Franka Emika Panda, one 7-joint arm",
    ),
    "ur5": BuiltinRobot(
        "ur_description/urdf/ur5_robot.urdf",
        (ArmSuggestion("arm", _UR, "tool0"),),
        "Universal Robots UR5, one 6-joint arm",
    ),
    "ur10": BuiltinRobot(
        "ur_description/urdf/ur10_robot.urdf",
        (ArmSuggestion("arm", _UR, "tool0"),),
        "Universal Robots UR10, one 6-joint arm",
    ),
    "kinova": BuiltinRobot(
        "kinova_description/robots/kinova.urdf",
        (ArmSuggestion("arm", _chain("j2s6s200_joint_", 6), "j2s6s200_end_effector"),),
        "Kinova Jaco2 (j2s6s200), one 6-joint arm",
    ),
    "xarm": BuiltinRobot(
        "xarm_description/urdf/xarm7.urdf",
        (ArmSuggestion("arm", _chain("joint", 7), "link_eef"),),
        "UFACTORY xArm7, one 7-joint arm",
    ),
    "pr2": BuiltinRobot(
        "pr2_description/urdf/pr2.urdf",
        tuple(
            ArmSuggestion(
                side,
                tuple(f"{side[0]}_{j}" for j in _PR2),
                f"{side[0]}_gripper_tool_frame",
                ("torso_lift_joint",),
            )
            for side in ("left", "right")
        ),
        "Willow Garage PR2, two 7-joint arms on a prismatic torso lift",
    ),
    "tiago_pro": BuiltinRobot(
        "tiago_pro_description/robots/tiago_pro.urdf",
        tuple(
            ArmSuggestion(
                side,
                _chain(f"arm_{side}_", 7, "_joint"),
                f"arm_{side}_tool_link",
                ("torso_lift_joint",),
            )
            for side in ("left", "right")
        ),
        "PAL Robotics TIAGo Pro, two 7-joint arms on a prismatic torso lift",
    ),
}
"""Built-in robot names → their URDF in :data:`DISTRIBUTION` and suggested arms."""


class RobotFileError(ValueError):
    """A robot name or path that cannot be found or read (the caller names the field)."""


def _builtin_path(name: str) -> Path:
    suffix = _ROBOTS + BUILTIN_ROBOTS[name].urdf
    try:
        files = md.files(DISTRIBUTION) or []
    except md.PackageNotFoundError:
        raise RobotFileError(
            f"built-in robot {name!r} needs the {DISTRIBUTION!r} package installed"
        ) from None
    for f in files:
        if str(f).replace("\\", "/").endswith(suffix):
            return Path(str(f.locate()))
    raise RobotFileError(f"the {DISTRIBUTION!r} package has no {suffix}")


def resolve_urdf(name: str, folder: Path | None = None) -> Path:
    """The URDF file of a built-in robot's name or of a path.

    Args:
        name: A key of :data:`BUILTIN_ROBOTS`, or a path; a relative path is taken in
            ``folder`` (the scenario file's folder), else in the working directory.

    Raises:
        RobotFileError: Neither a built-in name nor an existing file; the message names
            the path tried.
    """
    if name in BUILTIN_ROBOTS:
        return _builtin_path(name)
    path = Path(name).expanduser()
    if not path.is_absolute() and folder is not None:
        path = folder / path
    if path.is_file():
        return path.resolve()
    if path.is_dir():
        raise RobotFileError(f"{str(path.resolve())!r} is a directory, not a URDF file")
    raise RobotFileError(
        f"no such file {str(path.resolve())!r}, and no built-in robot is called {name!r}; "
        f"built-ins are {', '.join(BUILTIN_ROBOTS)}"
    )


def _revolute_continuous(text: str) -> str:
    """The URDF text with every ``continuous`` joint made ``revolute`` without limits."""
    root = ET.fromstring(text)
    for joint in root.iter("joint"):
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            lim = joint.find("limit")
            if lim is None:
                lim = ET.SubElement(joint, "limit", effort="0", velocity="0")
            lim.set("lower", "-1e308")
            lim.set("upper", "1e308")
    return ET.tostring(root, encoding="unicode")


@lru_cache(maxsize=16)
def read_model(path: str) -> pin.Model:
    """The full Pinocchio model of a URDF file (cached: copy it before changing it).

    Raises:
        RobotFileError: The file is not a URDF Pinocchio can read.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
        return pin.buildModelFromXML(_revolute_continuous(text))
    except (OSError, UnicodeDecodeError, ET.ParseError, RuntimeError, ValueError) as exc:
        first = (str(exc).strip().splitlines() or ["cannot parse"])[0]
        raise RobotFileError(f"cannot read URDF {path!r}: {first}") from None


class RobotEntry(NamedTuple):
    """A built-in robot as ``mpcc robots`` lists it.

    Attributes:
        name: Its ``urdf:`` name.
        robot: The catalogue entry.
        path: The URDF file found, or None.
        problem: Why it cannot be used here (not installed, unreadable), or None.
    """

    name: str
    robot: BuiltinRobot
    path: Path | None
    problem: str | None


def robot_catalogue() -> list[RobotEntry]:
    """Every built-in robot, whether its URDF is installed and reads here."""
    out = []
    for name, robot in BUILTIN_ROBOTS.items():
        try:
            path = _builtin_path(name)
            read_model(str(path))
        except RobotFileError as exc:
            out.append(RobotEntry(name, robot, None, str(exc)))
            continue
        out.append(RobotEntry(name, robot, path, None))
    return out
