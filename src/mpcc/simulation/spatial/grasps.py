r"""The grasps of a spatial scenario as MuJoCo equality constraints, as each contact type
declares (:class:`mpcc.contacts.MujocoGrasp`).

Each contact transmits the components its H selects (:mod:`mpcc.models.contacts`,
transmission frame at the contact point: z along the inward normal, x and y tangent); the
MuJoCo model lets the tip and the object move apart along the others:

========================  ====  ===========================================================
contact                   l_c   MuJoCo
========================  ====  ===========================================================
``rigid``                 6     ``weld`` object – tip
``point_with_friction``   3     ``connect`` (tip point on the object; rotations free)
``soft_finger``           4     a passive body at the contact with two hinges about the
                                tangents x, y, ``weld`` to the tip (forces and the torsion
                                about the normal pass)
``frictionless``          1     a passive body sliding along the tangents x, y at the
                                contact, ``connect`` to the tip (only the normal force)
========================  ====  ===========================================================

The passive bodies weigh :data:`PASSIVE_MASS` and are gravity-compensated, so the object's
weight is its own. The model is built at the closed posture, so every constraint holds
there (MuJoCo takes the welds' relative poses at ``qpos0``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from mpcc.models.system import DualArmSystem
from mpcc.scenario.spatial import SpatialScenario

PASSIVE_MASS = 1e-3
"""Mass of a grasp's passive body, kg (rotational inertia 1e-9 kg·m² about each axis)."""


def _fmt(*xs: float) -> str:
    return " ".join(f"{float(x):.17g}" for x in xs)


def _passive(obj: ET.Element, k: int, placement: pin.SE3, kind: str) -> str:
    """A passive body at the transmission frame with two joints along/about its x and y."""
    name = f"grasp{k}/passive"
    x, y, z, w = np.asarray(pin.Quaternion(np.asarray(placement.rotation)).coeffs())
    body = ET.SubElement(
        obj,
        "body",
        name=name,
        pos=_fmt(*np.asarray(placement.translation)),
        quat=_fmt(w, x, y, z),
        gravcomp="1",
    )
    for axis, label in (("1 0 0", "x"), ("0 1 0", "y")):
        ET.SubElement(body, "joint", name=f"grasp{k}/{label}", type=kind, axis=axis)
    ET.SubElement(
        body, "inertial", pos="0 0 0", mass=_fmt(PASSIVE_MASS), diaginertia="1e-9 1e-9 1e-9"
    )
    return name


def add_grasps(
    root: ET.Element,
    obj: ET.Element,
    sc: SpatialScenario,
    system: DualArmSystem,
    tip_bodies: dict[str, tuple[str, pin.SE3]],
) -> None:
    """Add each grasp's passive body (under ``obj``) and equality constraint (under ``root``).

    Args:
        root: The ``mujoco`` element.
        obj: The object's body element.
        tip_bodies: Arm name → (body holding the tip, tip placement in that body).
    """
    eq = ET.SubElement(root, "equality")
    for k, g in enumerate(system.grasps):
        arm = sc.arms[g.arm].name
        body, tip = tip_bodies[arm]
        anchor = _fmt(*np.asarray(tip.translation))
        real = g.contact.kind.mujoco
        other = "object" if real.passive is None else _passive(obj, k, g.placement, real.passive)
        # a weld's anchor is in body2, a connect's in body1: the tip's body either way
        pair = (other, body) if real.equality == "weld" else (body, other)
        ET.SubElement(
            eq, real.equality, name=f"grasp/{arm}", body1=pair[0], body2=pair[1], anchor=anchor
        )
