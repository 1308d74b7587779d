"""Real-time control: the multi-point compliance servo with K_j recomputed every tick.

:class:`Controller` (in :mod:`.controller`) is the public entry point (it hands spatial
scenarios to :class:`SpatialController`, :mod:`.spatial`: Pinocchio, gravity compensated);
:mod:`.planar` holds the closed-form planar kinematics, :mod:`.algebra` the SVD-free
``exact`` and ``paper`` stiffness, :mod:`.kernels` their compiled (numba) form,
:mod:`.engines` the backends.
"""

from mpcc.control.controller import Controller, check_compliance
from mpcc.control.engines import BACKENDS
from mpcc.control.planar import PlanarChain
from mpcc.control.spatial import SpatialController

__all__ = ["BACKENDS", "Controller", "PlanarChain", "SpatialController", "check_compliance"]
