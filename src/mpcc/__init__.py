"""mpcc: multi-point compliance control of dual-arm robots.

The flat public API. Data flows one way: scenario → models → analysis / methods → report.
"""

from mpcc.analysis import (
    BlockError,
    TrueCompliance,
    block_errors,
    grasp_stiffness,
    joint_compliance,
    model_compliance,
    true_compliance,
)
from mpcc.errors import (
    ClosureError,
    MeasurementError,
    MethodError,
    ModelError,
    MpccError,
    NumericalError,
    ScenarioError,
)
from mpcc.methods import METHODS, ExactMethod, Method, PaperMethod, Problem, Synthesis, get_method
from mpcc.models import (
    ChainMatrices,
    DualArmSystem,
    PostureOptions,
    Robot,
    build_system,
    close_chain,
    close_system,
)
from mpcc.scenario import (
    Scenario,
    builtin_scenarios,
    load_any_scenario,
    load_scenario,
    scenario_from_dict,
)
from mpcc.scenario.spatial import SpatialScenario
from mpcc.solve import Solution, analyze, desired_compliance, prepare, solve

__version__ = "0.1.0"

# The simulation (MuJoCo, matplotlib) loads on first use, keeping `import mpcc` light.
_LAZY = {
    "SimulationError": "mpcc.simulation",
    "SimulationResult": "mpcc.simulation",
    "simulate": "mpcc.simulation",
    "run_demo": "mpcc.demo",
    # the real-time controller and the batched analysis load numba on first use
    "Controller": "mpcc.control",
    "SpatialController": "mpcc.control",
    "BatchAnalysis": "mpcc.batch",
    "batch_stiffness": "mpcc.batch",
    "batch_true_compliance": "mpcc.batch",
    "closed_postures": "mpcc.batch",
}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'mpcc' has no attribute {name!r}")


__all__ = [
    "METHODS",
    "BatchAnalysis",
    "BlockError",
    "ChainMatrices",
    "ClosureError",
    "Controller",
    "DualArmSystem",
    "ExactMethod",
    "MeasurementError",
    "Method",
    "MethodError",
    "ModelError",
    "MpccError",
    "NumericalError",
    "PaperMethod",
    "PostureOptions",
    "Problem",
    "Robot",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "SimulationResult",
    "Solution",
    "SpatialController",
    "SpatialScenario",
    "Synthesis",
    "TrueCompliance",
    "__version__",
    "analyze",
    "batch_stiffness",
    "batch_true_compliance",
    "block_errors",
    "build_system",
    "builtin_scenarios",
    "close_chain",
    "close_system",
    "closed_postures",
    "desired_compliance",
    "get_method",
    "grasp_stiffness",
    "joint_compliance",
    "load_any_scenario",
    "load_scenario",
    "model_compliance",
    "prepare",
    "run_demo",
    "scenario_from_dict",
    "simulate",
    "solve",
    "true_compliance",
]
