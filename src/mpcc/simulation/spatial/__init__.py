"""Simulating spatial scenarios (``kind: spatial``) in MuJoCo.

The model is built from the reduced Pinocchio model (:mod:`.mjcf`, :mod:`.layout`,
:mod:`.grasps`), the servo is the paper's spring with gravity compensation
(:mod:`.gravity`), and :func:`simulate_spatial` (:mod:`.run`) returns the planar
:class:`~mpcc.simulation.result.SimulationResult` with 6-D vectors
(:class:`~.result.SpatialSimulationResult`).
"""

from mpcc.simulation.spatial.config import SpatialConfig, parse_spatial_config
from mpcc.simulation.spatial.layout import SpatialLayout, build_spatial_model
from mpcc.simulation.spatial.mjcf import build_spatial_mjcf
from mpcc.simulation.spatial.result import SpatialSimulationResult
from mpcc.simulation.spatial.run import simulate_spatial

__all__ = [
    "SpatialConfig",
    "SpatialLayout",
    "SpatialSimulationResult",
    "build_spatial_mjcf",
    "build_spatial_model",
    "parse_spatial_config",
    "simulate_spatial",
]
