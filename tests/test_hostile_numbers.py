"""Hostile numbers: implausible magnitudes are refused naming the field, numerical failures
become one-line errors saying what was computed, and NumPy's warnings stay off the screen.

The fuzz test mutates the built-in scenarios (junk, NaN, ±inf, ±1e308, 1e20, 1e-300, sign
flips, scalings) with a fixed seed and runs each through ``mpcc solve --json`` in-process:
every run ends in a clean one-line error (exit 2, no traceback) or a finite answer, never
an internal error, and nothing of NumPy's RuntimeWarnings is printed.
"""

from __future__ import annotations

import copy
import importlib
import json
import random
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import mpcc
from mpcc.cli import main, quiet_numpy
from mpcc.errors import NumericalError, computing
from mpcc.scenario.load import _parse, _read_source
from mpcc.scenario.ranges import check_ranges

HOSTILE: list[Any] = [
    "abc",
    None,
    [],
    {},
    True,
    float("nan"),
    float("inf"),
    -float("inf"),
    1e308,
    -1e308,
    1e20,
    -1e20,
    1e-300,
    0,
    1e154,
]


def _builtin(name: str) -> dict[str, Any]:
    """The built-in's data, YAML anchors unshared."""
    return json.loads(json.dumps(_parse(*_read_source(name))))


def _numbers(x: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    if isinstance(x, dict):
        return [p for k, v in x.items() for p in _numbers(v, (*path, k))]
    if isinstance(x, list):
        return [p for i, v in enumerate(x) for p in _numbers(v, (*path, i))]
    if isinstance(x, int | float) and not isinstance(x, bool):
        return [path]
    return []


def _mutate(data: dict[str, Any], rng: random.Random) -> tuple[dict[str, Any], list[str]]:
    """1–3 numbers of ``data`` replaced by hostile values, sign flips or scalings."""
    out = copy.deepcopy(data)
    paths = _numbers(out)
    done = []
    for _ in range(rng.choice([1, 1, 2, 3])):
        path = rng.choice(paths)
        holder = out
        for key in path[:-1]:
            holder = holder[key]
        old = holder[path[-1]]
        r = rng.random()
        number = isinstance(old, int | float) and not isinstance(old, bool)
        if r < 0.2 and number:
            new = -old
        elif r < 0.35 and number:
            new = old * rng.choice([1e3, 1e6, 1e10, 1e-6, 1e-12])
        else:
            new = rng.choice(HOSTILE)
        holder[path[-1]] = new
        done.append(f"{'.'.join(map(str, path))}={new!r}")
    return out, done


CASES = [
    ("planar-collision-avoidance", "exact", 70),
    ("planar-collision-avoidance", "paper", 60),
    ("planar-collision-avoidance", "diagonal", 8),
    ("baxter-wall", "exact", 50),
    ("baxter-wall-two-wrists", "exact", 20),
]


@pytest.mark.parametrize(("name", "method", "count"), CASES)
def test_mutated_builtins_end_cleanly(
    name: str, method: str, count: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rng = random.Random(f"{name}/{method}")
    base = _builtin(name)
    outcomes = {"error": 0, "finite": 0}
    for k in range(count):
        data, what = _mutate(base, rng)
        path = tmp_path / f"m{k}.yaml"
        path.write_text(yaml.safe_dump(data), encoding="utf-8")
        rc = main(["solve", str(path), "--method", method, "--json"])
        out, err = capsys.readouterr()
        assert "RuntimeWarning" not in err and "numerical warning" not in err, (what, err)
        assert "internal error" not in err and "Traceback" not in err, (what, err)
        if rc == 0:
            sol = json.loads(out)
            assert np.all(np.isfinite(np.array(sol["joint_stiffness"], dtype=float))), what
            outcomes["finite"] += 1
        else:
            assert rc == 2 and out == "", (what, rc, err)
            assert err.count("\n") == 1 and err.startswith("mpcc: error: "), (what, err)
            outcomes["error"] += 1
    assert outcomes["error"] > 0  # the mutations do reach the checks


@pytest.mark.parametrize(
    ("where", "value", "field", "words"),
    [
        (("arms", 0, "links", 1, "length"), 1e20, "arms[0].links[1].length", ("1e+20 m", "1000")),
        (("arms", 1, "links", 0, "length"), 1e308, "arms[1].links[0].length", ("plausible",)),
        (("compliance", "object", 2), 1e308, "compliance.object[2]", ("compliances",)),
        (("compliance", "object", 0), 1e-20, "compliance.object[0]", ("1e-12",)),
        (("object", "mass"), 1e9, "object.mass", ("kg", "1e+06")),
        (("object", "pose", 0), -1e5, "object.pose[0]", ("m or rad",)),
        (("grasps", 0, "normal", 1), 1e300, "grasps[0].normal[1]", ("direction",)),
        (("weights", "vo1"), 1e-300, "weights.vo1", ("priority weights",)),
    ],
)
def test_implausible_magnitudes_are_refused_naming_the_field(
    where: tuple[Any, ...], value: float, field: str, words: tuple[str, ...]
) -> None:
    data = _builtin("planar-collision-avoidance")
    data.setdefault("weights", {})
    holder: Any = data
    for key in where[:-1]:
        holder = holder[key]
    holder[where[-1]] = value
    with pytest.raises(mpcc.ScenarioError) as info:
        mpcc.scenario_from_dict(data)
    assert info.value.field == field
    for word in words:
        assert word in info.value.message


def test_spatial_magnitudes_are_refused() -> None:
    data = _builtin("baxter-wall")
    data["arms"][0]["tip"]["offset"] = [0.0, 0.0, 1e20]
    with pytest.raises(mpcc.ScenarioError, match=r"arms\[0\]\.tip\.offset\[2\]: 1e\+20 m"):
        mpcc.scenario_from_dict(data)
    data = _builtin("baxter-wall")
    data["gravity"] = [0.0, 0.0, -1e5]
    with pytest.raises(mpcc.ScenarioError, match=r"gravity\[2\].*m/s²"):
        mpcc.scenario_from_dict(data)


def test_every_builtin_lies_within_the_ranges() -> None:
    for name in mpcc.builtin_scenarios():
        check_ranges(_builtin(name))  # raises on the first implausible number


def test_a_numerical_failure_names_what_was_computed(monkeypatch: pytest.MonkeyPatch) -> None:
    """A LinAlgError inside a stage becomes a NumericalError naming the stage."""
    solve_module = importlib.import_module("mpcc.solve")  # the module, not mpcc.solve()

    def broken(*args: Any, **kwargs: Any) -> Any:
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(solve_module, "close_system", broken)
    with pytest.raises(NumericalError, match=r"while closing the chain.*Singular matrix"):
        mpcc.solve("planar-collision-avoidance")
    with pytest.raises(NumericalError, match="while adding"), computing("adding"):
        raise FloatingPointError("overflow")
    with pytest.raises(mpcc.ScenarioError), computing("loading"):
        raise mpcc.ScenarioError("passes through unchanged")


def test_cli_turns_a_numerical_failure_into_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    solve_module = importlib.import_module("mpcc.solve")  # the module, not mpcc.solve()

    def broken(*args: Any, **kwargs: Any) -> Any:
        raise np.linalg.LinAlgError("SVD did not converge")

    monkeypatch.setattr(solve_module, "close_system", broken)
    assert main(["solve", "planar-collision-avoidance", "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith("mpcc: error: numerical failure while closing the chain")


def test_numpy_warnings_do_not_reach_the_user(capsys: pytest.CaptureFixture[str]) -> None:
    """Inside the CLI an overflow shows as one plain line, not NumPy's RuntimeWarning."""
    with quiet_numpy(debug=False):
        np.float64(1e308) * np.float64(10.0)
        np.float64(1e308) * np.float64(100.0)
    err = capsys.readouterr().err
    assert "RuntimeWarning" not in err
    assert err.count("\n") == 1 and "overflow" in err and "and 1 more" in err


@pytest.mark.parametrize("k", ["1e308", "1e-300", "1e200"])
def test_implausible_given_stiffness_is_refused(k: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze", "planar-collision-avoidance", "--stiffness", k, "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith("mpcc: error: stiffness: largest entry") and "1e+09 N·m/rad" in err


def test_implausible_load_option_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "planar-collision-avoidance", "--load", "1e300,0,0"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith("mpcc: error: --load: 1e+300 is not physically plausible")
