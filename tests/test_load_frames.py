"""One frame convention for loads and reported displacements, planar and spatial alike.

Loads are world-axis wrenches at each body's frame origin unless the load mapping says
``frame: body`` (the body's axes at t = 0, a dead load). ``simulate`` reports the object's
displacement in its frame at t = 0 (``object_displacement``) and in world axes
(``object_displacement_world``). Checked on scenarios whose object frame is rotated at
t = 0, against an independent route: ``exact`` realises C* (block diagonal, in each body's
frame), so under a small load on the object alone the object moves by C*_o F_body, with
F_body the wrench as the user wrote it in the body's axes.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import mpcc
from mpcc.cli import main
from mpcc.scenario.load import _parse, _read_source
from mpcc.simulation.run import PlanarWorld
from mpcc.solve import declared_load, prepare

PLANAR_ANGLE = 0.4
"""The planar object's angle at t = 0, rad."""
SPATIAL_TURN = [0.0, 0.0, 0.2]
"""The spatial object's rotation vector at t = 0, rad."""


def _data(name: str) -> dict[str, Any]:
    return json.loads(json.dumps(_parse(*_read_source(name))))  # YAML anchors unshared


def _rot2(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _planar(load: dict[str, Any] | None = None) -> mpcc.Scenario:
    d = _data("planar-collision-avoidance")
    d["object"]["pose"][2] = PLANAR_ANGLE
    d["load"] = load
    sc = mpcc.scenario_from_dict(d)
    assert isinstance(sc, mpcc.Scenario)
    return sc


def _spatial(load: dict[str, Any] | None = None) -> mpcc.SpatialScenario:
    d = _data("baxter-wall")
    d["object"]["pose"][3:] = SPATIAL_TURN
    if load is not None:
        d["load"] = load
    sc = mpcc.scenario_from_dict(d)
    assert isinstance(sc, mpcc.SpatialScenario)
    return sc


def test_planar_rotated_object_displacement_frames() -> None:
    """A body-frame load on a rotated planar object: the world wrench is R F_b, the
    body-frame displacement is C*_o F_b (exact realises C*) and the world one R times it."""
    F_b = np.array([-0.004, -0.05, 0.001])  # N, N, N·m in the object's axes at t = 0
    sc = _planar({"frame": "body", "object": F_b.tolist()})
    R = _rot2(PLANAR_ANGLE)
    r = mpcc.simulate(sc, "exact", settings={"duration": 3.0})
    assert not r.diverged
    F_w = np.r_[R @ F_b[:2], F_b[2]]
    np.testing.assert_allclose(r.loads["object"], F_w, rtol=1e-12, atol=1e-15)
    body, world = np.asarray(r.object_displacement), np.asarray(r.object_displacement_world)
    np.testing.assert_allclose(body, np.r_[R.T @ world[:2], world[2]], rtol=1e-12, atol=1e-15)
    C_o = np.diag(sc.compliance.object)
    scale = np.abs(C_o @ F_b).max()
    np.testing.assert_allclose(body, C_o @ F_b, atol=0.02 * scale)
    # the world-axis reading is not the body one here (the frames differ by 0.4 rad)
    assert np.abs(world[:2] - body[:2]).max() > 0.1 * scale
    pred = r.to_dict()["linear_prediction"]
    np.testing.assert_allclose(pred["object_displacement"], C_o @ F_b, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(
        pred["object_displacement_world"], np.r_[R @ (C_o @ F_b)[:2], (C_o @ F_b)[2]], atol=1e-15
    )


def test_spatial_rotated_object_displacement_frames() -> None:
    """The same in 3-D on baxter-wall with the box turned 0.2 rad about z (gravity off)."""
    F_b = np.array([0.01, 0.02, -0.01, 0.0, 0.001, 0.0005])  # N, N·m, box axes at t = 0
    sc = _spatial({"frame": "body", "object": F_b.tolist()})
    R = pin.exp3(np.array(SPATIAL_TURN))
    r = mpcc.simulate(sc, "exact", settings={"duration": 2.0, "gravity": [0.0, 0.0, 0.0]})
    assert not r.diverged
    np.testing.assert_allclose(r.loads["object"], np.r_[R @ F_b[:3], R @ F_b[3:]], atol=1e-15)
    body, world = np.asarray(r.object_displacement), np.asarray(r.object_displacement_world)
    np.testing.assert_allclose(body, np.r_[R.T @ world[:3], R.T @ world[3:]], atol=1e-15)
    C_o = np.diag(sc.compliance.object)
    expected = C_o @ F_b
    n = 3  # translations, then rotations: each judged on its own scale
    np.testing.assert_allclose(body[:n], expected[:n], atol=0.02 * np.abs(expected[:n]).max())
    np.testing.assert_allclose(body[n:], expected[n:], atol=0.02 * np.abs(expected[n:]).max())
    assert np.abs(world[:2] - body[:2]).max() > 0.1 * np.abs(expected[:2]).max()


def test_a_body_frame_declared_load_is_the_world_load_rotated() -> None:
    """declared_load (solve, compare, load-aware) turns each body's wrench by its rotation
    at the closed posture: the object's by its pose, a virtual object's by its link's."""
    w_obj, w_vo = [1.0, -2.0, 0.3], [0.5, 0.2, -0.1]
    sc = _planar({"frame": "body", "object": w_obj, "virtual_objects": {"vo1": w_vo}})
    system, closure, _ = prepare(sc)
    R_vo = np.asarray(system.robot.placement(closure.q, system.virtual_objects[0].frame).rotation)
    load = declared_load(sc)
    R = _rot2(PLANAR_ANGLE)
    np.testing.assert_allclose(load.object, np.r_[R @ w_obj[:2], w_obj[2]], atol=1e-15)
    np.testing.assert_allclose(
        load.virtual_objects["vo1"], np.r_[R_vo[:2, :2] @ w_vo[:2], w_vo[2]], atol=1e-15
    )
    world = _planar(
        {
            "object": load.object.tolist(),
            "virtual_objects": {"vo1": load.virtual_objects["vo1"].tolist()},
        }
    )
    again = declared_load(world)
    np.testing.assert_allclose(again.object, load.object, atol=0)
    np.testing.assert_allclose(again.virtual_objects["vo1"], load.virtual_objects["vo1"], atol=0)
    f_b = [0.0, 0.0, -3.0, 0.2, 0.0, 0.0]
    spatial = declared_load(_spatial({"frame": "body", "object": f_b}))
    Rs = pin.exp3(np.array(SPATIAL_TURN))
    np.testing.assert_allclose(spatial.object, np.r_[Rs @ f_b[:3], Rs @ f_b[3:]], atol=1e-15)


def test_sources_in_different_frames_merge_in_world_axes() -> None:
    """A declared body-frame load and a world-axis override (``--load``) merge per point,
    each turned into world axes first."""
    declared = {"frame": "body", "object": [1.0, 0.0, 0.0], "virtual_objects": {"vo1": [0, 1, 0]}}
    sc = _planar(declared)
    world = PlanarWorld(sc, {"load": {"object": [0.0, 2.0, 0.0]}})
    np.testing.assert_allclose(world.loads["object"], [0.0, 2.0, 0.0], atol=0)
    R_vo = world.system.robot.placement(world.q0, world.system.virtual_objects[0].frame).rotation
    np.testing.assert_allclose(world.loads["vo1"], [*(R_vo[:2, :2] @ [0.0, 1.0]), 0.0], atol=1e-15)
    body = PlanarWorld(sc, {"load": {"frame": "body", "object": [0.0, 2.0, 0.0]}})
    R = _rot2(PLANAR_ANGLE)
    np.testing.assert_allclose(body.loads["object"], [*(R @ [0.0, 2.0]), 0.0], atol=1e-15)


def test_a_bad_frame_is_refused() -> None:
    with pytest.raises(mpcc.ScenarioError, match=r"load\.frame"):
        _planar({"frame": "object", "object": [1.0, 0.0, 0.0]})
    with pytest.raises(mpcc.MpccError, match=r"simulation\.load\.frame: must be world or body"):
        PlanarWorld(_planar(), {"load": {"frame": "tool", "object": [1.0, 0.0, 0.0]}})


def test_spatial_load_option_errors_name_the_option(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "baxter-wall", "--load", "1,0,-1"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith("mpcc: error: --load: must be 6 finite numbers fx,fy,fz,mx,my,mz")


def test_load_frame_option(tmp_path: Any, capsys: pytest.CaptureFixture[str]) -> None:
    """``--load-frame body`` reads ``--load`` in the object's axes at t = 0."""
    import yaml

    path = tmp_path / "turned.yaml"
    path.write_text(yaml.safe_dump(_planar().model_dump()), encoding="utf-8")
    args = ["simulate", str(path), "--load", "0.01,0,0.001", "--duration", "0.2", "--json"]
    assert main([*args, "--load-frame", "body"]) == 0
    out = json.loads(capsys.readouterr().out)
    R = _rot2(PLANAR_ANGLE)
    np.testing.assert_allclose(out["loads"]["object"], [*(R @ [0.01, 0.0]), 0.001], atol=1e-15)
    assert main([*args, "--load-frame", "tool"]) == 2
    assert capsys.readouterr().err.startswith("mpcc: error: --load-frame: must be world or body")
