r"""Gravity compensation of the spatial servo, split between MuJoCo and a feed-forward.

The servo is :math:`\tau = K_j(\theta_r - \theta) - B_j\dot\theta + g(\theta) + \tau_o`
(:mod:`mpcc.models.gravity`). In the MuJoCo model g(θ) is realised natively by
``gravcomp="1"`` on every arm body: MuJoCo applies minus each body's weight at its centre
of mass and maps it onto the joints through the tree, which is exactly Pinocchio's
generalized gravity of the arms (:func:`mpcc.models.gravity.arm_gravity`;
:func:`gravcomp_torque` reads it back for the check). τ_o, the constant feed-forward that
carries the object, goes into ``qfrc_applied``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mpcc.models.gravity import arm_gravity
from mpcc.models.robot import Robot
from mpcc.simulation.spatial.layout import SpatialLayout
from mpcc.types import Vector


def gravcomp_torque(
    model: mujoco.MjModel, layout: SpatialLayout, q: Vector, data: mujoco.MjData | None = None
) -> Vector:
    """MuJoCo's gravity compensation on the arm joints at posture ``q`` ``(m,)``, N·m.

    Args:
        data: Scratch data (a fresh one when None); its state is overwritten.
    """
    d = data if data is not None else mujoco.MjData(model)
    d.qpos[:] = model.qpos0
    d.qpos[layout.arm_qpos] = q
    d.qvel[:] = 0.0
    mujoco.mj_forward(model, d)
    return np.asarray(d.qfrc_gravcomp[layout.arm_dof], dtype=float).copy()


def gravcomp_error(
    model: mujoco.MjModel, layout: SpatialLayout, robot: Robot, postures: list[Vector]
) -> float:
    """Largest |MuJoCo's compensation − g(θ)| over ``postures`` (rad), N·m."""
    d = mujoco.MjData(model)
    return max(
        float(np.abs(gravcomp_torque(model, layout, q, d) - arm_gravity(robot, q)).max())
        for q in postures
    )
