"""``frictionless``: the tip pushes along the normal only (l_c = 1 planar and spatial)."""

from mpcc.contacts.base import ContactType, FrictionCone, MujocoGrasp, Transmission

FRICTIONLESS = ContactType(
    name="frictionless",
    summary="normal force",
    planar=Transmission(rows=(1,), cone=FrictionCone(normal=1)),
    spatial=Transmission(rows=(2,), cone=FrictionCone(normal=2)),
    # the tip point on a passive body that slides along the tangents
    mujoco=MujocoGrasp(equality="connect", passive="slide"),
    holds_orientation=False,
    condim=1,
)
