"""The ``mpcc`` command line against the contract of ``docs/scenario.md``.

Each test runs the real ``python -m mpcc`` in a subprocess and reads what it prints.
"""

from __future__ import annotations

import copy
import json
import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import mpcc
from tests.cli import run_mpcc

BUILTIN = "planar-collision-avoidance"
CONTRACT_KEYS = {
    "method",
    "q",
    "points",
    "joint_stiffness",
    "desired_compliance",
    "model_compliance",
    "compliance",
    "zero_stiffness_modes",
}


run = run_mpcc


def solve_json(*args: str) -> dict[str, Any]:
    """``mpcc solve ... --json``: exit 0, nothing on stderr, one JSON object on stdout."""
    r = run("solve", *args, "--json")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    out = json.loads(r.stdout)  # the whole of stdout is one JSON document
    assert isinstance(out, dict)
    return out


def builtin_data() -> dict[str, Any]:
    text = resources.files("mpcc.scenario").joinpath("builtins", f"{BUILTIN}.yaml").read_text()
    return json.loads(json.dumps(yaml.safe_load(text)))  # plain data, the YAML anchor unshared


def matrix(value: Any, n: int) -> np.ndarray:
    """``value`` as an n×n array of finite numbers, checking it is a list of n lists of n."""
    assert isinstance(value, list) and len(value) == n
    assert all(isinstance(row, list) and len(row) == n for row in value)
    assert all(isinstance(x, int | float) and math.isfinite(x) for row in value for x in row)
    return np.array(value, dtype=float)


def check_contract(out: dict[str, Any], *, method: str, points: list[str], m: int, l: int) -> None:
    assert set(out) >= CONTRACT_KEYS
    assert out["method"] == method
    assert out["points"] == points
    q = out["q"]
    assert isinstance(q, list) and len(q) == m
    assert all(isinstance(x, int | float) and math.isfinite(x) for x in q)
    K = matrix(out["joint_stiffness"], m)
    np.testing.assert_allclose(K, K.T, rtol=0, atol=1e-9 * np.abs(K).max())
    nl = len(points) * l
    for key in ("desired_compliance", "model_compliance"):
        matrix(out[key], nl)
    modes = out["zero_stiffness_modes"]
    assert isinstance(modes, int) and not isinstance(modes, bool) and modes >= 0
    if out["compliance"] is None:
        assert modes > 0, "compliance null but no zero-stiffness mode"
    else:
        C = matrix(out["compliance"], nl)
        assert modes == 0, "a finite compliance with zero-stiffness modes"
        np.testing.assert_allclose(C, C.T, rtol=0, atol=1e-9 * np.abs(C).max())


def tips(data: dict[str, Any], q: list[float]) -> list[np.ndarray]:
    """Tip positions of both arms (planar forward kinematics, independent of mpcc)."""
    out, k = [], 0
    for arm in data["arms"]:
        x, y, a = arm["base"]
        p = np.array([x, y], dtype=float)
        for link in arm["links"]:
            a += q[k]
            k += 1
            p = p + link["length"] * np.array([math.cos(a), math.sin(a)])
        out.append(p)
    return out


def grasp_points(data: dict[str, Any]) -> list[np.ndarray]:
    """World grasp point of each arm, in arm order."""
    x, y, a = data["object"]["pose"]
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    by_arm = {g["arm"]: np.array([x, y]) + R @ np.array(g["point"]) for g in data["grasps"]}
    return [by_arm[arm["name"]] for arm in data["arms"]]


@pytest.fixture(scope="module")
def paper() -> dict[str, Any]:
    return solve_json(BUILTIN, "--method", "paper")


def test_paper_json_holds_the_contract(paper: dict[str, Any]) -> None:
    check_contract(paper, method="paper", points=["vo1", "object"], m=10, l=3)


def test_paper_json_values(paper: dict[str, Any]) -> None:
    data = builtin_data()
    # the built-in closes: the angles used are the file's, and nothing was closed by IK
    q_file = [x for arm in data["arms"] for x in arm["q"]]
    np.testing.assert_allclose(paper["q"], q_file, rtol=0, atol=1e-12)
    assert not any("inverse kinematics" in w for w in paper.get("warnings", []))
    # C* is the file's blocks, virtual object first, block diagonal
    C_star = np.array(paper["desired_compliance"])
    expected = np.diag(data["compliance"]["virtual_objects"]["vo1"] + data["compliance"]["object"])
    np.testing.assert_allclose(C_star, expected, rtol=1e-12, atol=0)


def test_paper_json_is_strict_json() -> None:
    """No NaN/Infinity tokens (which Python's json would accept but other readers refuse)."""
    r = run("solve", BUILTIN, "--json")
    assert r.returncode == 0, r.stderr

    def refuse(token: str) -> None:
        raise AssertionError(f"non-standard JSON token {token}")

    json.loads(r.stdout, parse_constant=refuse)


def test_object_only() -> None:
    out = solve_json(BUILTIN, "--method", "paper", "--object-only")
    check_contract(out, method="paper", points=["object"], m=10, l=3)
    assert len(out["desired_compliance"]) == 3


def test_default_method_is_exact() -> None:
    """``solve`` without ``--method`` is ``exact`` (CLI and Python API alike)."""
    out = solve_json(BUILTIN)
    assert out["method"] == "exact"
    exact = solve_json(BUILTIN, "--method", "exact")
    np.testing.assert_allclose(out["joint_stiffness"], exact["joint_stiffness"], rtol=1e-12)
    assert mpcc.solve(BUILTIN).method == "exact"
    assert np.linalg.eigvalsh(np.array(out["joint_stiffness"])).min() > 0


def test_table_output() -> None:
    r = run("solve", BUILTIN)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    for word in ("C_true", "C*", "vo1", "object", "arm1.q1", "arm2.q5"):
        assert word in r.stdout
    with pytest.raises(json.JSONDecodeError):
        json.loads(r.stdout)


def test_scenarios_lists_the_builtin() -> None:
    r = run("scenarios")
    assert r.returncode == 0, r.stderr
    assert BUILTIN in r.stdout


def test_help() -> None:
    r = run("--help")
    assert r.returncode == 0
    assert "solve" in r.stdout and "scenarios" in r.stdout


@pytest.fixture(scope="module")
def yaml_and_json(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, dict]:
    folder = tmp_path_factory.mktemp("formats")
    data = builtin_data()
    (folder / "s.yaml").write_text(yaml.safe_dump(data), encoding="utf-8")
    (folder / "s.json").write_text(json.dumps(data, indent=2), encoding="utf-8")
    return (
        solve_json(str(folder / "s.yaml"), "--method", "paper"),
        solve_json(str(folder / "s.json"), "--method", "paper"),
    )


def test_json_scenario_file_works_like_yaml(yaml_and_json: tuple[dict, dict]) -> None:
    from_yaml, from_json = yaml_and_json
    check_contract(from_json, method="paper", points=["vo1", "object"], m=10, l=3)
    assert set(from_yaml) == set(from_json)
    for key in ("q", "joint_stiffness", "desired_compliance", "model_compliance"):
        np.testing.assert_allclose(from_json[key], from_yaml[key], rtol=1e-12, atol=1e-12)
    assert from_json["points"] == from_yaml["points"]
    assert from_json["zero_stiffness_modes"] == from_yaml["zero_stiffness_modes"]


def test_file_gives_the_same_answer_as_the_builtin(
    yaml_and_json: tuple[dict, dict], paper: dict[str, Any]
) -> None:
    np.testing.assert_allclose(yaml_and_json[0]["joint_stiffness"], paper["joint_stiffness"])


def test_open_chain_is_closed_by_inverse_kinematics(tmp_path: Path) -> None:
    data = builtin_data()
    opened = copy.deepcopy(data)
    opened["arms"][0]["q"][1] += 0.01
    opened["arms"][1]["q"][3] -= 0.01
    q_file = [x for arm in opened["arms"] for x in arm["q"]]
    gaps_before = [
        np.linalg.norm(t - g)
        for t, g in zip(tips(opened, q_file), grasp_points(opened), strict=True)
    ]
    assert max(gaps_before) > 1e-3  # the file's q really leaves the chain open
    path = tmp_path / "open.yaml"
    path.write_text(yaml.safe_dump(opened), encoding="utf-8")

    out = solve_json(str(path), "--method", "paper")
    check_contract(out, method="paper", points=["vo1", "object"], m=10, l=3)
    q_used = out["q"]
    assert np.abs(np.subtract(q_used, q_file)).max() > 1e-4, "the JSON's q is the file's q"
    assert np.abs(np.subtract(q_used, q_file)).max() < 0.1, "IK moved far from the file's q"
    # the angles used close the chain (checked with our own forward kinematics)
    for tip, target in zip(tips(opened, q_used), grasp_points(opened), strict=True):
        assert np.linalg.norm(tip - target) < 1e-6
    warnings = out.get("warnings", [])
    assert any("inverse kinematics" in w for w in warnings), warnings
    assert out["closure"]["solved_by_ik"] is True


def test_open_chain_warning_in_the_table(tmp_path: Path) -> None:
    opened = builtin_data()
    opened["arms"][1]["q"][0] += 0.01
    path = tmp_path / "open.yaml"
    path.write_text(yaml.safe_dump(opened), encoding="utf-8")
    r = run("solve", str(path))
    assert r.returncode == 0, r.stderr
    assert "inverse kinematics" in " ".join(r.stdout.split())


def test_typer_exit_codes_reach_the_shell() -> None:
    """``raise typer.Exit(n)`` inside a command must give exit status n."""
    import typer

    from mpcc.cli import app, main

    @app.command("_exit_probe", hidden=True)
    def _probe() -> None:
        raise typer.Exit(4)

    try:
        assert main(["_exit_probe"]) == 4
    finally:
        app.registered_commands[:] = [c for c in app.registered_commands if c.name != "_exit_probe"]
