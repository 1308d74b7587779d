"""Your own dual-arm robot: two Franka Pandas from one URDF name, no joint angles given.

Each arm carries its own URDF and base pose (`arms[k].robot`); `q` is left out, so mpcc's
posture finder closes the chain within the joint limits. `exact` then gives the joint
stiffness that realises the desired compliance at the box and at the left wrist, and
`solve` reports every joint's torque under the box's weight against its effort limit.

Run: ``python examples/own_robot.py``
"""

from __future__ import annotations

import numpy as np
import yaml

import mpcc

SCENARIO = """
name: my-two-pandas
kind: spatial
arms:
  - name: left
    robot: {urdf: panda, base: [0.0, 0.4, 0.0, 0.0, 0.0, 0.0],
            locked: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}}
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5,
             panda_joint6, panda_joint7]
    tip: {frame: panda_leftfinger, offset: [0.0, 0.0, 0.045]}
  - name: right
    robot: {urdf: panda, base: [0.0, -0.4, 0.0, 0.0, 0.0, 0.0]}
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5,
             panda_joint6, panda_joint7]
    tip: {frame: panda_hand_tcp}
object:
  pose: [0.45, 0.0, 0.35, 0.0, 0.0, 0.0]
  mass: 0.8
  inertia: [0.004, 0.003, 0.004]
  shape: {box: [0.15, 0.20, 0.15]}
grasps:
  - {arm: left, point: [0.0, 0.1, 0.0], normal: [0.0, -1.0, 0.0], contact: frictionless}
  - {arm: right, point: [0.0, -0.1, 0.0], normal: [0.0, 1.0, 0.0], contact: rigid}
virtual_objects:
  - {name: left_wrist, arm: left, link: panda_link6, point: [0.088, 0.0, 0.0],
     rpy: [1.5707963267948966, 0.0, 0.0]}
compliance:
  object: [0.005, 0.0005, 0.0005, 0.005, 0.005, 0.005]
  virtual_objects:
    left_wrist: [0.0002, 0.0002, 0.002, 0.002, 0.002, 0.02]
"""


def main() -> mpcc.Solution:
    """Close, solve and print; returns the solution."""
    scenario = mpcc.scenario_from_dict(yaml.safe_load(SCENARIO))
    sol = mpcc.solve(scenario, method="exact")
    print(f"closed posture found: {sol.closure.q.round(3).tolist()} rad")
    for e in sol.true_errors:
        print(f"  {e.name:10s} true compliance off C* by {e.relative_error:.1e}")
    t = sol.joint_torques
    if t is not None:
        i = int(np.argmax(np.abs(t.torque) / t.limit))
        print(
            f"most loaded joint ({t.where}): {t.joints[i]} at {t.torque[i]:.2f} N·m "
            f"of its {t.limit[i]:.0f} N·m effort limit"
        )
    return sol


if __name__ == "__main__":
    main()
