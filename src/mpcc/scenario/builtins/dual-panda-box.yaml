name: dual-panda-box
description: >-
  Two Franka Emika Pandas (one URDF, two base poses, 7+7 joints) hold a 1 kg box between
  them: the right hand grasps it rigidly, the open left hand pushes its face with a
  fingertip (frictionless); a virtual object on the left wrist.
kind: spatial
# Geometry (ours; documented in docs/scenarios.md). World: z up, the floor at z = 0. Both
# Pandas stand on the floor facing +x, their bases 0.8 m apart at y = +-0.4. The box
# (0.15 x 0.20 x 0.15 m, 1 kg) floats between them at (0.5, 0, 0.3), axes aligned with the
# world; the hands touch its side faces y = +-0.1 at the face centres. The right hand's
# tool centre point (panda_hand_tcp, between the fingers) holds its face rigidly. The left
# hand is open (both finger joints locked at their 0.04 m limit) and the tip of its left
# finger pushes the other face without friction: that fingertip lies 0.04 m off joint 7's
# axis, so joint 7 moves it along the normal (the TCP, on that axis, would not: see the
# counting below).
# Posture: `mpcc close` (the posture finder, src/mpcc/models/posture.py) from the middle of
# the joint ranges with 8 seeded restarts: each tool's z axis within 45 degrees of the
# inward normal, the posture with the best min(2 x limit margin, sigma_min / 0.05) kept;
# reproduced by tests/test_builtin_robots.py. q closes the chain to 1e-13 m with every
# joint at least 0.34 of its range from a limit.
# Counting (as for baxter-wall): the closed chain has d = m + l - L = 14 + 6 - (1 + 6) = 13
# free motions for nl = 12 controlled coordinates (box + one 6-D virtual object), and
# rank P N = 12, so exact realises C*. The virtual object is on panda_link6, moved by
# joints 1..6 (a 6-D point needs 6 joints below it: not the forearm, link 5). With it held
# still the left hand keeps joint 7 only, so its contact may transmit one component
# (frictionless) and joint 7 must move it along the normal; rank G_o = 6 then needs the
# rigid grasp on the right.
arms:
  - name: left
    robot:
      urdf: panda
      base: [0.0, 0.4, 0.0, 0.0, 0.0, 0.0]     # [x, y, z, rx, ry, rz]: m, rotation vector
      locked: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}   # hand open, m
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5,
             panda_joint6, panda_joint7]
    tip: {frame: panda_leftfinger, offset: [0.0, 0.0, 0.045]}   # the finger's tip, m
    q: [-0.031395335745, 0.251389592538, -0.209152011785, -1.972041273449, -0.890166504255,
        1.650721393454, 0.014636738898]
  - name: right
    robot:
      urdf: panda
      base: [0.0, -0.4, 0.0, 0.0, 0.0, 0.0]
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5,
             panda_joint6, panda_joint7]
    tip: {frame: panda_hand_tcp}
    q: [0.056822269353, 0.299580962821, 0.232592817404, -1.885598451351, 0.87803396607,
        1.743205153259, 0.0]
object:
  pose: [0.5, 0.0, 0.3, 0.0, 0.0, 0.0]   # position (m), rotation vector (rad)
  mass: 1.0
  inertia: [0.005208, 0.00375, 0.005208]   # solid box, about its centre, kg m^2
  shape: {box: [0.15, 0.20, 0.15]}
grasps:
  - {arm: left, point: [0.0, 0.1, 0.0], normal: [0.0, -1.0, 0.0], contact: frictionless}
  - {arm: right, point: [0.0, -0.1, 0.0], normal: [0.0, 1.0, 0.0], contact: rigid}
virtual_objects:
  # The left wrist centre: on joint 7's axis where it leaves link 6 (0.088 m along link 6's
  # x); rpy turns the frame so that z runs along joint 7's axis, towards the hand.
  - name: left_wrist
    arm: left
    link: panda_link6
    point: [0.088, 0.0, 0.0]
    rpy: [1.5707963267948966, 0.0, 0.0]
compliance:
  # Box: soft along x (away from the robots, a placing motion), stiff across the hands and
  # in every rotation.
  object: [0.005, 0.0005, 0.0005, 0.005, 0.005, 0.005]
  virtual_objects:
    # Stiff across the wrist (x, y) and in the tilts that swing it (rx, ry), so the wrist
    # keeps its place while the box moves; soft along and about the wrist axis (z, rz).
    left_wrist: [0.0002, 0.0002, 0.002, 0.002, 0.002, 0.02]
