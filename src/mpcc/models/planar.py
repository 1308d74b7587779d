"""Planar arms as Pinocchio models: chains of revolute-z joints in the world's xy plane.

Link i of an arm follows joint i and points along the joint frame's x axis; joint i+1 sits
at ``(length_i, 0, 0)`` in joint i's frame. The arm's base pose ``[x, y, angle]`` places
joint 1, so the absolute angle of link i is ``angle + q1 + ... + qi`` as the scenario
contract says. Link inertias are those of the scenario (mass, centre of mass on the
link's axis, moment of inertia about the z axis at the centre of mass).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mpcc.models.robot import ArmChain, Robot
from mpcc.models.task_space import PLANAR, planar_placement
from mpcc.scenario.schema import ArmSpec


def tip_frame(arm: str) -> str:
    """Name of the tip frame of ``arm``."""
    return f"{arm}/tip"


def build_planar_robot(arms: list[ArmSpec]) -> Robot:
    """One Pinocchio model holding every arm of the list, each hanging from the world."""
    model = pin.Model()
    model.name = "planar-dual-arm"
    chains: list[ArmChain] = []
    start = 0
    for arm in arms:
        parent = 0
        joints: list[int] = []
        for i, link in enumerate(arm.links):
            if i == 0:
                placement = planar_placement(*arm.base)
            else:
                placement = pin.SE3(np.eye(3), np.array([arm.links[i - 1].length, 0.0, 0.0]))
            parent = model.addJoint(
                parent, pin.JointModelRZ(), placement, f"{arm.name}/joint{i + 1}"
            )
            # Rotational inertia: only I_zz matters in the plane; I_xx = I_yy = I_zz keeps
            # the 3-D tensor physically valid (triangle inequality) for 3-D engines.
            inertia = pin.Inertia(
                link.mass, np.array([link.com, 0.0, 0.0]), np.eye(3) * link.inertia
            )
            model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
            model.addFrame(
                pin.Frame(
                    f"{arm.name}/link{i + 1}", parent, 0, pin.SE3.Identity(), pin.FrameType.BODY
                )
            )
            joints.append(parent)
        model.addFrame(
            pin.Frame(
                tip_frame(arm.name),
                parent,
                0,
                pin.SE3(np.eye(3), np.array([arm.links[-1].length, 0.0, 0.0])),
                pin.FrameType.OP_FRAME,
            )
        )
        n = len(arm.links)
        chains.append(
            ArmChain(arm.name, slice(start, start + n), tip_frame(arm.name), tuple(joints))
        )
        start += n
    model.gravity = pin.Motion.Zero()  # a horizontal plane, as in the paper
    return Robot(model, chains, PLANAR)
