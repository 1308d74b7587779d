"""Closed-chain dynamics of a scenario in MuJoCo under the paper's servo (eq. 51).

Data flows one way: scenario → models → analysis/methods → **simulation** → report.
"""

from mpcc.simulation.config import SimConfig, SimulationError, parse_config
from mpcc.simulation.mjcf import MjLayout, build_mjcf, build_model
from mpcc.simulation.prediction import Prediction, linear_prediction
from mpcc.simulation.result import History, SimulationResult
from mpcc.simulation.run import simulate

__all__ = [
    "History",
    "MjLayout",
    "Prediction",
    "SimConfig",
    "SimulationError",
    "SimulationResult",
    "build_mjcf",
    "build_model",
    "linear_prediction",
    "parse_config",
    "simulate",
]
