"""``mpcc demo baxter-wall``: the spatial demo's runs, claims, files and CLI."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mpcc
from mpcc.cli import main
from mpcc.demo_spatial import PUSH, box_target, judge, run_spatial_demo, with_load
from mpcc.report.spatial_demo import _magnification
from mpcc.scenario.spatial import SpatialScenario

BUILTIN = "baxter-wall"


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("baxter-demo")
    data = run_spatial_demo(BUILTIN, out, duration=2.0, methods=["exact"])
    return out, data


def test_demo_writes_its_files(demo: tuple[Path, dict[str, Any]]) -> None:
    out, data = demo
    for name in ("results.json", "report.md", "scene.png", "displacements.png", "clearance.png"):
        assert (out / name).stat().st_size > 0, name
    assert json.loads((out / "results.json").read_text()) == data
    report = (out / "report.md").read_text()
    assert "## Claims" in report and "![scene](scene.png)" in report


def test_demo_runs_both_controls_under_gravity_and_the_push(
    demo: tuple[Path, dict[str, Any]],
) -> None:
    _, data = demo
    assert data["kind"] == "spatial" and data["gravity"] == [0.0, 0.0, -9.81]
    assert data["load"]["object"] == list(PUSH)
    assert {(r["method"], r["object_only"]) for r in data["runs"]} == {
        ("exact", False),
        ("exact", True),
    }
    for r in data["runs"]:
        assert not r["diverged"] and r["loads"]["object"] == list(PUSH)


def test_box_follows_the_linear_theory(demo: tuple[Path, dict[str, Any]]) -> None:
    """The box's translation matches the run's linear prediction (tangent compliance
    under the weight) to 3 %, and C*·F only to ~20 % (exact ignores the weight's geometric
    stiffness, docs/methods.md §5)."""
    _, data = demo
    run = next(r for r in data["runs"] if not r["object_only"])
    sim = np.array(run["object_displacement"][:3])
    lin = np.array(run["linear_prediction"]["object_displacement"][:3])
    assert run["linear_prediction"]["basis"] == "tangent (weight)"
    np.testing.assert_allclose(sim, lin, rtol=0, atol=0.03 * np.linalg.norm(lin))
    a = data["claims"]["exact"]["a"]
    assert 0.1 < a["box_relative_error"] < 0.3 and not a["holds"]


def test_mpcc_keeps_the_wrist_still_across_its_hole(demo: tuple[Path, dict[str, Any]]) -> None:
    """Claim (b) in the simulation: MPCC moves the wrist across its axis at least 10x less
    than object-only control (measured: ~45x)."""
    _, data = demo
    b = data["claims"]["exact"]["b"]["left_wrist"]
    assert b["holds"] and b["ratio"] < 0.1
    assert b["across_object_only_m"] > 1e-4
    c = data["claims"]["exact"]["c"]
    assert list(c) == ["left"] and c["left"]["holds"]


def test_box_target_is_c_star_times_the_push() -> None:
    sc = with_load(mpcc.load_any_scenario(BUILTIN), PUSH)  # type: ignore[arg-type]
    # C* of the box is diagonal and the box is aligned with the world
    diag = np.array([0.005, 0.0002, 0.0002, 0.002, 0.002, 0.002])
    np.testing.assert_allclose(box_target(sc), diag * np.array(PUSH), rtol=1e-12, atol=0)


def test_with_load_keeps_a_declared_load() -> None:
    sc = mpcc.load_any_scenario(BUILTIN)
    assert isinstance(sc, SpatialScenario) and sc.declared_load.object is None
    data = sc.model_dump()
    data["load"] = {"object": [1.0, 0, 0, 0, 0, 0]}
    own = SpatialScenario.model_validate(data)
    assert with_load(own, PUSH).declared_load.object == [1.0, 0, 0, 0, 0, 0]
    assert with_load(sc, PUSH).declared_load.object == list(PUSH)


def test_judge_reads_the_measures() -> None:
    target = np.array([0.01, 0.001, -0.001, 0, 0, 0])
    near: dict[str, Any] = {
        "box_translation_m": [0.0105, 0.001, -0.001],
        "virtual_objects": {"vo": {"across_m": 1e-5}},
    }
    far: dict[str, Any] = {
        "box_translation_m": [0.0, 0.0, 0.0],
        "virtual_objects": {"vo": {"across_m": 1e-3}},
    }
    for m in (near, far):
        m["clearance_min_m"] = {"left": 0.05, "right": 0.04}
    c = judge({"x": {False: near, True: far}}, target, {"vo": "left"})["x"]
    assert c["a"]["holds"] and c["b"]["vo"]["holds"] and c["c"]["left"]["holds"]
    assert "right" not in c["c"]  # no virtual object on it
    c = judge({"x": {False: far, True: near}}, target, {"vo": "left"})["x"]
    assert not c["a"]["holds"] and not c["b"]["vo"]["holds"]
    np.testing.assert_allclose(c["a"]["box_relative_error"], 1.0, rtol=1e-12)


@pytest.mark.parametrize(
    ("d", "shown", "factor"), [(0.01, 0.03, 2.0), (6e-4, 0.021, 20.0), (0.05, 0.03, 0.5)]
)
def test_magnification_is_one_two_five(d: float, shown: float, factor: float) -> None:
    assert _magnification(d, shown) == pytest.approx(factor)


def test_cli_demo_spatial(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "d"
    code = main(["demo", BUILTIN, "--out", str(out), "--duration", "0.5", "-m", "exact"])
    assert code == 0
    assert "C*·F (target)" in capsys.readouterr().out
    assert (out / "report.md").exists()


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["demo", BUILTIN, "--duration", "-1"], "--duration"),
        (["demo", BUILTIN, "-m", "nope"], "--method"),
        (["demo", "no-such-scenario"], "scenario"),
    ],
)
def test_cli_demo_bad_input(
    args: list[str], field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*args, "--out", str(tmp_path / "x")]) != 0
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1 and field in captured.err
    assert not (tmp_path / "x").exists()


def test_two_wrists_cannot_be_realised_and_exact_says_which_blocks_it_misses() -> None:
    """baxter-wall-two-wrists: d = 13 free motions for nl = 18 (docs/scenarios.md)."""
    sol = mpcc.solve("baxter-wall-two-wrists", "exact")
    details = sol.synthesis.details
    assert details["realisable"] is False
    assert (details["free_motions"], details["controlled_coordinates"]) == (13, 18)
    assert sol.points == ["left_wrist", "right_wrist", "object"]
    assert any(w.startswith("blocks not met") and "object" in w for w in sol.warnings)
    assert np.linalg.eigvalsh(sol.K_j).min() > 0
