"""The scripts in examples/ run and say what their docstrings promise."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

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


def test_energy_tank_example(tmp_path: Path) -> None:
    """K* pumped at twice a mode's frequency: the plain servo's energy grows at the Floquet
    rate of the mode's Mathieu equation, far beyond the tap's work; with the tank,
    E + T never exceeds T(0) + W. The tank's account is exact for the sampled servo
    (docs/controller.md), so what is left is MuJoCo's: its soft grasp constraints (which
    dissipate) and its integrator; 0.1 % of T(0) + W covers them (measured: E + T stays
    below T(0) + W at every tick after the first)."""
    ex = _load("energy_tank")
    demo = ex.main(tmp_path / "energy_tank.png", duration=2.0)
    plain, tank = demo.plain, demo.tank
    W = float(plain.work[-1])
    assert 0.5e-3 < W < 2e-3  # J: the 2 N, 50 ms tap
    assert plain.energy.max() > 20 * (ex.TANK + W)
    assert demo.measured_rate == pytest.approx(demo.floquet_rate, rel=0.1)
    assert demo.mode_damping == pytest.approx(ex.DAMPING_RATIO, rel=0.05)
    # the plain run's energy balance: E − W = injected − dissipated − MuJoCo's losses
    gain = plain.injected[-1] - plain.dissipated[-1]
    assert 0.8 * gain < plain.energy[-1] - W <= gain + 1e-3 * (ex.TANK + W)
    excess = tank.energy + tank.tank - ex.TANK - tank.work
    assert excess.max() <= 1e-3 * (ex.TANK + W)
    assert tank.energy.max() < ex.TANK + W
    assert demo.plot is not None and demo.plot.stat().st_size > 10_000


def test_every_example_is_tested() -> None:
    tested = {"paper_scenario", "own_robot", "controller_loop", "energy_tank"}
    assert {p.stem for p in EXAMPLES.glob("*.py")} == tested
