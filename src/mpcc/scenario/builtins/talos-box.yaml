name: talos-box
description: >-
  PAL Robotics TALOS (one URDF holding both 7-joint arms, torso locked) holds a 1 kg box
  in front of its pelvis: the right hand grasps it rigidly, a fingertip of the left
  gripper pushes it without friction; a virtual object on the left wrist.
kind: spatial
# Geometry (ours; documented in docs/scenarios.md). World = TALOS' base_link (the pelvis,
# held fixed): x forward, y to the robot's left, z up (m); legs, head and both grippers
# locked at 0 (legs straight), the torso locked straight (its two joints move
# both arms, so an arm cannot own them). The box (0.15 x 0.20 x 0.15 m, 1 kg) sits at
# (0.4, 0, 0.1), axes aligned with the world; the hands touch its side faces y = +-0.1 at
# the face centres. The right hand holds its face rigidly at a point 0.12 m out of the
# wrist's tool frame (wrist_right_ft_tool_link, whose -z runs out of the hand: rpy turns
# the tip so that its z does). The left gripper's first fingertip
# (gripper_left_fingertip_1_link, 0.22 m beyond arm_left_7_joint and off its axis, so that
# joint moves it along the normal) pushes the other face.
# Posture: `mpcc close` (the posture finder, src/mpcc/models/posture.py) from the middle of
# the joint ranges with 8 seeded restarts: each tip's z axis within 45 degrees of the
# inward normal, the posture with the best min(2 x limit margin, sigma_min / 0.05) kept;
# reproduced by tests/test_builtin_robots.py. q closes the chain to 1e-13 m with every
# joint at least 0.17 of its range from a limit (the issue's arm_left_4_joint, limits
# [-2.356, 0], at -1.82).
# Counting (as for baxter-wall and dual-panda-box): d = 14 + 6 - (1 + 6) = 13 free motions
# for nl = 12 controlled coordinates, rank P N = 12, so exact realises C*. The virtual
# object is on arm_left_6_link (moved by arm_left_1..6: six joints), so with it held still
# the left hand keeps arm_left_7_joint only, and the left contact may transmit one
# component (frictionless); rank G_o = 6 then needs the rigid grasp on the right.
robot:
  urdf: talos
  locked:                 # the torso (shared by both arms) and the grippers, rad
    torso_1_joint: 0.0
    torso_2_joint: 0.0
    gripper_left_joint: 0.0
    gripper_right_joint: 0.0
arms:
  - name: left
    joints: [arm_left_1_joint, arm_left_2_joint, arm_left_3_joint, arm_left_4_joint,
             arm_left_5_joint, arm_left_6_joint, arm_left_7_joint]
    tip: {frame: gripper_left_fingertip_1_link, rpy: [3.141592653589793, 0.0, 0.0]}
    q: [-0.492603159917, 1.250520801167, -0.6858679329, -1.823694663273, -0.550520787085,
        0.235228162327, -0.122547446973]
  - name: right
    joints: [arm_right_1_joint, arm_right_2_joint, arm_right_3_joint, arm_right_4_joint,
             arm_right_5_joint, arm_right_6_joint, arm_right_7_joint]
    tip: {frame: wrist_right_ft_tool_link, offset: [0.0, 0.0, -0.12],
          rpy: [3.141592653589793, 0.0, 0.0]}
    q: [0.532196201894, -1.192418175999, 0.485663761067, -1.934800139796, -0.203993927211,
        0.183794782448, -0.112992833038]
object:
  pose: [0.4, 0.0, 0.1, 0.0, 0.0, 0.0]   # position (m), rotation vector (rad)
  mass: 1.0
  inertia: [0.005208, 0.00375, 0.005208]   # solid box, about its centre, kg m^2
  shape: {box: [0.15, 0.20, 0.15]}
grasps:
  - {arm: left, point: [0.0, 0.1, 0.0], normal: [0.0, -1.0, 0.0], contact: frictionless}
  - {arm: right, point: [0.0, -0.1, 0.0], normal: [0.0, 1.0, 0.0], contact: rigid}
virtual_objects:
  # The left wrist centre (where arm_left_5..7's axes meet, the origin of arm_left_6_link);
  # rpy turns the frame so that z runs towards the hand (the link's -z).
  - name: left_wrist
    arm: left
    link: arm_left_6_link
    rpy: [3.141592653589793, 0.0, 0.0]
compliance:
  # Box: soft along x (away from the robot), stiff across the hands and in every rotation.
  object: [0.005, 0.0005, 0.0005, 0.005, 0.005, 0.005]
  virtual_objects:
    # Stiff across the wrist (x, y) and in the tilts that swing it (rx, ry); soft along and
    # about the wrist axis (z, rz).
    left_wrist: [0.0002, 0.0002, 0.002, 0.002, 0.002, 0.02]
