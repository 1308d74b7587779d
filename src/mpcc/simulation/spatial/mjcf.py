r"""The MuJoCo model of a spatial scenario, built in memory from the reduced Pinocchio model.

Kinematics and inertias are exactly Pinocchio's (:func:`mpcc.models.urdf.build_spatial_robot`;
no meshes are read):

* **One body per Pinocchio joint**, child of its parent joint's body, placed at the joint's
  placement composed with its motion at the closed posture θ(0) (``data.liMi``). The joint
  is a hinge (revolute) or a slide (prismatic) along the axis of Pinocchio's motion
  subspace, with ``ref`` = θ_i(0), so ``qpos`` *is* the joint value of the scenario.
* **Inertia**: ``model.inertias[j]`` (mass, lever, rotational inertia about the centre of
  mass in the joint frame) as an ``inertial`` with ``fullinertia``; fixed links the
  reduction merged are included. Visuals are capsules between joint origins (massless).
* **Gravity** is the scenario's ``gravity`` (or the ``gravity`` setting). Every arm body has
  ``gravcomp="1"``: MuJoCo applies minus each body's weight at its centre of mass, through
  the tree onto the arm joints, i.e. exactly g(θ) of :mod:`mpcc.models.gravity`.
* **The object** is a free body (``freejoint``) at its pose, its centre of mass at the frame
  origin, the scenario's mass and inertia.
* **Grasps** (:mod:`.grasps`) by contact type, virtual objects as massless child bodies with
  their origin at the point (``xfrc_applied`` acts at a body's centre of mass, here the
  origin), tips as sites. 2m fixed tendons over the arm joints carry the servo
  (:mod:`mpcc.simulation.impedance`). Contacts are disabled: walls are drawn, not enforced.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from mpcc.models.system import DualArmSystem
from mpcc.models.urdf import tip_frame
from mpcc.models.virtual_object import virtual_object_frame
from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.config import SimulationError
from mpcc.simulation.mjcf_parts import add_servo_tendons, fmt, mjcf_root
from mpcc.simulation.spatial.grasps import add_grasps
from mpcc.simulation.spatial.wall import Wall, wall_boxes
from mpcc.types import Vector

LINK_RADIUS = 0.03
"""Radius of the drawn capsules, m (visual only)."""
__all__ = ["LINK_RADIUS", "build_spatial_mjcf", "fmt", "place"]


def place(el: ET.Element, M: pin.SE3) -> None:
    """Set an element's ``pos`` and ``quat`` (MuJoCo's w, x, y, z) from a placement."""
    x, y, z, w = np.asarray(pin.Quaternion(np.asarray(M.rotation)).coeffs())
    el.set("pos", fmt(*np.asarray(M.translation)))
    el.set("quat", fmt(w, x, y, z))


def _joint_axis(system: DualArmSystem, data: pin.Data, j: int) -> tuple[str, Vector]:
    """MuJoCo joint type and unit axis of Pinocchio joint ``j`` (one dof)."""
    S = np.asarray(data.joints[j].S).reshape(6)
    lin, ang = S[:3], S[3:]
    name = system.robot.model.names[j]
    if np.linalg.norm(ang) > 1e-12 and np.linalg.norm(lin) < 1e-12:
        return "hinge", ang / np.linalg.norm(ang)
    if np.linalg.norm(lin) > 1e-12 and np.linalg.norm(ang) < 1e-12:
        return "slide", lin / np.linalg.norm(lin)
    raise SimulationError(
        f"joint {name!r} is neither revolute about its origin nor prismatic", field="robot"
    )


def build_spatial_mjcf(
    sc: SpatialScenario,
    system: DualArmSystem,
    q0: Vector,
    *,
    gravity: Vector,
    walls: list[Wall],
    timestep: float = 1e-3,
    solref_time: float = 2e-3,
) -> str:
    """MJCF text of a closed spatial scenario at θ(0) = ``q0`` ``(m,)`` (rad or m).

    Args:
        system: The scenario's (closed) system; its robot is the reduced Pinocchio model.
        gravity: ``(3,)`` m/s², world axes.
        walls: Drawn as boxes around their holes (no physics).
        timestep: s. solref_time: time constant of the grasp constraints, s.
    """
    robot = system.robot
    model = robot.model
    data = model.createData()
    qm = robot.model_q(np.asarray(q0, dtype=float))
    pin.forwardKinematics(model, data, qm)
    root = mjcf_root(sc.name, timestep=timestep, gravity=gravity, solref_time=solref_time)
    world = ET.SubElement(root, "worldbody")
    bodies: dict[int, ET.Element] = {0: world}
    for j in range(1, model.njoints):
        parent = int(model.parents[j])
        body = ET.SubElement(bodies[parent], "body", name=str(model.names[j]), gravcomp="1")
        place(body, data.liMi[j])
        kind, axis = _joint_axis(system, data, j)
        ET.SubElement(
            body,
            "joint",
            name=str(model.names[j]),
            type=kind,
            axis=fmt(*axis),
            ref=fmt(qm[model.joints[j].idx_q]),
        )
        inertia = model.inertias[j]
        I = np.asarray(inertia.inertia)
        ET.SubElement(
            body,
            "inertial",
            pos=fmt(*np.asarray(inertia.lever)),
            mass=fmt(inertia.mass),
            fullinertia=fmt(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]),
        )
        bodies[j] = body
        # visual: a capsule from the parent's origin to this joint's origin
        if parent:
            _capsule(bodies[parent], np.asarray(data.liMi[j].translation))
    for arm in sc.arms:
        fr = model.frames[model.getFrameId(tip_frame(arm.name))]
        site = ET.SubElement(bodies[int(fr.parentJoint)], "site", name=f"{arm.name}/tip")
        place(site, fr.placement)
        site.set("size", "0.01")
        _capsule(bodies[int(fr.parentJoint)], np.asarray(fr.placement.translation))
    for v in sc.virtual_objects:
        fr = model.frames[model.getFrameId(virtual_object_frame(v.name))]
        vo = ET.SubElement(bodies[int(fr.parentJoint)], "body", name=f"vo/{v.name}")
        place(vo, fr.placement)
        # massless, with its centre of mass (where xfrc_applied acts) at its origin
        ET.SubElement(vo, "inertial", pos="0 0 0", mass="0", diaginertia="0 0 0")
        ET.SubElement(vo, "site", name=f"vo/{v.name}", size="0.015", rgba="0.2 0.8 0.2 1")
    obj = _object(world, sc)
    tip_bodies = {}
    for arm in sc.arms:
        fr = model.frames[model.getFrameId(tip_frame(arm.name))]
        tip_bodies[arm.name] = (str(model.names[int(fr.parentJoint)]), fr.placement)
    add_grasps(root, obj, sc, system, tip_bodies)
    for w in walls:
        for i, (c, half) in enumerate(wall_boxes(w)):
            ET.SubElement(
                world,
                "geom",
                name=f"wall/{w.name}/{i}",
                type="box",
                pos=fmt(*c),
                size=fmt(*half),
                rgba="0.6 0.5 0.4 0.4",
            )
    add_servo_tendons(root, [name for a in sc.arms for name in a.joints])
    return ET.tostring(root, encoding="unicode")


def _capsule(body: ET.Element, to: np.ndarray) -> None:
    if np.linalg.norm(to) > 1e-6:
        ET.SubElement(
            body,
            "geom",
            type="capsule",
            size=fmt(LINK_RADIUS),
            fromto=fmt(0, 0, 0, *to),
            rgba="0.7 0.1 0.1 1",
        )


def _object(world: ET.Element, sc: SpatialScenario) -> ET.Element:
    p = np.asarray(sc.object.pose, dtype=float)
    obj = ET.SubElement(world, "body", name="object")
    place(obj, pin.SE3(np.asarray(pin.exp3(p[3:])), p[:3].copy()))
    ET.SubElement(obj, "freejoint", name="object")
    I = np.asarray(sc.object.inertia, dtype=float)
    ET.SubElement(
        obj,
        "inertial",
        pos="0 0 0",
        mass=fmt(sc.object.mass),
        fullinertia=fmt(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]),
    )
    shape = sc.object.shape or {}
    if "box" in shape:
        ET.SubElement(obj, "geom", type="box", size=fmt(*(0.5 * np.asarray(shape["box"]))))
    elif "sphere" in shape:
        ET.SubElement(obj, "geom", type="sphere", size=fmt(shape["sphere"]))
    return obj
