"""Spatial sweeps: random stored rows recomputed with the library (mpcc.solve, Pinocchio)
at their stored posture and pose; the pose convention; starts; spatial spec errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

import mpcc
from mpcc.models.closure import close_chain
from mpcc.models.ik import position_limits
from mpcc.sweep import SweepError, load_sweep, read_samples
from mpcc.sweep.runner import sweep
from mpcc.sweep.seeds import start_postures
from mpcc.sweep.spatial import spatial_context

M = 14


def _spec(**closure: object) -> dict:
    return {
        "name": "spatial-small",
        "scenario": "baxter-wall",
        "methods": ["exact", "paper"],
        "vary": {
            "pose": {
                "random": {
                    "samples": 6,
                    "seed": 2,
                    "x": [-0.05, 0.05],
                    "z": [-0.03, 0.06],
                    "rx": [-0.15, 0.15],
                    "rz": [-0.2, 0.2],
                }
            },
            "compliance_blocks": {"object": [1.0, 3.0]},
        },
        "closure": closure,
        "chunk_size": 5,
    }


@pytest.fixture(scope="module")
def table(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    out = tmp_path_factory.mktemp("spatial")
    summary = sweep(_spec(), out)
    assert summary.samples == 12
    return read_samples(out)


def test_columns_and_pose_convention(table: pd.DataFrame) -> None:
    for name in (*(f"q_{j}" for j in range(M)), *(f"pose_{j}" for j in range(6))):
        assert name in table
    assert "q_14" not in table and "offset_angle" not in table
    assert table["closed"].all()
    p0 = np.array([0.78, 0.0, 0.05])  # baxter-wall's object.pose, rotation 0
    np.testing.assert_allclose(
        table[["pose_0", "pose_1", "pose_2"]], p0 + table[["offset_x", "offset_y", "offset_z"]]
    )
    for _, row in table.iterrows():
        R = pin.exp3(np.array([row[f"pose_{j}"] for j in (3, 4, 5)]))
        off = np.array([row["offset_rx"], row["offset_ry"], row["offset_rz"]])
        np.testing.assert_allclose(R, pin.exp3(off), atol=1e-12)
    lim = position_limits(spatial_context(load_sweep(_spec()).model_dump_json()).system.robot)
    Q = table[[f"q_{j}" for j in range(M)]].to_numpy()
    assert np.all(Q - lim.lower >= -1e-12) and np.all(lim.upper - Q >= -1e-12)


@pytest.mark.parametrize("pick", [0, 1, 2])
def test_random_rows_agree_with_the_library(table: pd.DataFrame, pick: int) -> None:
    row = table.iloc[int(np.random.default_rng(pick).integers(len(table)))]
    data = mpcc.load_scenario("baxter-wall").model_dump()
    data["object"]["pose"] = [float(row[f"pose_{j}"]) for j in range(6)]
    q = [float(row[f"q_{j}"]) for j in range(M)]
    data["arms"][0]["q"], data["arms"][1]["q"] = q[:7], q[7:]
    scale = float(row["compliance_scale_object"])
    data["compliance"]["object"] = [scale * v for v in data["compliance"]["object"]]
    sc = mpcc.scenario_from_dict(data)
    for method in ("exact", "paper"):
        sol = mpcc.solve(sc, method)
        assert not sol.closure.solved  # the stored posture closes the chain
        w = np.linalg.eigvalsh(sol.K_j)
        k_max = float(row[f"{method}_k_max"])
        np.testing.assert_allclose(k_max, w[-1], rtol=1e-8)
        np.testing.assert_allclose(row[f"{method}_k_min"], w[0], rtol=1e-8, atol=1e-9 * k_max)
        assert row[f"{method}_free_modes"] == sol.true.zero_stiffness_modes
        assert row[f"{method}_bounded"] == (sol.C_points is not None)
        if sol.C_points is not None:
            worst = max(e.relative_error for e in sol.true_errors)
            np.testing.assert_allclose(row[f"{method}_error_max"], worst, rtol=1e-8, atol=1e-12)
        if method == "exact":
            assert row["exact_realisable"] == sol.synthesis.details["realisable"]


def test_spatial_starts_are_derivable(tmp_path: Path) -> None:
    spec = _spec(starts=2, spread=0.3, seed=4)
    spec["vary"]["pose"]["random"]["samples"] = 2
    spec["vary"]["compliance_blocks"] = {}
    sweep(spec, tmp_path)
    tab = read_samples(tmp_path)
    ctx = spatial_context(load_sweep(spec).model_dump_json())
    lim = ctx.limits
    for _, row in tab.iterrows():
        k = int(row["start"])
        expected = start_postures(ctx.q0, np.array([int(row["sample"])]), k, 0.3, 4)[0]
        expected = np.clip(expected, lim.lower, lim.upper) if k else expected
        stored = np.array([row[f"start_{j}"] for j in range(M)])
        np.testing.assert_array_equal(stored, expected)
        pose = ctx.placement(
            np.array([row[f"offset_{a}"] for a in ("x", "y", "z", "rx", "ry", "rz")])
        )
        q = close_chain(ctx.system.robot, stored, pose, ctx.system.grasps, limits=lim).q
        np.testing.assert_array_equal(q, [row[f"q_{j}"] for j in range(M)])
        assert 1 <= row["starts_closed"] <= 2


@pytest.mark.parametrize(
    ("vary", "message"),
    [
        (
            {"pose": {"grid": {"angle": {"start": 0, "stop": 1, "num": 2}}}},
            r"vary\.pose\.grid\.angle: the scenario is spatial",
        ),
        ({"contacts": [["rigid", "rigid"]]}, r"vary\.contacts: planar scenarios only"),
        ({"compliance_blocks": {"wrist": [2.0]}}, r"no such point; the points are .*object"),
    ],
)
def test_spatial_spec_errors(tmp_path: Path, vary: dict, message: str) -> None:
    with pytest.raises(SweepError, match=message):
        sweep({"scenario": "baxter-wall", "vary": vary}, tmp_path / "x")
    assert not (tmp_path / "x").exists()


def test_planar_refuses_spatial_axes(tmp_path: Path) -> None:
    spec = {
        "scenario": "planar-collision-avoidance",
        "vary": {"pose": {"random": {"samples": 2, "z": [0, 0.1]}}},
    }
    with pytest.raises(
        SweepError,
        match=r"vary\.pose\.random\.z: the scenario is planar: its pose axes are x, y, angle",
    ):
        sweep(spec, tmp_path / "x")


def test_torque_columns_agree_with_the_library(tmp_path: Path) -> None:
    spec = _spec()
    spec["vary"]["pose"]["random"]["samples"] = 2
    spec["vary"]["compliance_blocks"] = {}
    spec["extra_columns"] = ["torque"]
    sweep(spec, tmp_path)
    tab = read_samples(tmp_path)
    row = tab.iloc[1]
    data = mpcc.load_scenario("baxter-wall").model_dump()
    data["object"]["pose"] = [float(row[f"pose_{j}"]) for j in range(6)]
    q = [float(row[f"q_{j}"]) for j in range(M)]
    data["arms"][0]["q"], data["arms"][1]["q"] = q[:7], q[7:]
    for method in ("exact", "paper"):
        jt = mpcc.solve(mpcc.scenario_from_dict(data), method).joint_torques
        assert jt is not None
        tau = [row[f"{method}_torque_{j}"] for j in range(M)]
        np.testing.assert_allclose(tau, jt.torque, rtol=1e-6, atol=1e-6 * np.abs(jt.torque).max())
        np.testing.assert_allclose(row[f"{method}_torque_ratio_max"], jt.ratio.max(), rtol=1e-6)
        assert row[f"{method}_torque_at_equilibrium"] == (jt.where == "loaded equilibrium")


def test_torque_columns_are_spatial_only(tmp_path: Path) -> None:
    spec = {"scenario": "planar-collision-avoidance", "extra_columns": ["torque"]}
    with pytest.raises(SweepError, match=r"^extra_columns: spatial scenarios only"):
        sweep(spec, tmp_path / "x")
