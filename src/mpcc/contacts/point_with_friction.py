"""``point_with_friction``: a point contact with friction, the paper's contact (l_c = 2
planar, 3 spatial): normal and tangential forces, no moment."""

from mpcc.contacts.base import ContactType, FrictionCone, MujocoGrasp, Transmission

POINT_WITH_FRICTION = ContactType(
    name="point_with_friction",
    summary="normal and tangential forces",
    planar=Transmission(rows=(0, 1), cone=FrictionCone(normal=1, tangential=(0,))),
    spatial=Transmission(rows=(0, 1, 2), cone=FrictionCone(normal=2, tangential=(0, 1))),
    # the tip point on the object, rotations free
    mujoco=MujocoGrasp(equality="connect"),
    holds_orientation=False,
    condim=3,
    friction=0.5,
)
