name: planar-collision-avoidance
description: >-
  The paper's section 4: two 5-link planar arms hold a box with point contacts with friction;
  link 3 of arm1 passes between two obstacles and carries a virtual object.
kind: planar
# Geometry (the paper gives none; ours, documented in docs/scenarios.md):
# bases 1 m apart, both arms pointing up at q = 0; a 0.4 m x 0.1 m box at 0.7 m height,
# held at the middle of its short sides. q closes the chain to 1e-12 m (obtained by
# inverse kinematics from q = ±[0.5, -0.4, -0.4, -0.5, -0.7]; mirror-symmetric).
arms:
  - name: arm1
    base: [-0.5, 0.0, 1.5707963267948966]
    links: &links
      - {length: 0.2, mass: 0.5, com: 0.1, inertia: 0.0015}
      - {length: 0.2, mass: 0.5, com: 0.1, inertia: 0.0015}
      - {length: 0.2, mass: 0.5, com: 0.1, inertia: 0.0015}
      - {length: 0.2, mass: 0.5, com: 0.1, inertia: 0.0015}
      - {length: 0.2, mass: 0.5, com: 0.1, inertia: 0.0015}
    q: [0.499694831807, -0.410327338015, -0.416277760265, -0.517226735125, -0.711812554735]
  - name: arm2
    base: [0.5, 0.0, 1.5707963267948966]
    links: *links
    q: [-0.499694831807, 0.410327338015, 0.416277760265, 0.517226735125, 0.711812554735]
object:
  pose: [0.0, 0.7, 0.0]
  mass: 5.0
  inertia: 0.5
  shape: {box: [0.4, 0.1]}
grasps:
  - {arm: arm1, point: [-0.2, 0.0], normal: [1.0, 0.0], contact: point_with_friction}
  - {arm: arm2, point: [0.2, 0.0], normal: [-1.0, 0.0], contact: point_with_friction}
virtual_objects:
  # middle of link 3 of arm1, x along the link; the obstacles lie on either side along y_vo
  - {name: vo1, arm: arm1, link: 3, offset: 0.1}
compliance:
  # C* = diag(0.01 m/N, 0.0005 m/N, 0.005 rad/(N m) | 0.01 m/N, 0.001 m/N, 0.1 rad/(N m))
  object: [0.01, 0.001, 0.1]
  virtual_objects:
    vo1: [0.01, 0.0005, 0.005]
weights: {object: 1.0, vo1: 1.0}
obstacles:
  # two discs, 0.03 m clear of link 3's axis on either side (link 3 points at 71.3 deg)
  - {name: obstacle-left, circle: {center: [-0.6668, 0.4984], radius: 0.06}}
  - {name: obstacle-right, circle: {center: [-0.4963, 0.4406], radius: 0.06}}
simulation:
  load: {object: [-5.0, -50.0, 0.0]}   # the paper's f_ext, world frame, at the object's centre of mass (N, N, N m)
