"""The scripts in examples/ run and say what their docstrings promise."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

EXAMPLES = Path(__file__).parents[1] / "examples"


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_paper_scenario_example() -> None:
    errors = _load("paper_scenario").main()
    assert max(errors["exact"].values()) < 1e-9  # exact realises C*
    assert max(errors["paper"].values()) > 0.1  # the paper's method misses it


def test_own_robot_example() -> None:
    sol = _load("own_robot").main()
    assert max(e.relative_error for e in sol.true_errors) < 1e-9
    t = sol.joint_torques
    assert t is not None and (abs(t.torque) <= t.limit).all()  # the box is light


def test_controller_loop_example() -> None:
    """The box under a 0.5 N push settles within 1 % of C_true·F (small-load theory)."""
    assert _load("controller_loop").main() < 0.01


def test_every_example_is_tested() -> None:
    tested = {"paper_scenario", "own_robot", "controller_loop"}
    assert {p.stem for p in EXAMPLES.glob("*.py")} == tested
