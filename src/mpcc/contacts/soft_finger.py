"""``soft_finger``: a point contact with friction that also resists twisting about the
normal (spatial only, l_c = 4): forces and the torsion about the normal."""

from mpcc.contacts.base import ContactType, FrictionCone, MujocoGrasp, Transmission

SOFT_FINGER = ContactType(
    name="soft_finger",
    summary="forces and the torsion about the normal",
    planar=None,  # in the plane the torsion axis is out of the plane: no such contact
    spatial=Transmission(
        rows=(0, 1, 2, 5), cone=FrictionCone(normal=2, tangential=(0, 1), torsional=5)
    ),
    # welded to a passive body that hinges about the tangents
    mujoco=MujocoGrasp(equality="weld", passive="hinge"),
    holds_orientation=False,
    condim=4,
    friction=0.5,
    torsional_friction=0.005,
)
