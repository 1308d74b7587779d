"""A controller's joint damping where the scenario gives the damping at its points (the
top-level ``damping`` key): that B_j by default, and ``damping=`` besides it an error."""

from __future__ import annotations

import numpy as np
import pytest

import mpcc
from mpcc.control import SpatialController
from mpcc.scenario.damping import DampingSpec
from tests.scenarios import random_scenario


def _planar_with_damping() -> mpcc.Scenario:
    d = random_scenario(np.random.default_rng(5), n_links=(4, 4), n_vos=0)
    d["damping"] = {"object": [20.0, 30.0, 2.0]}
    return mpcc.scenario_from_dict(d)


def _spatial_with_damping() -> mpcc.SpatialScenario:
    sc = mpcc.load_scenario("baxter-wall")
    assert isinstance(sc, mpcc.SpatialScenario)
    vos = {v.name: {"ratio": 1.0} for v in sc.virtual_objects}
    spec = DampingSpec(object={"ratio": 0.7}, virtual_objects=vos)
    return sc.model_copy(update={"damping": spec})


@pytest.mark.parametrize("given", [{"damping": 2.0}, {"damping": "modal"}, {"damping_ratio": 0.5}])
def test_controller_damping_besides_the_scenarios_is_one_line_naming_both(given: dict) -> None:
    sc = _planar_with_damping()
    with pytest.raises(mpcc.MethodError) as info:
        mpcc.Controller.from_scenario(sc, **given)
    msg = str(info.value)
    assert info.value.field == "damping" and "\n" not in msg
    assert f"controller's {next(iter(given))}=" in msg and "top-level damping key" in msg


def test_planar_controller_takes_the_scenarios_point_damping() -> None:
    sc = _planar_with_damping()
    ctl = mpcc.Controller.from_scenario(sc)
    sol = mpcc.solve(sc, "exact")
    assert sol.impedance is not None and sol.impedance.damping is not None
    np.testing.assert_allclose(ctl.B_j, sol.impedance.damping.B_j, rtol=1e-12, atol=1e-12)


def test_spatial_controller_damping_conflict_and_default() -> None:
    sc = _spatial_with_damping()
    with pytest.raises(mpcc.MethodError, match=r"^damping: .*controller.s damping="):
        SpatialController.from_scenario(sc, damping=1.0, compiled=False)
    ctl = SpatialController.from_scenario(sc, compiled=False)
    sol = mpcc.solve(sc, "exact")
    assert sol.impedance is not None and sol.impedance.damping is not None
    B = sol.impedance.damping.B_j
    np.testing.assert_allclose(ctl.B_j, B, rtol=1e-10, atol=1e-10 * np.abs(B).max())


def test_simulation_recomputing_k_j_runs_a_scenario_with_point_damping() -> None:
    """The simulator's per-update stiffness servo does not trip over the scenario's key."""
    from mpcc.simulation import simulate

    sc = _planar_with_damping()
    settings = {"recompute_stiffness": 0.1, "duration": 0.3, "load": {"object": [0, -0.2, 0]}}
    r = simulate(sc, "exact", settings=settings)
    assert not r.diverged and r.info["stiffness_recomputed"] == 0.1
