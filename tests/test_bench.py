"""The benchmark code path (correctness only: no timing is asserted)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mpcc
from mpcc.bench import HEADLINE, SINGLE_THREAD_BLAS, run
from mpcc.bench.scaling import exponent
from mpcc.bench.scenarios import chain_scenario
from mpcc.bench.sim import bare_model, bare_stepping, demo_runs
from mpcc.cli import main as cli_main
from mpcc.control import Controller
from mpcc.methods import ExactMethod, Problem
from mpcc.simulation import simulate


def test_quick_run_reports_every_headline_key() -> None:
    res = run(quick=True, parts=("tick", "batch"))
    for key in ("tick_exact_us", "tick_paper_us", "jacobian_us", "batch_postures_per_s"):
        assert res[key] > 0
    assert list(res)[:4] == [k for k in HEADLINE if k in res]
    assert {"exact_algebra_numba", "tick_exact_reference", "jacobian"} <= set(res["tick"])
    assert res["targets"]["tick_exact_us"]["target"] == 30.0
    json.dumps(res)  # JSON-ready


def test_quick_spatial_run_reports_the_spatial_keys() -> None:
    res = run(quick=True, parts=("spatial",))
    keys = ("exact", "lsq", "paper")
    for key in (*(f"spatial_tick_{k}_us" for k in keys), "spatial_jacobian_us"):
        assert res[key] > 0
    assert set(res["spatial"]["virtual_objects_exact_us"]) == {"1", "2", "3", "4"}
    assert np.isfinite(res["spatial"]["exponent_vo_paper"])
    assert res["targets"]["spatial_tick_lsq_us"]["target"] == 60.0
    for key in ("exact", "paper"):  # the two-Panda built-in, against its own Jacobian
        t, jac = res[f"spatial_panda_tick_{key}_us"], res["spatial_panda_jacobian_us"]
        assert t > 0 and jac > 0
        assert res[f"spatial_panda_tick_{key}_over_jacobian"] == pytest.approx(t / jac)
        panda = res["spatial"]["scenarios"]["dual-panda-box"]
        assert panda[f"tick_{key}_us"] == t and panda["jacobian_us"] == jac
    baxter = res["spatial"]["scenarios"]["baxter-wall"]
    assert baxter["tick_paper_us"] == res["spatial_tick_paper_us"]
    assert res["targets"]["spatial_panda_tick_paper_us"]["target"] == 60.0


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_spatial_growth_scenarios_have_k_virtual_objects(k: int) -> None:
    """vo_scenario(k): k 6-D virtual objects, compiled ticks, finite τ."""
    from mpcc.bench.spatial import vo_scenario

    ctl = mpcc.SpatialController.from_scenario(vo_scenario(k), "paper")
    assert len(ctl.points) == k + 1 and ctl._tick is not None
    assert np.all(np.isfinite(ctl.update(ctl.q_ref, np.zeros(14))))


@pytest.mark.parametrize(("n", "k"), [(5, 1), (14, 8), (10, 0)])
def test_scaling_scenarios_are_closed_and_realisable(n: int, k: int) -> None:
    sc = chain_scenario(n, k)
    _, closure, mats = mpcc.prepare(sc)
    assert not closure.solved  # closed as built
    C = mpcc.desired_compliance(sc, mats.points)
    assert ExactMethod().synthesize(Problem(mats, C, (1.0,) * (k + 1))).details["realisable"]
    assert Controller.from_scenario(sc).backend == "numba"


def test_scaling_scenarios_refuse_crowded_arms() -> None:
    with pytest.raises(ValueError, match="links"):
        chain_scenario(5, 4)


def test_exponent_fit() -> None:
    x = [1.0, 2.0, 4.0, 8.0]
    assert exponent(x, [3.0 * v**1.5 for v in x]) == pytest.approx(1.5)


def test_bare_stepping_reproduces_the_simulated_run() -> None:
    """Same model, loads and steps: the bare run ends where simulate() ended."""
    import mujoco

    sc = mpcc.load_scenario("planar-collision-avoidance")
    settings = {"load": {"object": [-1.0, -5.0, 0.0]}, "duration": 0.1, "stop_when_steady": False}
    r = simulate(sc, "exact", settings=settings)
    wall, steps = bare_stepping(sc, r)
    assert wall > 0
    assert steps == round(r.duration / r.timestep)
    # step the model bare_stepping times to read the final state
    model, data, layout = bare_model(sc, r)
    mujoco.mj_step(model, data, nstep=steps)
    assert r.object_displacement is not None
    np.testing.assert_allclose(
        data.qpos[layout.object_qpos], r.object_displacement, rtol=1e-9, atol=1e-12
    )


def test_demo_runs_cover_the_demo() -> None:
    runs = demo_runs()
    assert ("paper", False, {}) in runs and ("paper", True, {}) in runs
    assert any(extra for _m, _oo, extra in runs)


def test_cli_bench_json(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    for k, v in SINGLE_THREAD_BLAS.items():
        monkeypatch.setenv(k, v)  # run in this process
    assert cli_main(["bench", "--quick", "--json", "--only", "batch"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["batch_postures_per_s"] > 0
    assert cli_main(["bench", "--only", "nope"]) == 2
