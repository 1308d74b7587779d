"""Sweeps in-process: stored rows against the library at their posture, independence of
chunking, resumption after an interruption, failed closures as rows, spec errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import mpcc
from mpcc.cli import main
from mpcc.sweep import SweepError, load_sweep, read_samples
from mpcc.sweep import runner as sweep_runner
from mpcc.sweep.runner import sweep
from mpcc.sweep.seeds import uniform
from mpcc.sweep.store import done_chunks
from tests.sweep_specs import small_spec


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    out = tmp_path_factory.mktemp("ref")
    sweep(small_spec(), out)
    return read_samples(out)


def _scenario_at(row: pd.Series, m: int, scale: float, posture: str = "start") -> mpcc.Scenario:
    """The scenario with the row's object pose, its ``start`` (or closed ``q``) posture and
    C* scaled."""
    data = mpcc.load_scenario("planar-collision-avoidance").model_dump()
    data["object"]["pose"] = [float(row[f"pose_{j}"]) for j in range(3)]
    start = [float(row[f"{posture}_{j}"]) for j in range(m)]
    data["arms"][0]["q"], data["arms"][1]["q"] = start[:5], start[5:]
    for vo in data["virtual_objects"]:
        if f"vo_offset_{vo['name']}" in row:
            vo["offset"] = float(row[f"vo_offset_{vo['name']}"])
    comp = data["compliance"]
    comp["object"] = [scale * v for v in comp["object"]]
    comp["virtual_objects"] = {
        k: [scale * v for v in vals] for k, vals in comp["virtual_objects"].items()
    }
    return mpcc.scenario_from_dict(data)  # type: ignore[return-value]


def test_columns_and_failed_closures(reference: pd.DataFrame) -> None:
    spec = load_sweep(small_spec())
    assert len(reference) == spec.n_samples == 48
    np.testing.assert_array_equal(reference["sample"], np.arange(48))
    for name in ("q_0", "q_9", "pose_2", "closed", "exact_error_max", "paper_free_modes"):
        assert name in reference
    far = reference["offset_y"] > 0.3
    assert far.any() and not reference.loc[far, "closed"].any()
    assert reference.loc[~far, "closed"].all()
    assert reference.loc[far, "exact_error_max"].isna().all()
    assert not reference.loc[far, "exact_bounded"].any()


@pytest.mark.parametrize("sample", [0, 5, 14, 27, 43])
def test_rows_agree_with_the_library(reference: pd.DataFrame, sample: int) -> None:
    row = reference.iloc[sample]
    assert row["closed"]
    m = 10
    # The closure of redundant arms is not unique (the library's bounded IK and the
    # sweep's Newton land on different points of the closed-chain manifold from the same
    # start), so the library is given the stored posture: it must accept it as closed
    # (its tips within 1e-6 m of the grasps, else it would move it) and reproduce the
    # row's figures there.
    sc = _scenario_at(row, m, float(row["compliance_scale"]), posture="q")
    for method in ("exact", "paper"):
        sol = mpcc.solve(sc, method)  # Pinocchio kinematics at the stored posture
        np.testing.assert_allclose(sol.q, [row[f"q_{j}"] for j in range(m)], atol=1e-8)
        w = np.linalg.eigvalsh(sol.K_j)
        k_max = float(row[f"{method}_k_max"])
        np.testing.assert_allclose(row[f"{method}_k_max"], w[-1], rtol=1e-6)
        np.testing.assert_allclose(row[f"{method}_k_min"], w[0], rtol=1e-6, atol=1e-9 * k_max)
        assert row[f"{method}_free_modes"] == sol.true.zero_stiffness_modes
        assert row[f"{method}_bounded"] == (sol.C_points is not None)
        worst = max(e.relative_error for e in sol.true_errors)
        np.testing.assert_allclose(row[f"{method}_error_max"], worst, rtol=1e-6, atol=1e-9)
        if method == "exact":
            assert row["exact_realisable"] == sol.synthesis.details["realisable"]


def test_chunking_does_not_change_the_table(reference: pd.DataFrame, tmp_path: Path) -> None:
    sweep(small_spec(chunk_size=48), tmp_path)
    pd.testing.assert_frame_equal(read_samples(tmp_path), reference)


def test_an_interrupted_sweep_resumes(
    reference: pd.DataFrame, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = sweep_runner.run_chunk
    calls: list[int] = []

    def flaky(spec_json: str, out: str, chunk: int) -> tuple[int, int, int]:
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(chunk)
        return real(spec_json, out, chunk)

    monkeypatch.setattr(sweep_runner, "run_chunk", flaky)
    with pytest.raises(KeyboardInterrupt):
        sweep(small_spec(), tmp_path)
    assert done_chunks(tmp_path) == {0, 1, 2}
    (tmp_path / "samples.parquet" / ".chunk-000003.parquet.dead.tmp").write_bytes(b"partial")
    monkeypatch.setattr(sweep_runner, "run_chunk", real)
    summary = sweep(small_spec(), tmp_path)
    assert summary.skipped_chunks == 3
    assert summary.computed == 48 - 21 and summary.samples == 48
    assert summary.failed == int((~reference["closed"]).sum())
    pd.testing.assert_frame_equal(read_samples(tmp_path), reference)


def test_another_sweep_in_the_same_directory_is_refused(tmp_path: Path) -> None:
    sweep(small_spec(chunk_size=48, methods=["exact"]), tmp_path)
    with pytest.raises(SweepError, match=r"--out: .* holds another sweep"):
        sweep(small_spec(chunk_size=48), tmp_path)


def test_random_offsets_depend_only_on_seed_and_index() -> None:
    idx = np.arange(1000, dtype=np.int64)
    u = uniform(3, idx, 1)
    np.testing.assert_array_equal(u[500:], uniform(3, idx[500:], 1))
    assert u.min() >= 0.0 and u.max() < 1.0 and abs(u.mean() - 0.5) < 0.05
    assert not np.array_equal(u, uniform(4, idx, 1))
    spec = load_sweep(
        {
            "scenario": "planar-collision-avoidance",
            "vary": {"pose": {"random": {"samples": 10, "seed": 1, "x": [-0.1, 0.1]}}},
        }
    )
    p = spec.parameters(np.arange(10))
    assert np.all(np.abs(p["offset_x"]) <= 0.1) and np.all(p["offset_y"] == 0)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"scenario": "planar-collision-avoidance", "speed": 1}, "speed: unknown key"),
        ({"scenario": "planar-collision-avoidance", "methods": ["fast"]}, "methods.0: "),
        ({"scenario": "planar-collision-avoidance", "chunk_size": 0}, "chunk_size: "),
        (
            {"scenario": "planar-collision-avoidance", "vary": {"compliance_scale": [-1]}},
            "vary.compliance_scale.0: ",
        ),
    ],
)
def test_bad_specs_name_the_field(data: dict, message: str) -> None:
    with pytest.raises(SweepError, match=message):
        load_sweep(data)


def test_cli_json_summary_and_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps(small_spec(chunk_size=48)))
    code = main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    summary = json.loads(out)
    assert summary["samples"] == 48 and summary["workers"] == 0
    assert summary["failed"] == 16 and summary["store"].endswith("samples.parquet")
    assert {p.name for p in (tmp_path / "o").glob("*.png")} == {
        "realisable.png",
        "error_max.png",
        "k_max.png",
    }
    code = main(["sweep", "no-such-sweep", "--out", str(tmp_path / "x")])
    out, err = capsys.readouterr()
    assert code != 0 and out == "" and "built-ins are planar-workspace" in err
    assert len(err.strip().splitlines()) == 1


def test_mpcc_sweep_is_callable(tmp_path: Path) -> None:
    summary = mpcc.sweep(small_spec(chunk_size=48, methods=["exact"]), tmp_path / "a")
    assert summary.samples == 48 and summary.failed == 16


def test_virtual_object_offsets_agree_with_the_library(tmp_path: Path) -> None:
    spec = small_spec(chunk_size=5)
    spec["vary"]["pose"]["grid"] = {"x": {"start": -0.1, "stop": 0.1, "num": 2}}
    spec["vary"]["virtual_object_offsets"] = {"vo1": [0.05, 0.15]}
    summary = sweep(spec, tmp_path)
    table = read_samples(tmp_path)
    assert summary.samples == len(table) == 8 and table["closed"].all()
    assert sorted(set(table["vo_offset_vo1"])) == [0.05, 0.15]
    for _, row in table.iterrows():
        sc = _scenario_at(row, 10, float(row["compliance_scale"]), posture="q")
        sol = mpcc.solve(sc, "exact")  # at the stored posture (closures are not unique)
        w = np.linalg.eigvalsh(sol.K_j)
        np.testing.assert_allclose([row["exact_k_min"], row["exact_k_max"]], w[[0, -1]], rtol=1e-6)
    assert (tmp_path / "k_max.png").exists() is False  # plots are the CLI's (atlas)


def test_unknown_virtual_object_lists_the_valid_ones(tmp_path: Path) -> None:
    spec = small_spec()
    spec["vary"]["virtual_object_offsets"] = {"vo9": [0.1]}
    with pytest.raises(SweepError, match="vo9: no such virtual object; virtual objects are vo1"):
        sweep(spec, tmp_path / "x")
    assert not (tmp_path / "x").exists()


def test_contact_sets_agree_with_the_library_at_the_stored_posture(tmp_path: Path) -> None:
    spec = small_spec(chunk_size=6)
    spec["vary"] = {
        "pose": {"grid": {"x": {"start": -0.1, "stop": 0.1, "num": 2}}},
        "contacts": [
            ["rigid", "point_with_friction"],
            ["rigid", "rigid"],
            ["frictionless", "rigid"],
        ],
    }
    table = read_samples(tmp_path) if sweep(spec, tmp_path).samples else None
    assert table is not None and len(table) == 6 and table["closed"].all()
    assert list(table["contact_1"][:3]) == ["point_with_friction", "rigid", "rigid"]
    for _, row in table.iterrows():
        data = _scenario_at(row, 10, 1.0).model_dump()
        q = [float(row[f"q_{j}"]) for j in range(10)]  # the stored posture (closed)
        data["arms"][0]["q"], data["arms"][1]["q"] = q[:5], q[5:]
        for g, grasp in enumerate(data["grasps"]):
            grasp["contact"] = row[f"contact_{g}"]
        sc = mpcc.scenario_from_dict(data)
        for method in ("exact", "paper"):
            sol = mpcc.solve(sc, method)
            assert not sol.closure.solved  # the stored posture closes the chain
            w = np.linalg.eigvalsh(sol.K_j)
            k_max = float(row[f"{method}_k_max"])
            np.testing.assert_allclose(k_max, w[-1], rtol=1e-6)
            np.testing.assert_allclose(row[f"{method}_k_min"], w[0], rtol=1e-6, atol=1e-9 * k_max)
            assert row[f"{method}_free_modes"] == sol.true.zero_stiffness_modes
            assert row[f"{method}_bounded"] == (sol.C_points is not None)
            if sol.C_points is not None:
                worst = max(e.relative_error for e in sol.true_errors)
                np.testing.assert_allclose(row[f"{method}_error_max"], worst, rtol=1e-6, atol=1e-9)


def test_a_contact_set_that_cannot_hold_the_object_is_refused(tmp_path: Path) -> None:
    spec = small_spec()
    spec["vary"]["contacts"] = [["frictionless", "frictionless"]]
    with pytest.raises(SweepError, match=r"^vary\.contacts\.0: grasps: two frictionless"):
        sweep(spec, tmp_path / "x")
