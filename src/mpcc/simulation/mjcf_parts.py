"""MJCF parts both task spaces' models share: number format, options, defaults, servo tendons.

Both models integrate with ``implicitfast`` and MuJoCo's Newton solver at a tight tolerance
(1e-13, dense Jacobian), have contacts disabled (obstacles and walls are drawn, not
enforced) and energy on (for the monitor), massless geoms by default, and equality (grasp)
constraints as hard as MuJoCo allows (:data:`SOLIMP`, solref time constant
``solref_time``). The servo is 2m fixed tendons over the arm joints whose coefficients are
set at run time (:mod:`mpcc.simulation.impedance`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

from mpcc.types import Vector

SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
"""Equality-constraint impedance: as hard as MuJoCo allows (d = 0.9999)."""


def fmt(*xs: float) -> str:
    """Numbers as MJCF text, 17 significant digits (exact doubles)."""
    return " ".join(f"{float(x):.17g}" for x in xs)


def mjcf_root(
    name: str, *, timestep: float, gravity: Sequence[float] | Vector, solref_time: float
) -> ET.Element:
    """A ``mujoco`` element with the shared compiler, option and default blocks.

    Args:
        name: The model's name.
        timestep: Integration time step, s.
        gravity: ``(3,)`` m/s², world axes.
        solref_time: Time constant of the equality constraints, s (≥ 2 timestep for
            MuJoCo to honour it).
    """
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    opt = ET.SubElement(
        root,
        "option",
        timestep=fmt(timestep),
        gravity=fmt(*gravity),
        integrator="implicitfast",
        solver="Newton",
        tolerance="1e-13",
        iterations="200",
        ls_iterations="50",
        jacobian="dense",
    )
    ET.SubElement(opt, "flag", contact="disable", energy="enable")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", contype="0", conaffinity="0", density="0")
    ET.SubElement(default, "equality", solref=fmt(solref_time, 1.0), solimp=fmt(*SOLIMP))
    return root


def add_servo_tendons(root: ET.Element, joint_names: Sequence[str]) -> None:
    """2m fixed tendons ``servo0`` … over the m arm joints (scenario order), with zero
    coefficients, stiffness and damping: the servo's terms, written at run time."""
    tendon = ET.SubElement(root, "tendon")
    for i in range(2 * len(joint_names)):
        fixed = ET.SubElement(tendon, "fixed", name=f"servo{i}", stiffness="0", damping="0")
        for j in joint_names:
            ET.SubElement(fixed, "joint", joint=j, coef="0")
