"""``mpcc simulate``: JSON keys, --load, divergence exit status, errors; clearance."""

from __future__ import annotations

import json

import numpy as np

from mpcc.simulation.clearance import Disc, link_clearances, parse_obstacles
from tests.cli import run_mpcc

BUILTIN = "planar-collision-avoidance"
KEYS = {
    "object_displacement",
    "virtual_object_displacements",
    "linear_prediction",
    "min_clearance",
    "steady",
    "diverged",
    "duration",
    "timestep",
}


run = run_mpcc


def test_simulate_json_keys_and_load_override():
    p = run("simulate", BUILTIN, "--method", "exact", "--load=-0.005,-0.05,0", "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert set(d) >= KEYS
    assert d["loads"]["object"] == [-0.005, -0.05, 0.0]
    assert len(d["object_displacement"]) == 3
    assert set(d["virtual_object_displacements"]) == {"vo1"}
    lin = d["linear_prediction"]
    assert set(lin) >= {"object_displacement", "virtual_object_displacements"}
    assert np.allclose(d["object_displacement"], lin["object_displacement"], atol=2e-6)
    assert d["steady"] is True and d["diverged"] is False
    assert 0.0295 < d["min_clearance"] < 0.0305  # 3 cm from the obstacles, barely moved
    assert d["timestep"] > 0 and d["duration"] > 0


def test_simulate_paper_has_no_linear_prediction():
    p = run(
        "simulate", BUILTIN, "--method", "paper", "--load=0,-0.1,0", "--duration", "0.3", "--json"
    )
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["linear_prediction"] is None and d["free_modes"] == 3


def test_simulate_divergence_exits_non_zero_with_the_failure():
    p = run(
        "simulate", BUILTIN, "--method", "paper", "--timestep", "0.02", "--duration", "1", "--json"
    )
    assert p.returncode == 3
    d = json.loads(p.stdout)
    assert d["diverged"] is True and d["object_displacement"] is None and d["failure"]
    assert p.stderr.startswith("mpcc: error: the simulation diverged")


def test_simulate_errors_are_one_line():
    for args in (
        ("simulate", BUILTIN, "--load", "1,2"),
        ("simulate", BUILTIN, "--method", "nope"),
        ("simulate", "no-such-scenario.yaml"),
    ):
        p = run(*args)
        assert p.returncode == 2, (args, p.stderr)
        assert p.stdout == ""
        assert p.stderr.count("\n") == 1 and p.stderr.startswith("mpcc: error: ")


def test_clearance_of_segments_and_discs():
    discs, warnings = parse_obstacles(
        [{"name": "a", "circle": {"center": [0.0, 1.0], "radius": 0.5}}, {"name": "b", "box": {}}]
    )
    assert len(discs) == 1 and len(warnings) == 1 and "b" in warnings[0]
    joints = [np.array([[-1.0, 0.0], [1.0, 0.0], [1.0, 2.0]])]
    c = link_clearances(joints, discs, 0.0)
    assert np.allclose(c, [0.5, 0.5])
    c = link_clearances(joints, [Disc("c", np.array([0.0, 0.2]), 0.5)], 0.05)
    assert np.allclose(c, [0.2 - 0.5 - 0.05, 1.0 - 0.5 - 0.05])  # overlap is negative
