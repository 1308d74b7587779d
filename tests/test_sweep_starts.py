"""Several closure starts per sample and per-block scalings of C*: the stored start
reproduces the stored posture, the kept closure follows its rule, and a scaled block
agrees with the library's solution for the scenario with that block scaled."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import mpcc
from mpcc.sweep import SweepError, load_sweep, read_samples
from mpcc.sweep.closure import close_from_starts, close_poses, wrapped_distance
from mpcc.sweep.context import context
from mpcc.sweep.runner import compute_chunk, sweep
from mpcc.sweep.seeds import start_postures
from tests.sweep_specs import small_spec

M = 10


def _starts_spec(keep: str = "nearest", chunk_size: int = 7) -> dict:
    spec = small_spec(chunk_size=chunk_size, methods=["exact"])
    spec["vary"]["compliance_scale"] = [1.0]
    spec["closure"] = {"starts": 4, "spread": 1.2, "seed": 5, "keep": keep}
    return spec


@pytest.fixture(scope="module")
def multi(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    out = tmp_path_factory.mktemp("starts")
    sweep(_starts_spec(), out)
    return read_samples(out)


def _q(table: pd.DataFrame, prefix: str) -> np.ndarray:
    return table[[f"{prefix}_{j}" for j in range(M)]].to_numpy()


def test_stored_start_reproduces_the_stored_posture(multi: pd.DataFrame) -> None:
    spec = load_sweep(_starts_spec())
    ctx = context(spec.model_dump_json())
    pose_index = multi["sample"].to_numpy() // spec.n_design
    expected = np.empty((len(multi), M))
    for k in range(4):
        sel = multi["start"].to_numpy() == k
        expected[sel] = start_postures(ctx.q0, pose_index[sel], k, 1.2, 5)
    np.testing.assert_array_equal(_q(multi, "start"), expected)  # derivable from the row
    np.testing.assert_array_equal(_q(multi[multi["start"] == 0], "start")[:1], ctx.q0[None])
    poses = multi[["pose_0", "pose_1", "pose_2"]].to_numpy()
    Q, closed = close_poses(ctx.chain, ctx.q0, poses, starts=_q(multi, "start"))
    np.testing.assert_array_equal(closed, multi["closed"])
    np.testing.assert_allclose(Q[closed], _q(multi, "q")[closed], rtol=0, atol=1e-12)


def test_the_nearest_closed_start_is_kept(multi: pd.DataFrame) -> None:
    spec = load_sweep(_starts_spec())
    ctx = context(spec.model_dump_json())
    poses = multi[["pose_0", "pose_1", "pose_2"]].to_numpy()
    pose_index = multi["sample"].to_numpy() // spec.n_design
    dist, ok = [], []
    for k in range(4):
        Qk, okk = close_poses(
            ctx.chain, ctx.q0, poses, starts=start_postures(ctx.q0, pose_index, k, 1.2, 5)
        )
        dist.append(np.where(okk, wrapped_distance(Qk, ctx.q0), np.inf))
        ok.append(okk)
    dist_a, ok_a = np.array(dist), np.array(ok)
    np.testing.assert_array_equal(multi["starts_closed"], ok_a.sum(axis=0))
    np.testing.assert_array_equal(multi["closed"], ok_a.any(axis=0))
    closed = multi["closed"].to_numpy()
    np.testing.assert_array_equal(multi["start"][closed], np.argmin(dist_a, axis=0)[closed])
    finite = np.where(np.isfinite(dist_a), dist_a, np.nan)[:, closed]
    assert (np.nanmax(finite, axis=0) - np.nanmin(finite, axis=0) > 1e-3).any()  # distinct
    kept = wrapped_distance(_q(multi, "q"), ctx.q0)
    assert np.all(kept[closed] <= dist_a[:, closed].min(axis=0) + 1e-12)


@pytest.mark.parametrize(("keep", "kept"), [("nearest", [1, 1]), ("first", [1, 0])])
def test_the_keep_rule_on_constructed_starts(keep: str, kept: list[int]) -> None:
    """Sample 0 (the scenario's pose): start 0 cannot close in 2 steps (every joint π
    off), start 1 (q0, closed already) can; sample 1: start 0 (joints 0.9 rad off)
    closes on another branch, farther from q0."""
    spec = load_sweep(small_spec())
    ctx = context(spec.model_dump_json())
    poses = np.vstack([ctx.pose0, ctx.pose0 + np.array([0.05, -0.05, 0.1])])
    far = np.vstack([ctx.q0 + np.pi, ctx.q0 + 0.9 * (-1.0) ** np.arange(M)])
    starts = [far, np.tile(ctx.q0, (2, 1))]
    cl_spec = spec.closure.model_copy(update={"keep": keep, "max_iterations": 200})
    short = cl_spec.model_copy(update={"max_iterations": 2})
    _Q, ok = close_poses(ctx.chain, ctx.q0, poses[:1], 2, 1e-12, far[:1])
    assert not ok[0]
    cl = close_from_starts(ctx.chain, ctx.q0, poses[:1], [far[:1], starts[1][:1]], short)
    assert cl.start[0] == 1 and cl.closed[0] and cl.starts_closed[0] == 1
    np.testing.assert_array_equal(cl.start_q[0], ctx.q0)
    cl = close_from_starts(ctx.chain, ctx.q0, poses[1:], [far[1:], starts[1][1:]], cl_spec)
    assert cl.starts_closed[0] == 2
    Q0, _ = close_poses(ctx.chain, ctx.q0, poses[1:], 200, 1e-12, far[1:])
    Q1, _ = close_poses(ctx.chain, ctx.q0, poses[1:], 200, 1e-12, starts[1][1:])
    assert wrapped_distance(Q0, ctx.q0)[0] > wrapped_distance(Q1, ctx.q0)[0] + 1e-3
    assert cl.start[0] == kept[1]
    np.testing.assert_array_equal(cl.Q[0], (Q1 if kept[1] == 1 else Q0)[0])


def test_keep_first_and_one_start_equal_the_default(tmp_path: Path, multi: pd.DataFrame) -> None:
    first = compute_chunk(load_sweep(_starts_spec("first", chunk_size=48)), 0)
    closed = first["closed"].to_numpy()
    assert (first["start"][closed] <= multi["start"][closed]).all()
    one = small_spec(chunk_size=48, methods=["exact"])
    one["closure"] = {"starts": 1}
    base = small_spec(chunk_size=48, methods=["exact"])
    pd.testing.assert_frame_equal(
        compute_chunk(load_sweep(one), 0), compute_chunk(load_sweep(base), 0), check_exact=True
    )


def test_starts_do_not_depend_on_chunking(multi: pd.DataFrame) -> None:
    spec = load_sweep(_starts_spec(chunk_size=48))
    pd.testing.assert_frame_equal(compute_chunk(spec, 0), multi, check_exact=True)


def test_a_scaled_block_agrees_with_the_library(tmp_path: Path) -> None:
    spec = small_spec(chunk_size=12, methods=["exact", "paper"])
    spec["vary"] = {
        "pose": {"grid": {"x": {"start": -0.1, "stop": 0.1, "num": 2}}},
        "compliance_scale": [2.0],
        "compliance_blocks": {"object": [0.25, 4.0], "vo1": [1.0, 3.0]},
    }
    table = read_samples(tmp_path) if sweep(spec, tmp_path).samples else None
    assert table is not None and len(table) == 8 and table["closed"].all()
    assert sorted(set(table["compliance_scale_object"])) == [0.25, 4.0]
    for _, row in table.iterrows():
        data = mpcc.load_scenario("planar-collision-avoidance").model_dump()
        data["object"]["pose"] = [float(row[f"pose_{j}"]) for j in range(3)]
        q = [float(row[f"q_{j}"]) for j in range(M)]
        data["arms"][0]["q"], data["arms"][1]["q"] = q[:5], q[5:]
        comp = data["compliance"]
        comp["object"] = [2.0 * row["compliance_scale_object"] * v for v in comp["object"]]
        comp["virtual_objects"]["vo1"] = [
            2.0 * row["compliance_scale_vo1"] * v for v in comp["virtual_objects"]["vo1"]
        ]
        sc = mpcc.scenario_from_dict(data)
        for method in ("exact", "paper"):
            sol = mpcc.solve(sc, method)
            w = np.linalg.eigvalsh(sol.K_j)
            k_max = float(row[f"{method}_k_max"])
            np.testing.assert_allclose(k_max, w[-1], rtol=1e-6)
            np.testing.assert_allclose(row[f"{method}_k_min"], w[0], rtol=1e-6, atol=1e-9 * k_max)
            if sol.C_points is not None:
                worst = max(e.relative_error for e in sol.true_errors)
                np.testing.assert_allclose(row[f"{method}_error_max"], worst, rtol=1e-6, atol=1e-9)


def test_an_unknown_block_lists_the_points(tmp_path: Path) -> None:
    spec = small_spec()
    spec["vary"]["compliance_blocks"] = {"wrist": [2.0]}
    with pytest.raises(
        SweepError, match=r"compliance_blocks\.wrist: no such point; the points are vo1, object"
    ):
        sweep(spec, tmp_path / "x")
    assert not (tmp_path / "x").exists()
