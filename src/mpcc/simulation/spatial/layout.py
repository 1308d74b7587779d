"""Where a spatial scenario's quantities live in its MuJoCo model (:mod:`.mjcf`)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mpcc.models.system import DualArmSystem
from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.mjcf import MjLayout
from mpcc.simulation.spatial.mjcf import build_spatial_mjcf
from mpcc.simulation.spatial.wall import Wall
from mpcc.types import Vector


@dataclass(frozen=True)
class SpatialLayout(MjLayout):
    """Where a spatial scenario's quantities live in the MuJoCo model.

    The planar fields keep their meaning where it carries over (``arm_qpos``, ``arm_dof``,
    ``object_body``, ``vo_bodies``, ``tip_sites``, ``q0``); ``object_qpos`` ``(7,)`` and
    ``object_dof`` ``(6,)`` are the free joint's; ``object_pose0`` is the scenario's
    ``[x, y, z, rx, ry, rz]``; ``link_bodies`` are, per arm, the bodies of its chain joints
    (base to tip) and ``link_names`` their joint names.

    Attributes:
        arm_bodies: Every body of the arms (gravity-compensated), ids.
        passive_dofs: dof addresses of the grasps' passive joints.
        arm_names: The arms, scenario order.
        gravity: The model's gravitational acceleration ``(3,)``, m/s², world axes.
    """

    arm_bodies: np.ndarray
    passive_dofs: np.ndarray
    arm_names: list[str]
    gravity: Vector


def build_spatial_model(
    sc: SpatialScenario,
    system: DualArmSystem,
    q0: Vector,
    *,
    gravity: Vector,
    walls: list[Wall] | None = None,
    timestep: float = 1e-3,
    solref_time: float = 2e-3,
) -> tuple[mujoco.MjModel, SpatialLayout]:
    """Compile the model of :func:`build_spatial_mjcf` and map its indices."""
    xml = build_spatial_mjcf(
        sc,
        system,
        q0,
        gravity=np.asarray(gravity, dtype=float),
        walls=walls or [],
        timestep=timestep,
        solref_time=solref_time,
    )
    model = mujoco.MjModel.from_xml_string(xml)

    def jid(name: str) -> int:
        return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name))

    def bid(name: str) -> int:
        return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))

    joints = [jid(j) for a in sc.arms for j in a.joints]
    fj = jid("object")
    obj_body = bid("object")
    pin_model = system.robot.model
    arm_bodies = [bid(str(pin_model.names[j])) for j in range(1, pin_model.njoints)]
    passive = [
        int(model.jnt_dofadr[j])
        for j in range(model.njnt)
        if str(model.joint(j).name).startswith("grasp")
    ]
    layout = SpatialLayout(
        arm_qpos=np.array([model.jnt_qposadr[j] for j in joints]),
        arm_dof=np.array([model.jnt_dofadr[j] for j in joints]),
        object_qpos=int(model.jnt_qposadr[fj]) + np.arange(7),
        object_dof=int(model.jnt_dofadr[fj]) + np.arange(6),
        object_body=obj_body,
        vo_bodies={v.name: bid(f"vo/{v.name}") for v in sc.virtual_objects},
        link_bodies=[[bid(j) for j in a.joints] for a in sc.arms],
        tip_sites=[
            int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{a.name}/tip"))
            for a in sc.arms
        ],
        link_names=[j for a in sc.arms for j in a.joints],
        q0=np.asarray(q0, dtype=float).copy(),
        object_pose0=np.asarray(sc.object.pose, dtype=float),
        arm_bodies=np.array(arm_bodies, dtype=int),
        passive_dofs=np.array(passive, dtype=int),
        arm_names=list(sc.arm_names),
        gravity=np.asarray(gravity, dtype=float).copy(),
    )
    return model, layout
