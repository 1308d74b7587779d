"""What the 3-D view draws, gathered from the library: the closed posture, placements,
meshes and each controlled point's desired and realised compliance.

Everything is in world axes (m) at the closed posture the method's solution uses
(:func:`mpcc.solve.solve`): the links' meshes placed by the robot's body frames, the
chains through the joint origins (:meth:`mpcc.models.robot.Robot.chain_points`, as
:mod:`mpcc.viz.scene3d` draws them), the grasps' transmission frames, each virtual
object's frame and the object's. Planar scenarios are refused (their postures are
drawn by ``mpcc demo``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from mpcc.errors import ScenarioError
from mpcc.models.build import build_system
from mpcc.models.robot import Robot
from mpcc.models.system import DualArmSystem
from mpcc.models.virtual_object import virtual_object_frame
from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.robots import resolve_urdf
from mpcc.scenario.spatial import AnyScenario, SpatialScenario
from mpcc.simulation.spatial.wall import Wall, parse_walls
from mpcc.solve import Solution, solve
from mpcc.types import Matrix, Vector
from mpcc.viz.ellipsoid import translational_block
from mpcc.viz.meshes import CELL, Visuals, load_visuals


@dataclass(frozen=True)
class PlacedMesh:
    """A link mesh in the world: ``owner`` is an arm's name or ``"body"`` (fixed links),
    ``joint`` the robot model's joint that moves it."""

    owner: str
    joint: int
    link: str
    vertices: Matrix
    faces: np.ndarray


@dataclass(frozen=True)
class ContactMark:
    """A grasp: the arm, its contact type, the point and the inward unit normal (world, m)."""

    arm: str
    contact: str
    point: Vector
    normal: Vector


@dataclass(frozen=True)
class PointCompliance:
    """A controlled point: its frame (world) and translational blocks ``(3, 3)`` (m/N) of
    C* and of the true compliance (None: unbounded)."""

    name: str
    frame: pin.SE3
    desired: Matrix
    realised: Matrix | None
    relative_error: float | None


@dataclass(frozen=True)
class Scene3D:
    """Everything the 3-D view draws (world axes, m)."""

    scenario: str
    method: str
    arms: list[str]
    chains: list[Matrix]
    meshes: list[PlacedMesh]
    capsules: dict[str, list[tuple[int, str]]]
    object_pose: pin.SE3
    object_shape: dict[str, Any] | None
    contacts: list[ContactMark]
    points: list[PointCompliance]
    walls: list[Wall]
    mesh_notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def capsule_arms(self) -> list[str]:
        """The arms with a link drawn as a capsule."""
        return [a for a in self.arms if self.capsules.get(a)]


def capsule_segments(
    robot: Robot, q: Vector, meshes: list[PlacedMesh]
) -> dict[str, list[tuple[int, str]]]:
    """Per arm, the chain segments to draw as capsules, each ``(k, joint name)``: segment k
    runs from joint k's origin to the next joint's (the last to the tip) along the links
    joint k moves, and is a capsule when none of those links has a mesh (segments shorter
    than 1 mm are left out)."""
    moved = {m.joint for m in meshes}
    out = {}
    for arm, pts in zip(robot.arms, robot.chain_points(q), strict=True):
        out[arm.name] = [
            (k, str(robot.model.names[j]))
            for k, j in enumerate(arm.link_joints)
            if j not in moved and np.linalg.norm(pts[k + 1] - pts[k]) > 1e-3
        ]
    return out


@lru_cache(maxsize=4)
def _visuals(urdf: str, cell: float) -> Visuals:
    return load_visuals(urdf, cell)


def urdf_sources(sc: SpatialScenario) -> list[tuple[str, str]]:
    """The URDFs the robot's links come from, each with the prefix of its frame names in
    the robot's model: the top-level ``robot`` (no prefix), or each arm's own robot (names
    qualified as ``arm/link``)."""
    top = getattr(sc, "robot", None)
    if top is not None:
        return [(str(top.urdf), "")]
    own = [(a, getattr(a, "robot", None)) for a in sc.arms]
    return [(str(r.urdf), f"{a.name}/") for a, r in own if r is not None]


def place_meshes(
    robot: Robot, q: Vector, visuals: Visuals, prefix: str = ""
) -> tuple[list[PlacedMesh], list[str]]:
    """The visuals placed at ``q`` by their links' body frames (``prefix + link`` in the
    robot's model), each owned by the arm whose chain moves it; and the links the robot
    has no frame for.

    With an arm's own URDF (a ``prefix``), links that neither its chain moves nor are fixed
    to its root (those of the URDF's other arm, locked) are left out: they are another
    arm's, or a locked copy of it."""
    owner = {j: arm.name for arm in robot.arms for j in arm.link_joints}
    placed, missing = [], []
    for m in visuals.meshes:
        name = prefix + m.link
        if not robot.model.existFrame(name):
            missing.append(name)
            continue
        fr = robot.model.frames[robot.frame_id(name)]
        if prefix and m.moved and int(fr.parentJoint) not in owner:
            continue
        T = robot.placement(q, name)
        V = m.vertices @ np.asarray(T.rotation).T + np.asarray(T.translation)
        j = int(fr.parentJoint)
        placed.append(PlacedMesh(owner.get(j, "body"), j, m.link, V, m.faces))
    return placed, missing


def _contacts(sc: SpatialScenario, system: DualArmSystem) -> list[ContactMark]:
    out = []
    for g in system.grasps:
        w = g.world_placement(system.object_pose)
        R = np.asarray(w.rotation)
        arm = sc.arms[g.arm].name
        out.append(ContactMark(arm, g.contact.name, np.asarray(w.translation), R[:, 2]))
    return out


def point_compliances(sol: Solution, system: DualArmSystem) -> list[PointCompliance]:
    """Each controlled point's frame at the solution's posture and its translational
    blocks of C* and of the true compliance."""
    robot, q = system.robot, sol.q
    l = sol.task.dim
    C_true = sol.C_points
    errors = {e.name: e.relative_error for e in sol.true_errors}
    points = []
    for i, name in enumerate(sol.points):
        block = slice(i * l, (i + 1) * l)
        frame = (
            system.object_pose
            if name == "object"
            else robot.placement(q, virtual_object_frame(name))
        )
        points.append(
            PointCompliance(
                name,
                frame,
                translational_block(sol.C_star[block, block]),
                None if C_true is None else translational_block(C_true[block, block]),
                errors.get(name),
            )
        )
    return points


def gather_meshes(
    sc: SpatialScenario, robot: Robot, q: Vector, cell: float
) -> tuple[list[PlacedMesh], list[str]]:
    """Every URDF's visuals placed at ``q``, and notes on what did not load or place."""
    meshes: list[PlacedMesh] = []
    missing: list[str] = []
    notes: list[str] = []
    for urdf, prefix in urdf_sources(sc):
        try:
            path = resolve_urdf(urdf)
        except ValueError as exc:  # the model was built, so this is only the meshes' lookup
            notes.append(f"URDF {urdf!r} not found for its meshes ({exc})")
            continue
        visuals = _visuals(str(path), float(cell))
        placed, lost = place_meshes(robot, q, visuals, prefix)
        meshes += placed
        missing += lost
        notes += [f"visual model not read ({visuals.error})"] if visuals.error else []
        if visuals.skipped:
            notes.append(f"{len(visuals.skipped)} not drawn: {'; '.join(visuals.skipped)}")
    if missing:
        notes.append(f"links without a frame in the model: {', '.join(sorted(set(missing)))}")
    return meshes, notes


def build_scene(
    scenario: AnyScenario | str | Path, method: str = "exact", cell: float = CELL
) -> Scene3D:
    """Solve ``scenario`` with ``method`` and gather what the 3-D view draws.

    Raises:
        ScenarioError: the scenario is planar.
        MpccError: whatever solving it raises.
    """
    sc = load_any_scenario(scenario) if isinstance(scenario, str | Path) else scenario
    if not isinstance(sc, SpatialScenario):
        raise ScenarioError(
            f"mpcc view draws spatial scenarios; {sc.name!r} is planar (mpcc demo plots its "
            "postures)",
            field="kind",
        )
    sol = solve(sc, method)
    system = build_system(sc)
    robot, q = system.robot, sol.q
    meshes, notes = gather_meshes(sc, robot, q, cell)
    points = point_compliances(sol, system)
    walls, wall_warnings = parse_walls(sc.obstacles)
    return Scene3D(
        scenario=sc.name,
        method=sol.method,
        arms=[a.name for a in robot.arms],
        chains=robot.chain_points(q),
        meshes=meshes,
        capsules=capsule_segments(robot, q, meshes),
        object_pose=system.object_pose,
        object_shape=sc.object.shape,
        contacts=_contacts(sc, system),
        points=points,
        walls=walls,
        mesh_notes=notes,
        warnings=[*sol.warnings, *wall_warnings],
    )
