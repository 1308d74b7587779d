"""The MuJoCo model of a planar scenario (MJCF built in memory).

Conventions (all SI):

* The arms move in the world xy plane; every joint is a hinge about z. Gravity is **zero**:
  the plane is horizontal, as in the paper's simulation, so gravity does no work on any
  planar motion.
* Each link is a body whose frame sits at its joint, x along the link. The bodies are laid
  out at the scenario's closed posture θ(0), and each hinge has ``ref`` = θ_i(0), so that
  ``qpos`` *is* the joint angle of the scenario (qpos0 = θ(0)).
* The object is planar: slide x, slide y (world axes) and a hinge about z at its frame
  origin (its centre of mass), not a free joint, so the planar grasp constraints are not
  redundant in 3-D. Its qpos is [dx, dy, dphi] from the initial pose.
* Grasps as each contact type declares (:class:`mpcc.contacts.MujocoGrasp`):
  ``point_with_friction`` is a ``connect`` (tip point = contact point; its out-of-plane
  row is identically zero), ``rigid`` a ``weld``, ``frictionless`` a light passive body
  sliding along the contact tangent on the object plus a ``connect`` (which leaves the
  rotation free: the passive hinge).
* Virtual objects are child bodies of (negligible) mass 1e-9 kg centred at their point,
  so that loads (``xfrc_applied``, applied at a body's centre of mass) act there.
* 2m fixed tendons over the arm joints carry the servo (see :mod:`.impedance`).
* Obstacles are drawn as cylinders; contacts are disabled (the model is bilateral and the
  obstacles are not physical: the clearance is measured, not enforced).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

from mpcc.contacts import contact_type
from mpcc.models.task_space import rot2
from mpcc.scenario.schema import Scenario
from mpcc.simulation.mjcf_parts import SOLIMP, add_servo_tendons, fmt, mjcf_root
from mpcc.types import Vector

SLIDER_MASS = 1e-3
"""Mass of the passive body of a frictionless contact, kg (its inertia 1e-9 kg·m²)."""

__all__ = ["SLIDER_MASS", "SOLIMP", "MjLayout", "build_mjcf", "build_model"]
_f = fmt


def _zquat(angle: float) -> str:
    return _f(math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


@dataclass(frozen=True)
class MjLayout:
    """Where the scenario's quantities live in the MuJoCo model.

    Attributes:
        arm_qpos: qpos address of each arm joint, scenario joint order, ``(m,)``.
        arm_dof: dof address of each arm joint, ``(m,)``.
        object_qpos: qpos addresses of the object's [x, y, phi] joints, ``(3,)``.
        object_dof: their dof addresses, ``(3,)``.
        object_body: Body id of the object.
        vo_bodies: Virtual-object name → body id (origin at the point, x along the link).
        link_bodies: Per arm, the body id of each link, base to tip.
        tip_sites: Per arm, the site id of its tip.
        link_names: ``arm/linkI`` for every link, in ``link_bodies`` order (flattened).
        q0: θ(0), the closed posture the model is built at, ``(m,)`` rad.
        object_pose0: The object's initial [x, y, angle], (m, m, rad).
    """

    arm_qpos: np.ndarray
    arm_dof: np.ndarray
    object_qpos: np.ndarray
    object_dof: np.ndarray
    object_body: int
    vo_bodies: dict[str, int]
    link_bodies: list[list[int]]
    tip_sites: list[int]
    link_names: list[str]
    q0: Vector
    object_pose0: Vector


def build_mjcf(scenario: Scenario, q0: Vector, *, timestep: float, solref_time: float) -> str:
    """MJCF text of the scenario at the closed posture ``q0`` ``(m,)`` rad.

    Args:
        timestep: Integration time step, s.
        solref_time: Time constant of the equality constraints, s (≥ 2 timestep for
            MuJoCo to honour it).
    """
    root = mjcf_root(
        scenario.name, timestep=timestep, gravity=(0.0, 0.0, 0.0), solref_time=solref_time
    )
    world = ET.SubElement(root, "worldbody")
    vos = {(v.arm, v.link): [] for v in scenario.virtual_objects}  # type: dict
    for v in scenario.virtual_objects:
        vos[(v.arm, v.link)].append(v)
    k = 0
    tip_body: dict[str, str] = {}
    for arm in scenario.arms:
        parent = world
        for i, link in enumerate(arm.links):
            name = f"{arm.name}/link{i + 1}"
            if i == 0:
                pos, angle = (arm.base[0], arm.base[1], 0.0), arm.base[2] + q0[k]
            else:
                pos, angle = (arm.links[i - 1].length, 0.0, 0.0), q0[k]
            body = ET.SubElement(parent, "body", name=name, pos=_f(*pos), quat=_zquat(angle))
            ET.SubElement(
                body,
                "joint",
                name=f"{arm.name}/q{i + 1}",
                type="hinge",
                axis="0 0 1",
                ref=_f(q0[k]),
            )
            ET.SubElement(
                body,
                "inertial",
                pos=_f(link.com, 0, 0),
                mass=_f(link.mass),
                diaginertia=_f(link.inertia, link.inertia, link.inertia),
            )
            ET.SubElement(
                body, "geom", type="capsule", size="0.01", fromto=_f(0, 0, 0, link.length, 0, 0)
            )
            for v in vos.get((arm.name, i + 1), []):
                vo_body = ET.SubElement(body, "body", name=f"vo/{v.name}", pos=_f(v.offset, 0, 0))
                # its centre of mass at the point, so that xfrc_applied acts there
                ET.SubElement(
                    vo_body, "inertial", pos="0 0 0", mass="1e-9", diaginertia="1e-15 1e-15 1e-15"
                )
            if i == len(arm.links) - 1:
                ET.SubElement(body, "site", name=f"{arm.name}/tip", pos=_f(link.length, 0, 0))
                tip_body[arm.name] = name
            parent = body
            k += 1
    _object(world, scenario)
    for ob in scenario.obstacles:
        circle = ob.get("circle") if isinstance(ob, dict) else None
        if isinstance(circle, dict) and "center" in circle and "radius" in circle:
            cx, cy = (float(c) for c in circle["center"])
            ET.SubElement(
                world,
                "geom",
                name=f"obstacle/{ob.get('name', len(world))}",
                type="cylinder",
                pos=_f(cx, cy, 0),
                size=_f(float(circle["radius"]), 0.02),
                rgba="0.6 0.2 0.2 0.5",
            )
    add_servo_tendons(
        root, [f"{a.name}/q{i + 1}" for a in scenario.arms for i in range(len(a.links))]
    )
    eq = ET.SubElement(root, "equality")
    for g_i, g in enumerate(scenario.grasps):
        arm = next(a for a in scenario.arms if a.name == g.arm)
        anchor = _f(arm.links[-1].length, 0, 0)  # on the tip's link
        real = contact_type(g.contact).mujoco
        other = f"grasp{g_i}/slider" if real.passive else "object"
        # a weld's anchor is in body2, a connect's in body1: the tip's link either way
        pair = (other, tip_body[g.arm]) if real.equality == "weld" else (tip_body[g.arm], other)
        ET.SubElement(
            eq, real.equality, name=f"grasp/{g.arm}", body1=pair[0], body2=pair[1], anchor=anchor
        )
    return ET.tostring(root, encoding="unicode")


def _object(world: ET.Element, scenario: Scenario) -> None:
    ox, oy, oa = scenario.object.pose
    obj = ET.SubElement(world, "body", name="object", pos=_f(ox, oy, 0))
    for axis, jname in (("1 0 0", "object/x"), ("0 1 0", "object/y")):
        ET.SubElement(obj, "joint", name=jname, type="slide", axis=axis)
    ET.SubElement(obj, "joint", name="object/phi", type="hinge", axis="0 0 1")
    i_o = scenario.object.inertia
    ET.SubElement(
        obj, "inertial", pos="0 0 0", mass=_f(scenario.object.mass), diaginertia=_f(i_o, i_o, i_o)
    )
    shape = scenario.object.shape or {}
    if "box" in shape:
        w, h = shape["box"]
        ET.SubElement(obj, "geom", type="box", size=_f(w / 2, h / 2, 0.01), quat=_zquat(oa))
    elif "circle" in shape:
        ET.SubElement(obj, "geom", type="cylinder", size=_f(shape["circle"], 0.01))
    rot = rot2(oa)
    for g_i, g in enumerate(scenario.grasps):
        p = rot @ np.array(g.point)
        passive = contact_type(g.contact).mujoco.passive
        if passive is not None:  # joint along (slide) or about (hinge) the tangent
            n = rot @ np.array(g.normal)
            tangent = (n[1], -n[0], 0.0)
            slider = ET.SubElement(obj, "body", name=f"grasp{g_i}/slider", pos=_f(p[0], p[1], 0))
            ET.SubElement(
                slider, "joint", name=f"grasp{g_i}/slide", type=passive, axis=_f(*tangent)
            )
            ET.SubElement(
                slider, "inertial", pos="0 0 0", mass=_f(SLIDER_MASS), diaginertia="1e-9 1e-9 1e-9"
            )


def build_model(
    scenario: Scenario, q0: Vector, *, timestep: float, solref_time: float
) -> tuple[mujoco.MjModel, MjLayout]:
    """Compile the scenario's MuJoCo model at the closed posture ``q0`` and map its indices."""
    model = mujoco.MjModel.from_xml_string(
        build_mjcf(scenario, q0, timestep=timestep, solref_time=solref_time)
    )

    def jid(name: str) -> int:
        return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name))

    def bid(name: str) -> int:
        return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name))

    joints = [jid(f"{a.name}/q{i + 1}") for a in scenario.arms for i in range(len(a.links))]
    obj_joints = [jid(n) for n in ("object/x", "object/y", "object/phi")]
    layout = MjLayout(
        arm_qpos=np.array([model.jnt_qposadr[j] for j in joints]),
        arm_dof=np.array([model.jnt_dofadr[j] for j in joints]),
        object_qpos=np.array([model.jnt_qposadr[j] for j in obj_joints]),
        object_dof=np.array([model.jnt_dofadr[j] for j in obj_joints]),
        object_body=bid("object"),
        vo_bodies={v.name: bid(f"vo/{v.name}") for v in scenario.virtual_objects},
        link_bodies=[
            [bid(f"{a.name}/link{i + 1}") for i in range(len(a.links))] for a in scenario.arms
        ],
        tip_sites=[
            int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{a.name}/tip"))
            for a in scenario.arms
        ],
        link_names=[f"{a.name}/link{i + 1}" for a in scenario.arms for i in range(len(a.links))],
        q0=np.asarray(q0, dtype=float).copy(),
        object_pose0=np.array(scenario.object.pose, dtype=float),
    )
    return model, layout
