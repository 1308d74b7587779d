name: baxter-wall
description: >-
  Baxter (URDF from example-robot-data, 7+7 joints) holds a box beyond a wall, both hands
  reaching through holes in it; the right hand grasps rigidly, the open left gripper pushes
  with a fingertip (frictionless); a virtual object on the left wrist where it passes the wall.
kind: spatial
# Geometry (ours, after the paper's Fig. 1; documented in docs/scenarios.md). World = Baxter's
# base frame: x forward, y to the robot's left, z up (m). The wall is the plane x = 0.5072
# (0.02 m thick) between the torso and the box; each wrist (the link between joints w1 and
# w2) passes through a round hole of radius 0.07 m with axis along x, centred where the
# wrist's axis crosses the wall plane: (0.5072, 0.3828, 0.0134) left, (0.5072, -0.3828, 0.05)
# right. The box (0.20 x 0.30 x 0.20 m, 2 kg) sits beyond the wall at (0.78, 0, 0.05), axes
# aligned with the world. Both hands approach it diagonally (gripper z along (1, -+1, 0)/sqrt 2,
# gripper y up) and touch its side faces y = +-0.15 at 0.04 m behind the face centres: the
# right gripper's centre holds the face rigidly; the left gripper is open (finger joints
# locked at 0.020833 m) and its left fingertip pushes the face without friction.
# Posture: inverse kinematics (mpcc.models.urdf.reach_poses: damped least squares on each
# tip's position and each gripper's orientation) from Baxter's untucked pose s1 = -0.55,
# e1 = 1.28, w1 = 0.26 (others 0) with a null-space pull towards it; reproduced by
# tests/test_spatial.py. q closes the chain to 1e-12 m.
# Counting (why these contacts and one virtual object, see docs/scenarios.md): the closed
# chain has d = m + l - L = 14 + 6 - (1 + 6) = 13 free motions for nl = 12 controlled
# coordinates (box + one 6-D virtual object), and rank P N = 12, so exact realises C*.
# A 6-D point needs 6 joints below it (here left_s0..left_w1); with it held still the box
# must keep 6 free motions through the remaining joint w2 and the left contact, which
# leaves that contact at most one transmitted component: frictionless, so the right hand
# must grasp rigidly for rank G_o = 6. Two 6-D virtual objects (nl = 18) cannot be
# realised at all: d = 20 - L >= 18 would need L <= 2 < 6 = rank G_o.
robot:
  urdf: baxter
  locked:                 # every joint outside the chains; unlisted ones would be locked at 0
    head_pan: 0.0
    l_gripper_l_finger_joint: 0.020833    # left gripper open (its limit), m
    l_gripper_r_finger_joint: 0.0
    r_gripper_l_finger_joint: 0.0
    r_gripper_r_finger_joint: 0.0
arms:
  - name: left
    joints: [left_s0, left_s1, left_e0, left_e1, left_w0, left_w1, left_w2]
    tip: {frame: l_gripper_l_finger_tip}
    q: [-0.194066520879, -0.13024669327, -0.222869836021, 1.728067329657, 1.336933292358,
        -1.360877138039, 1.644198178074]
  - name: right
    joints: [right_s0, right_s1, right_e0, right_e1, right_w0, right_w1, right_w2]
    tip: {frame: right_gripper}
    q: [-0.705958100648, 0.63408475022, 1.080249759688, 1.690528938427, 0.046665434302,
        0.430757919203, -0.822644024327]
object:
  pose: [0.78, 0.0, 0.05, 0.0, 0.0, 0.0]   # position (m), rotation vector (rad)
  mass: 2.0
  inertia: [0.021667, 0.013333, 0.021667]   # solid box, about its centre, kg m^2
  shape: {box: [0.20, 0.30, 0.20]}
grasps:
  - {arm: left, point: [-0.04, 0.15, 0.0], normal: [0.0, -1.0, 0.0], contact: frictionless}
  - {arm: right, point: [-0.04, -0.15, 0.0], normal: [0.0, 1.0, 0.0], contact: rigid}
virtual_objects:
  # On left_lower_forearm (the wrist, moved by left_s0..left_w1), halfway between joints w1
  # and w2, where the wrist crosses the wall plane. The link's x axis runs along the wrist;
  # rpy turns the frame so that z points along the wrist, towards the hand.
  - name: left_wrist
    arm: left
    link: left_lower_forearm
    point: [0.05799, 0.0, 0.0]
    rpy: [0.0, 1.5707963267948966, 0.0]
compliance:
  # Box, insertion-like: soft along the box's x (the push direction, away from the robot),
  # stiff in the other translations and in every rotation.
  object: [0.005, 0.0002, 0.0002, 0.002, 0.002, 0.002]
  virtual_objects:
    # Stiff towards the hole's rim (x, y: across the wrist) and about the axes that would
    # swing the wrist into it (rx, ry); soft along the wrist (z) and about it (rz).
    left_wrist: [0.0001, 0.0001, 0.005, 0.001, 0.001, 0.05]
obstacles:
  - type: wall
    plane: {point: [0.5072, 0.0, 0.0], normal: [1.0, 0.0, 0.0]}
    thickness: 0.02
    extent: {y: [-0.9, 0.9], z: [-0.5, 0.8]}
    holes:
      - {center: [0.5072, 0.3828, 0.0134], radius: 0.07, arm: left}
      - {center: [0.5072, -0.3828, 0.05], radius: 0.07, arm: right}
