"""From a validated :class:`mpcc.scenario.Scenario` to a :class:`DualArmSystem`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from mpcc.contacts import contact_type
from mpcc.errors import ScenarioError
from mpcc.models.contacts import contact_model, transmission_placement
from mpcc.models.grasp import Grasp
from mpcc.models.planar import build_planar_robot
from mpcc.models.system import DualArmSystem
from mpcc.models.task_space import TaskSpace, planar_placement
from mpcc.models.virtual_object import VirtualObject, virtual_object_frame
from mpcc.scenario.schema import Scenario
from mpcc.scenario.spatial import SpatialScenario


def friction_of(spec: Any, task: TaskSpace) -> dict[str, float | None]:
    """A grasp spec's friction coefficients, each defaulting to its contact type's where
    the type's friction cone has that component (else None)."""
    kind = contact_type(spec.contact)
    t = kind.transmission(task.dim)
    cone = None if t is None else t.cone
    mu = getattr(spec, "friction", None)
    mu_t = getattr(spec, "torsional_friction", None)
    return {
        "friction": (kind.friction if mu is None else float(mu))
        if cone is not None and cone.tangential
        else None,
        "torsional_friction": (kind.torsional_friction if mu_t is None else float(mu_t))
        if cone is not None and cone.torsional is not None
        else None,
    }


def build_grasps(specs: Sequence[Any], arm_names: list[str], task: TaskSpace) -> list[Grasp]:
    """The grasps of a scenario (either kind), in arm order, each knowing its field."""
    return sorted(
        (
            Grasp(
                arm=arm_names.index(g.arm),
                contact=contact_model(task, g.contact),
                placement=transmission_placement(task, np.array(g.point), np.array(g.normal)),
                field=f"grasps[{k}]",
                **friction_of(g, task),
            )
            for k, g in enumerate(specs)
        ),
        key=lambda g: g.arm,
    )


def build_system(scenario: Scenario | SpatialScenario) -> DualArmSystem:
    """The dual-arm system a scenario describes (not yet closed: see ``close_chain``)."""
    if isinstance(scenario, SpatialScenario):
        from mpcc.models.urdf import build_spatial_system

        return build_spatial_system(scenario)
    if scenario.kind != "planar":
        raise ScenarioError("only planar scenarios are supported", field="kind")
    robot = build_planar_robot(scenario.arms)
    task = robot.task
    names = scenario.arm_names
    grasps = build_grasps(scenario.grasps, names, task)
    vos = []
    for v in scenario.virtual_objects:
        frame = virtual_object_frame(v.name)
        robot.add_frame(frame, v.arm, v.link, pin.SE3(np.eye(3), np.array([v.offset, 0.0, 0.0])))
        vos.append(VirtualObject(v.name, names.index(v.arm), v.link, frame))
    return DualArmSystem(robot, planar_placement(*scenario.object.pose), grasps, vos)
