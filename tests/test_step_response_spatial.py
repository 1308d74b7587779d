"""Spatial step responses: MuJoCo (gravity compensated, the object's weight carried by the
feed-forward) against the linearised closed chain about that weight-loaded equilibrium."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import mpcc
from mpcc.analysis.apparent_inertia import apparent_inertia, chain_inertia
from mpcc.analysis.step_response import closed_chain_step
from mpcc.simulation import simulate
from mpcc.simulation.step_response import (
    PointStep,
    point_step_responses,
    step_responses_to_dict,
)
from mpcc.solve import prepare, solve
from tests.cli import run_mpcc
from tests.scenarios import builtin_dict

DAMPING = {"object": {"ratio": 0.3}, "virtual_objects": {"left_wrist": {"ratio": 1.0}}}


def _damped_baxter() -> dict:
    d = builtin_dict("baxter-wall")
    d["damping"] = DAMPING
    return d


@pytest.fixture(scope="module")
def steps() -> dict[str, PointStep]:
    sc = mpcc.scenario_from_dict(_damped_baxter())
    return {s.point: s for s in point_step_responses(sc, "exact")}


def test_spatial_step_matches_the_loaded_linearisation(steps: dict[str, PointStep]) -> None:
    """0.1 mm of desired static displacement along each point's most compliant desired
    translation (wrist: body z, C* = 5 mm/N; object: body x, C* = 5 mm/N), 0.02 N.

    Tolerances: the MuJoCo chain differs from the linear model by the soft grasp welds
    (time constant 2 ms against modes of 2–6 rad/s) and the 1e-4 m step's own geometric
    stiffness (second order in the step); both stay far below 0.3 % in ω and in the final
    value (measured: below 0.01 %)."""
    assert set(steps) == {"left_wrist", "object"}
    assert (steps["left_wrist"].axis, steps["object"].axis) == (2, 0)
    for s in steps.values():
        meas, pred = s.measured, s.predicted
        assert s.force == pytest.approx(0.02, rel=1e-12)
        assert meas.final == pytest.approx(pred.final, rel=0.003), s.point
        assert meas.omega == pytest.approx(pred.omega, rel=0.003), s.point
        assert meas.zeta == pytest.approx(pred.zeta, abs=0.005), s.point
        assert meas.overshoot == pytest.approx(pred.overshoot, abs=0.005), s.point
        assert meas.settling_time == pytest.approx(pred.settling_time, rel=0.02), s.point
        assert meas.fit_residual < 0.02 and pred.fit_residual < 0.02
        assert s.desired is not None and s.desired_mode is not None
    assert steps["left_wrist"].desired_mode[1] == pytest.approx(1.0, abs=1e-9)
    assert steps["object"].desired_mode[1] == pytest.approx(0.3, abs=1e-9)


def test_the_weight_geometric_stiffness_is_needed(steps: dict[str, PointStep]) -> None:
    """The same prediction with N^T K_j N alone (no geometric stiffness of the carried
    weight) misses the measured object step by far more than the tolerance above."""
    sc = mpcc.scenario_from_dict(_damped_baxter())
    system, closure, mats = prepare(sc)
    inertia = apparent_inertia(mats, chain_inertia(sc, system, closure.q))
    K_j = solve(sc, "exact").K_j
    B_j = simulate(sc, "exact", settings={"duration": 0.01}).B_j
    s = steps["object"]
    i = mats.points.index("object")
    F = np.array([s.force, 0, 0, 0, 0, 0])
    P_i = mats.P[6 * i : 6 * i + 6]
    bare = closed_chain_step(P_i, inertia.N, inertia.M_r, K_j, B_j, F, 0, s.t)
    assert abs(bare.final / s.measured.final - 1.0) > 0.1
    np.testing.assert_allclose(s.y_predicted[-1], s.measured.final, rtol=0.003)


def test_step_json_keys(steps: dict[str, PointStep]) -> None:
    out = step_responses_to_dict(list(steps.values()))
    assert out["left_wrist"]["axis"] == "z (body frame)"
    assert out["object"]["axis"] == "x (body frame)"
    for r in out.values():
        assert set(r) >= {"force_N", "measured", "predicted", "desired"}
        assert set(r["measured"]) == {
            "final",
            "overshoot",
            "settling_time",
            "omega",
            "zeta",
            "fit_residual",
        }
        assert set(r["predicted_dominant_mode"]) == {"omega", "zeta"}


def test_cli_spatial_step_response_json(tmp_path) -> None:
    path = tmp_path / "baxter.yaml"
    path.write_text(yaml.safe_dump(_damped_baxter()))
    p = run_mpcc(
        "simulate", str(path), "-m", "exact", "--duration", "0.05", "--step-response", "--json"
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["kind"] == "spatial"
    steps = out["step_response"]
    assert set(steps) == {"left_wrist", "object"}
    for r in steps.values():
        assert set(r) >= {"measured", "predicted", "desired"}
        assert r["measured"]["omega"] == pytest.approx(r["predicted"]["omega"], rel=0.003)


def test_uncompensated_gravity_is_refused(tmp_path) -> None:
    d = builtin_dict("dual-panda-box")
    d["simulation"] = {"gravity_compensation": False}
    path = tmp_path / "panda.yaml"
    path.write_text(yaml.safe_dump(d))
    p = run_mpcc("simulate", str(path), "--duration", "0.05", "--step-response", "--json")
    assert p.returncode != 0
    assert "gravity_compensation" in p.stderr and "Traceback" not in p.stderr
