"""``rigid``: the tip holds the object (l_c = 3 planar, 6 spatial): every force and moment,
pulling too."""

from mpcc.contacts.base import ContactType, MujocoGrasp, Transmission

RIGID = ContactType(
    name="rigid",
    summary="every force and moment",
    planar=Transmission(rows=(0, 1, 2), cone=None),
    spatial=Transmission(rows=(0, 1, 2, 3, 4, 5), cone=None),
    mujoco=MujocoGrasp(equality="weld"),
    holds_orientation=True,
    condim=None,  # a weld, not a contact
)
