name: baxter-wall-two-wrists
description: >-
  baxter-wall with a virtual object on each wrist, as Fig. 1 asks: both forearms stiff
  across their holes. The closed chain has 13 free motions for 18 controlled coordinates,
  so no joint stiffness realises C*: exact gives the weighted least-squares answer and
  says which blocks it misses.
kind: spatial
# Everything as in baxter-wall (geometry, posture, contacts, the box's C*; see that file and
# docs/scenarios.md) plus right_wrist, the mirror image of left_wrist on right_lower_forearm,
# where the right forearm crosses the wall plane (0.5072, -0.3828, 0.05).
# Counting: d = m + l - L = 14 + 6 - 7 = 13 free motions, nl = 6 + 6 + 6 = 18 controlled
# coordinates: rank P N <= 13 < 18. Measured (mpcc solve, exact): left_wrist met, right_wrist
# 9 % off, the box 81 % off with equal weights; raise weights.object to trade the wrists
# for the box.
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
  # The mirror image on the right forearm (between joints right_w1 and right_w2).
  - name: right_wrist
    arm: right
    link: right_lower_forearm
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
    right_wrist: [0.0001, 0.0001, 0.005, 0.001, 0.001, 0.05]
obstacles:
  - type: wall
    plane: {point: [0.5072, 0.0, 0.0], normal: [1.0, 0.0, 0.0]}
    thickness: 0.02
    extent: {y: [-0.9, 0.9], z: [-0.5, 0.8]}
    holes:
      - {center: [0.5072, 0.3828, 0.0134], radius: 0.07, arm: left}
      - {center: [0.5072, -0.3828, 0.05], radius: 0.07, arm: right}
