"""A multi-point compliance servo in a MuJoCo loop: your controller, MuJoCo's physics.

The planar scenario of the paper: `mpcc.Controller` recomputes K_j from the measured
joint angles every millisecond and returns the servo torque; MuJoCo integrates the closed
chain (two arms holding the box). A small push on the box settles where the true
compliance of the closed chain says it should.

Run: ``python examples/controller_loop.py``
"""

from __future__ import annotations

import mujoco
import numpy as np

import mpcc
from mpcc.simulation import build_model

PUSH = np.array([0.0, -0.5, 0.0])  # on the box: fx, fy (N), moment (N·m), world axes


def main() -> float:
    """Run 3 s of closed-loop control; returns the box's relative error to C_true·F."""
    scenario = mpcc.load_scenario("planar-collision-avoidance")
    ctl = mpcc.Controller.from_scenario(scenario, method="exact")
    model, layout = build_model(scenario, ctl.q_ref, timestep=5e-4, solref_time=2e-3)
    data = mujoco.MjData(model)  # qpos is the joint angle; it starts at the closed posture
    for _ in range(6000):
        q = data.qpos[layout.arm_qpos]  # rad
        dq = data.qvel[layout.arm_dof]
        data.qfrc_applied[layout.arm_dof] = ctl.update(q, dq)  # N·m
        data.qfrc_applied[layout.object_dof] = PUSH  # the box's x, y, phi joints
        mujoco.mj_step(model, data)
    moved = (data.qpos - model.qpos0)[layout.object_qpos]  # the box's dx, dy (m), dphi (rad)
    sol = mpcc.solve(scenario, method="exact")
    assert sol.true.C is not None
    predicted = sol.true.C[-3:, -3:] @ PUSH  # the object block: the last 3 coordinates
    error = float(np.linalg.norm(moved - predicted) / np.linalg.norm(predicted))
    print(
        f"box moved {np.round(moved * 1e3, 3)} (mm, mm, mrad); C_true·F predicts "
        f"{np.round(predicted * 1e3, 3)}; relative difference {error:.2%}"
    )
    return error


if __name__ == "__main__":
    main()
