"""Step responses at the points: MuJoCo against the linearised closed chain."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate

import mpcc
from mpcc.analysis.step_response import linear_step, second_order_step, trace_metrics
from mpcc.simulation import simulate
from mpcc.simulation.point_damping import joint_damping_at_points
from mpcc.simulation.step_response import point_step_responses
from tests.scenarios import builtin_dict, random_spd


def _damped_builtin() -> mpcc.Scenario:
    d = builtin_dict()
    d["simulation"] = {}
    d["damping"] = {"object": {"ratio": 0.2}, "virtual_objects": {"vo1": {"ratio": 1.0}}}
    return mpcc.scenario_from_dict(d)


def test_linear_step_against_direct_integration() -> None:
    rng = np.random.default_rng(2)
    M, B, K = random_spd(rng, 4, 0.5, 3), random_spd(rng, 4, 0.1, 2), random_spd(rng, 4, 5, 50)
    g, c = rng.normal(size=4), rng.normal(size=4)
    t = np.linspace(0, 6, 301)

    def rhs(_: float, z: np.ndarray) -> np.ndarray:
        x, v = z[:4], z[4:]
        return np.concatenate([v, np.linalg.solve(M, g - B @ v - K @ x)])

    ref = scipy.integrate.solve_ivp(rhs, (0, 6), np.zeros(8), t_eval=t, rtol=1e-10, atol=1e-12)
    got = linear_step(M, B, K, g, c, t)
    np.testing.assert_allclose(got.y, c @ ref.y[:4], atol=1e-8 * np.abs(got.y).max())


@pytest.mark.parametrize("zeta", [0.15, 0.7, 1.0, 2.5])
def test_fit_recovers_a_second_order_response(zeta: float) -> None:
    t = np.linspace(0, 10, 2001)
    y = 3e-4 * second_order_step(t, 4.0, zeta)
    m = trace_metrics(t, y, 3e-4, 3.0, 0.5)
    assert m.omega == pytest.approx(4.0, rel=1e-5) and m.zeta == pytest.approx(zeta, rel=1e-5)
    expect = np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)) if zeta < 1 else 0.0
    assert m.overshoot == pytest.approx(expect, abs=1e-4)


def test_simulator_uses_the_b_j_of_the_damping_key() -> None:
    sc = _damped_builtin()
    r = simulate(sc, "exact", settings={"duration": 0.05, "load": {"object": [0.0, 0.0, 0.0]}})
    assert r.info["damping"] == "points"
    _, closure, _ = mpcc.prepare(sc)
    np.testing.assert_allclose(r.B_j, joint_damping_at_points(sc, closure.q, False), rtol=1e-12)


def test_measured_step_response_matches_the_linearised_closed_chain() -> None:
    """Step force for 0.1 mm of desired static displacement at each point, alone."""
    steps = {s.point: s for s in point_step_responses(_damped_builtin(), "exact")}
    assert set(steps) == {"vo1", "object"}
    for s in steps.values():
        meas, pred = s.measured, s.predicted
        assert meas.final == pytest.approx(pred.final, rel=0.01), s.point
        assert meas.omega == pytest.approx(pred.omega, rel=0.02), s.point
        assert meas.zeta == pytest.approx(pred.zeta, abs=0.02), s.point
        assert meas.overshoot == pytest.approx(pred.overshoot, abs=0.02), s.point
        assert meas.settling_time == pytest.approx(pred.settling_time, rel=0.05), s.point
        assert meas.fit_residual < 0.01 and pred.fit_residual < 0.01
    # The desired per-point models, for reference: critically damped wrist, ζ = 0.2 object.
    assert steps["vo1"].desired_mode[1] == pytest.approx(1.0, abs=1e-9)
    assert steps["object"].desired_mode[1] == pytest.approx(0.2, abs=1e-9)
    # The object rings as asked: about the desired ζ and overshoot, within the coupling.
    assert steps["object"].measured.zeta == pytest.approx(0.2, abs=0.03)
    assert steps["vo1"].measured.overshoot < 0.01


def test_cli_simulate_step_response_json(tmp_path) -> None:
    import json

    import yaml

    from tests.cli import run_mpcc

    d = builtin_dict()
    d["simulation"] = {}
    d["damping"] = {"object": {"ratio": 0.2}, "virtual_objects": {"vo1": {"ratio": 1.0}}}
    path = tmp_path / "damped.yaml"
    path.write_text(yaml.safe_dump(d))
    p = run_mpcc(
        "simulate", str(path), "-m", "exact", "--duration", "0.1", "--step-response", "--json"
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["damping"] == "points"  # the servo used the B_j of the damping key
    steps = out["step_response"]
    assert set(steps) == {"vo1", "object"}
    for r in steps.values():
        assert set(r) >= {"measured", "predicted", "desired"}
        assert r["measured"]["omega"] == pytest.approx(r["predicted"]["omega"], rel=0.02)


def test_damping_with_joint_level_damping_is_refused_in_the_cli(tmp_path) -> None:
    import yaml

    from tests.cli import run_mpcc

    d = builtin_dict()
    d["simulation"] = {"damping_ratio": 0.5}
    d["damping"] = {"object": [10.0, 10.0, 1.0], "virtual_objects": {"vo1": [10.0, 10.0, 1.0]}}
    path = tmp_path / "both.yaml"
    path.write_text(yaml.safe_dump(d))
    p = run_mpcc("solve", str(path), "-m", "exact", "--json")
    assert p.returncode != 0 and p.stdout == ""
    assert "damping" in p.stderr and "simulation.damping_ratio" in p.stderr
    assert "Traceback" not in p.stderr
