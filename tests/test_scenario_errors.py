"""Bad input is refused with one line naming the field and the problem.

The rule (``docs/scenario.md``): ``mpcc solve FILE [--json]`` prints exactly one line
``mpcc: error: <field>: <problem>`` on standard error, nothing on standard output, no
traceback, and exits non-zero. Every case below starts from the built-in scenario, breaks
one thing, and is run through the command line in-process (``mpcc.cli.main``); a
representative subset also runs as a real ``python -m mpcc`` subprocess, and the schema
cases are checked through the library API (``ScenarioError.field``).
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import pytest
import yaml

import mpcc
from mpcc.cli import main
from tests.cli import run_mpcc

BUILTIN = "planar-collision-avoidance"
PATH = "<path>"
"""Stands for the scenario file's own path in an expected field."""


def builtin_text() -> str:
    return resources.files("mpcc.scenario").joinpath("builtins", f"{BUILTIN}.yaml").read_text()


_BASE = json.loads(json.dumps(yaml.safe_load(builtin_text())))
"""The built-in as plain data; the JSON round trip unshares the YAML anchor of the links."""


def base() -> dict[str, Any]:
    return copy.deepcopy(_BASE)


# -- mutations ------------------------------------------------------------------------------


def _walk(d: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        d = d[key]
    return d


def set_(*path: Any, value: Any) -> Callable[[dict], None]:
    def f(d: dict) -> None:
        _walk(d, path[:-1])[path[-1]] = value

    return f


def del_(*path: Any) -> Callable[[dict], None]:
    def f(d: dict) -> None:
        del _walk(d, path[:-1])[path[-1]]

    return f


def rename_top(old: str, new: str) -> Callable[[dict], None]:
    def f(d: dict) -> None:
        d[new] = d.pop(old)

    return f


def drop_arm(d: dict) -> None:
    d["arms"].pop()


def third_arm(d: dict) -> None:
    d["arms"].append({**copy.deepcopy(d["arms"][1]), "name": "arm3"})


def drop_last_q(d: dict) -> None:
    d["arms"][1]["q"].pop()


def drop_grasp(d: dict) -> None:
    d["grasps"].pop()


def rigid_with_friction(d: dict) -> None:
    d["grasps"][1].update(contact="rigid", friction=0.4)


def duplicate_vo(d: dict) -> None:
    d["virtual_objects"].append(dict(d["virtual_objects"][0], offset=0.05))


def vo_named_object(d: dict) -> None:
    d["virtual_objects"][0]["name"] = "object"
    d["compliance"]["virtual_objects"] = {"object": [0.01, 0.0005, 0.005]}
    d["weights"] = {"object": 1.0}


def extra_vo_compliance(d: dict) -> None:
    d["compliance"]["virtual_objects"]["vo2"] = [0.01, 0.01, 0.01]


def drop_vo_compliance(d: dict) -> None:
    d["compliance"]["virtual_objects"].clear()


def object_far_away(d: dict) -> None:
    d["object"]["pose"] = [3.0, 0.7, 0.0]


def two_frictionless(d: dict) -> None:
    # Non-parallel normals: the two normal forces span 2 of the 3 object coordinates.
    d["grasps"][0].update(contact="frictionless", normal=[1.0, 0.3])
    d["grasps"][1].update(contact="frictionless", normal=[-1.0, 0.3])


def builtin_plus(extra: str) -> Callable[[], str]:
    return lambda: builtin_text() + extra


def builtin_with(old: str, new: str) -> Callable[[], str]:
    def f() -> str:
        text = builtin_text()
        assert old in text
        return text.replace(old, new, 1)

    return f


# -- the cases ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One malformed scenario.

    Attributes:
        id: Test id.
        field: The field the message must start with (``PATH`` for the file itself).
        words: Words the problem must contain (case-insensitive).
        mutate: Breaks a copy of the built-in's data (then written as ``fmt``).
        text: Or: the file's raw text.
        fmt: ``yaml`` or ``json``.
        stage: ``load`` (the schema refuses it) or ``solve`` (the model does).
        missing: The file is not created at all.
        subprocess: Also run it as a real ``python -m mpcc`` subprocess.
    """

    id: str
    field: str
    words: tuple[str, ...]
    mutate: Callable[[dict], None] | None = None
    text: Callable[[], str] | None = None
    fmt: str = "yaml"
    stage: str = "load"
    missing: bool = False
    subprocess: bool = False


L = ("arms", 0, "links", 2)
CASES = [
    # the file itself
    Case("file-missing", PATH, ("no such file", BUILTIN), missing=True, subprocess=True),
    Case(
        "not-yaml",
        PATH,
        ("not valid yaml", "line"),
        text=lambda: "arms: [1, 2\n grasps: {",
        subprocess=True,
    ),
    Case("not-json", PATH, ("not valid json",), text=lambda: '{"arms": [', fmt="json"),
    Case("yaml-document-in-json-file", PATH, ("not valid json",), text=builtin_text, fmt="json"),
    Case("empty-file", PATH, ("empty",), text=lambda: ""),
    Case(
        "top-level-list",
        PATH,
        ("mapping", "list"),
        text=lambda: "- arms\n- object\n",
        subprocess=True,
    ),
    Case("top-level-scalar", PATH, ("mapping", "string"), text=lambda: "just a string\n"),
    Case("duplicate-yaml-key", PATH, ("'kind'", "twice"), text=builtin_plus("\nkind: planar\n")),
    Case(
        "duplicate-json-key",
        PATH,
        ("'kind'", "twice"),
        text=lambda: json.dumps(_BASE)[:-1] + ', "kind": "planar"}',
        fmt="json",
    ),
    # keys
    Case(
        "unknown-top-level-key",
        "virtual_object",
        ("unknown key", "virtual_objects"),
        rename_top("virtual_objects", "virtual_object"),
        subprocess=True,
    ),
    Case(
        "unknown-link-key",
        "arms[0].links[1].lenght",
        ("unknown key", "length"),
        set_("arms", 0, "links", 1, "lenght", value=0.2),
    ),
    Case("missing-arms", "arms", ("missing",), del_("arms")),
    Case("missing-object", "object", ("missing",), del_("object")),
    Case("missing-grasps", "grasps", ("missing",), del_("grasps"), fmt="json"),
    Case("missing-compliance", "compliance", ("missing",), del_("compliance")),
    Case(
        "missing-link-mass",
        "arms[1].links[3].mass",
        ("missing",),
        del_("arms", 1, "links", 3, "mass"),
    ),
    # arms
    Case("one-arm", "arms", ("2 arms", "got 1"), drop_arm, subprocess=True),
    Case("three-arms", "arms", ("2 arms", "got 3"), third_arm),
    Case("arms-not-a-list", "arms", ("list",), set_("arms", value={"arm1": {}})),
    Case(
        "duplicate-arm-names",
        "arms[1].name",
        ("duplicate", "arm1"),
        set_("arms", 1, "name", value="arm1"),
    ),
    Case(
        "link-length-zero",
        "arms[0].links[2].length",
        ("greater than 0", "got 0"),
        set_(*L, "length", value=0),
        subprocess=True,
    ),
    Case(
        "link-length-negative",
        "arms[0].links[2].length",
        ("greater than 0", "-0.2"),
        set_(*L, "length", value=-0.2),
    ),
    Case(
        "link-length-negative-json",
        "arms[0].links[2].length",
        ("greater than 0",),
        set_(*L, "length", value=-0.2),
        fmt="json",
    ),
    Case(
        "link-length-string",
        "arms[0].links[2].length",
        ("number", "'long'"),
        set_(*L, "length", value="long"),
    ),
    Case(
        "link-length-quoted-number",
        "arms[0].links[2].length",
        ("number", "'0.2'"),
        set_(*L, "length", value="0.2"),
    ),
    Case(
        "link-length-boolean",
        "arms[0].links[2].length",
        ("number", "true"),
        set_(*L, "length", value=True),
    ),
    # the built-in's links are one YAML anchor: the first link of both arms gets .nan
    Case(
        "link-length-nan",
        "arms[0].links[0].length",
        ("finite", "nan", "1 more problem"),
        text=builtin_with("{length: 0.2, mass: 0.5", "{length: .nan, mass: 0.5"),
        subprocess=True,
    ),
    Case(
        "link-length-nan-json",
        "arms[0].links[2].length",
        ("finite", "nan"),
        set_(*L, "length", value=math.nan),
        fmt="json",
    ),
    Case(
        "link-length-inf",
        "arms[0].links[2].length",
        ("finite", "inf"),
        set_(*L, "length", value=math.inf),
    ),
    Case(
        "link-mass-zero",
        "arms[1].links[0].mass",
        ("greater than 0",),
        set_("arms", 1, "links", 0, "mass", value=0),
    ),
    Case(
        "com-beyond-length",
        "arms[0].links[1].com",
        ("beyond", "0.2"),
        set_("arms", 0, "links", 1, "com", value=0.25),
    ),
    Case(
        "com-negative",
        "arms[0].links[1].com",
        ("greater than or equal to 0",),
        set_("arms", 0, "links", 1, "com", value=-0.01),
    ),
    Case(
        "inertia-negative",
        "arms[0].links[4].inertia",
        ("greater than 0", "-0.001"),
        set_("arms", 0, "links", 4, "inertia", value=-0.001),
    ),
    Case("no-links", "arms[0].links", ("at least 1",), set_("arms", 0, "links", value=[])),
    Case("q-length-mismatch", "arms[1].q", ("4 angles", "5 links"), drop_last_q, subprocess=True),
    Case(
        "base-two-numbers",
        "arms[0].base",
        ("3 numbers", "got 2"),
        set_("arms", 0, "base", value=[-0.5, 0.0]),
    ),
    Case("base-not-a-list", "arms[0].base", ("3 numbers",), set_("arms", 0, "base", value="left")),
    # object
    Case(
        "object-pose-four-numbers",
        "object.pose",
        ("3 numbers", "got 4"),
        set_("object", "pose", value=[0.0, 0.7, 0.0, 1.0]),
    ),
    Case(
        "object-mass-negative",
        "object.mass",
        ("greater than 0", "-5"),
        set_("object", "mass", value=-5.0),
    ),
    Case(
        "object-inertia-zero",
        "object.inertia",
        ("greater than 0",),
        set_("object", "inertia", value=0.0),
    ),
    Case(
        "object-shape-unknown",
        "object.shape",
        ("triangle", "box, circle"),
        set_("object", "shape", value={"triangle": [0.1, 0.2]}),
    ),
    Case(
        "object-shape-bad-box",
        "object.shape",
        ("box", "width, height"),
        set_("object", "shape", value={"box": [0.4, -0.1]}),
    ),
    Case(
        "object-shape-two-shapes",
        "object.shape",
        ("exactly one",),
        set_("object", "shape", value={"box": [0.4, 0.1], "circle": 0.2}),
    ),
    # grasps
    Case(
        "grasp-unknown-arm",
        "grasps[1].arm",
        ("unknown arm 'arm3'", "arms are arm1, arm2"),
        set_("grasps", 1, "arm", value="arm3"),
        subprocess=True,
    ),
    Case(
        "two-grasps-same-arm",
        "grasps[1].arm",
        ("arm1", "already grasps", "grasps[0]"),
        set_("grasps", 1, "arm", value="arm1"),
    ),
    Case("one-grasp", "grasps", ("one grasp per arm", "got 1"), drop_grasp),
    Case(
        "grasp-normal-zero",
        "grasps[0].normal",
        ("non-zero",),
        set_("grasps", 0, "normal", value=[0.0, 0.0]),
    ),
    Case(
        "grasp-point-three-numbers",
        "grasps[0].point",
        ("2 numbers", "got 3"),
        set_("grasps", 0, "point", value=[-0.2, 0.0, 0.0]),
    ),
    Case(
        "contact-unknown",
        "grasps[1].contact",
        ("unknown contact type 'glued'", "frictionless, point_with_friction, rigid"),
        set_("grasps", 1, "contact", value="glued"),
        subprocess=True,
    ),
    Case(
        "friction-on-rigid",
        "grasps[1].friction",
        ("applies to point_with_friction, not rigid",),
        rigid_with_friction,
        subprocess=True,
    ),
    Case(
        "friction-zero",
        "grasps[0].friction",
        ("greater than 0",),
        set_("grasps", 0, "friction", value=0.0),
    ),
    Case(
        "contact-unknown-json",
        "grasps[0].contact",
        ("frictionless, point_with_friction, rigid",),
        set_("grasps", 0, "contact", value="soft_finger"),
        fmt="json",
    ),
    # virtual objects
    Case(
        "vo-unknown-arm",
        "virtual_objects[0].arm",
        ("unknown arm 'arm9'", "arms are arm1, arm2"),
        set_("virtual_objects", 0, "arm", value="arm9"),
    ),
    Case(
        "vo-link-zero",
        "virtual_objects[0].link",
        ("greater than or equal to 1",),
        set_("virtual_objects", 0, "link", value=0),
    ),
    Case(
        "vo-link-beyond-arm",
        "virtual_objects[0].link",
        ("links 1..5", "got 6"),
        set_("virtual_objects", 0, "link", value=6),
        subprocess=True,
    ),
    Case(
        "vo-link-fractional",
        "virtual_objects[0].link",
        ("integer",),
        set_("virtual_objects", 0, "link", value=2.5),
    ),
    Case(
        "vo-offset-beyond-link",
        "virtual_objects[0].offset",
        ("beyond", "0.2"),
        set_("virtual_objects", 0, "offset", value=0.25),
    ),
    Case("vo-duplicate-name", "virtual_objects[1].name", ("duplicate", "vo1"), duplicate_vo),
    Case("vo-named-object", "virtual_objects[0].name", ("reserved",), vo_named_object),
    # compliance
    Case(
        "compliance-object-two-numbers",
        "compliance.object",
        ("3 numbers", "3×3", "got 2"),
        set_("compliance", "object", value=[0.01, 0.001]),
        subprocess=True,
    ),
    Case(
        "compliance-object-2x2",
        "compliance.object",
        ("3×3", "2×2"),
        set_("compliance", "object", value=[[0.01, 0.0], [0.0, 0.01]]),
    ),
    Case(
        "compliance-object-ragged",
        "compliance.object",
        ("3×3", "rows of lengths"),
        set_("compliance", "object", value=[[0.01, 0, 0], [0, 0.01], [0, 0, 0.1]]),
    ),
    Case(
        "compliance-object-string",
        "compliance.object",
        ("list of numbers",),
        set_("compliance", "object", value="stiff"),
    ),
    Case(
        "compliance-not-symmetric",
        "compliance.object",
        ("symmetric",),
        set_(
            "compliance", "object", value=[[0.01, 0.002, 0.0], [0.0, 0.001, 0.0], [0.0, 0.0, 0.1]]
        ),
    ),
    Case(
        "compliance-negative-definite",
        "compliance.virtual_objects.vo1",
        ("positive semi-definite",),
        set_("compliance", "virtual_objects", "vo1", value=[-0.01, -0.0005, -0.005]),
        subprocess=True,
    ),
    Case(
        "compliance-indefinite-matrix",
        "compliance.object",
        ("positive semi-definite",),
        set_("compliance", "object", value=[[0.01, 0.1, 0.0], [0.1, 0.01, 0.0], [0.0, 0.0, 0.1]]),
    ),
    Case(
        "compliance-all-zero",
        "compliance.object",
        ("non-zero",),
        set_("compliance", "object", value=[0.0, 0.0, 0.0]),
    ),
    Case(
        "compliance-nan-entry",
        "compliance.object",
        ("finite",),
        set_("compliance", "object", value=[0.01, math.nan, 0.1]),
    ),
    Case(
        "compliance-unknown-vo",
        "compliance.virtual_objects.vo2",
        ("vo2", "virtual objects are vo1"),
        extra_vo_compliance,
    ),
    Case(
        "compliance-missing-vo",
        "compliance.virtual_objects",
        ("missing", "'vo1'"),
        drop_vo_compliance,
    ),
    # weights
    Case(
        "weight-unknown-block",
        "weights.vo9",
        ("unknown block", "blocks are vo1, object"),
        set_("weights", "vo9", value=1.0),
        subprocess=True,
    ),
    Case("weight-zero", "weights.vo1", ("greater than 0",), set_("weights", "vo1", value=0.0)),
    Case(
        "weight-negative",
        "weights.object",
        ("greater than 0", "-1"),
        set_("weights", "object", value=-1.0),
    ),
    # kind
    Case(  # a planar file marked spatial is validated as spatial: it has no robot model
        "kind-spatial",
        "robot",
        ("required field is missing",),
        set_("kind", value="spatial"),
        subprocess=True,
    ),
    Case("kind-unknown", "kind", ("unknown kind 'foo'", "planar"), set_("kind", value="foo")),
    # the mechanism (well-formed files, impossible grasps)
    Case(
        "grasp-cannot-close",
        "grasps[",
        ("cannot reach",),
        object_far_away,
        stage="solve",
        subprocess=True,
    ),
    Case(
        "two-frictionless-contacts",
        "grasps",
        ("rank g_o = 2 < 3",),
        two_frictionless,
        stage="solve",
        subprocess=True,
    ),
]


def write_case(case: Case, tmp_path: Path) -> Path:
    path = tmp_path / f"{case.id}.{case.fmt}"
    if case.missing:
        return path
    if case.text is not None:
        text = case.text()
    else:
        data = base()
        assert case.mutate is not None
        case.mutate(data)
        text = json.dumps(data, indent=1) if case.fmt == "json" else yaml.safe_dump(data)
    path.write_text(text, encoding="utf-8")
    return path


def expected_field(case: Case, path: Path) -> str:
    return str(path) if case.field == PATH else case.field


def check_refusal(case: Case, path: Path, rc: int, out: str, err: str) -> None:
    assert rc != 0, f"exit status 0 for {case.id}; stdout: {out[:200]!r}"
    assert out == "", f"stdout must be empty on an error, got {out[:200]!r}"
    assert "Traceback" not in err
    assert err.endswith("\n") and err.count("\n") == 1, f"not exactly one line: {err!r}"
    line = err.rstrip("\n")
    prefix = "mpcc: error: "
    assert line.startswith(prefix), line
    message = line.removeprefix(prefix)
    field = expected_field(case, path)
    assert message.startswith(field), f"{message!r} does not start with the field {field!r}"
    if not field.endswith("["):
        assert message[len(field) : len(field) + 2] == ": ", message
    for word in case.words:
        assert word.lower() in message.lower(), f"{word!r} not in {message!r}"


@pytest.fixture(autouse=True)
def _no_debug(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("MPCC_DEBUG", raising=False)


def test_enough_cases() -> None:
    assert len(CASES) >= 35
    assert len({c.id for c in CASES}) == len(CASES)


def test_cases_start_from_a_valid_scenario(tmp_path: Path) -> None:
    """The unmutated built-in, written both ways, is accepted: each case breaks one thing."""
    for fmt, text in (("yaml", yaml.safe_dump(base())), ("json", json.dumps(base()))):
        path = tmp_path / f"ok.{fmt}"
        path.write_text(text, encoding="utf-8")
        assert mpcc.load_scenario(path).n_joints == 10


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_cli_refuses(case: Case, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_case(case, tmp_path)
    if case.id == "link-length-nan":
        assert ".nan" in path.read_text()
    rc = main(["solve", str(path), "--json"])
    captured = capsys.readouterr()
    check_refusal(case, path, rc, captured.out, captured.err)


SUBPROCESS_RUNS = [(c, True) for c in CASES if c.subprocess] + [
    (c, False) for c in CASES if c.id in ("file-missing", "link-length-zero", "grasp-cannot-close")
]


@pytest.mark.parametrize(
    ("case", "as_json"),
    SUBPROCESS_RUNS,
    ids=[f"{c.id}-{'json' if j else 'table'}" for c, j in SUBPROCESS_RUNS],
)
def test_subprocess_refuses(case: Case, as_json: bool, tmp_path: Path) -> None:
    path = write_case(case, tmp_path)
    r = run_mpcc("solve", str(path), *(["--json"] if as_json else []), timeout=60)
    check_refusal(case, path, r.returncode, r.stdout, r.stderr)


@pytest.mark.parametrize(
    "case", [c for c in CASES if c.stage == "load"], ids=[c.id for c in CASES if c.stage == "load"]
)
def test_library_raises_scenario_error(case: Case, tmp_path: Path) -> None:
    path = write_case(case, tmp_path)
    with pytest.raises(mpcc.ScenarioError) as info:
        mpcc.load_scenario(path)
    err = info.value
    assert isinstance(err, mpcc.MpccError)
    assert err.field == expected_field(case, path)
    assert str(err) == f"{err.field}: {err.message}"
    assert "\n" not in str(err)


@pytest.mark.parametrize(
    "case",
    [c for c in CASES if c.stage == "solve"],
    ids=[c.id for c in CASES if c.stage == "solve"],
)
def test_library_raises_model_error(case: Case, tmp_path: Path) -> None:
    path = write_case(case, tmp_path)
    scenario = mpcc.load_scenario(path)  # well formed
    with pytest.raises(mpcc.ModelError) as info:
        mpcc.solve(scenario, "paper")
    assert info.value.field is not None and info.value.field.startswith(case.field)


def test_cannot_close_is_a_closure_error(tmp_path: Path) -> None:
    data = base()
    object_far_away(data)
    with pytest.raises(mpcc.ClosureError, match="cannot reach") as info:
        mpcc.solve(mpcc.scenario_from_dict(data), "paper")
    assert info.value.field in ("grasps[0]", "grasps[1]")


@pytest.mark.parametrize(
    ("mutate", "field", "word"),
    [
        (set_("arms", 0, "links", 2, "length", value=-1.0), "arms[0].links[2].length", "greater"),
        (set_("grasps", 0, "arm", value="left"), "grasps[0].arm", "arms are arm1, arm2"),
        (set_("kind", value="spatial"), "robot", "required field is missing"),
        (drop_vo_compliance, "compliance.virtual_objects", "vo1"),
    ],
)
def test_scenario_from_dict(mutate: Callable[[dict], None], field: str, word: str) -> None:
    data = base()
    mutate(data)
    with pytest.raises(mpcc.ScenarioError) as info:
        mpcc.scenario_from_dict(data)
    assert info.value.field == field
    assert word in info.value.message


def test_scenario_from_dict_not_a_mapping() -> None:
    with pytest.raises(mpcc.ScenarioError, match="mapping"):
        mpcc.scenario_from_dict([1, 2, 3])


def test_unknown_builtin_lists_the_builtins(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["solve", "no-such-scenario", "--json"]) != 0
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("mpcc: error: no-such-scenario: ")
    assert BUILTIN in captured.err


def test_yaml_exponent_without_dot_is_a_number(tmp_path: Path) -> None:
    """PyYAML reads ``1.5e-3`` as a float but ``15e-4`` as a string; scenario files take both."""
    path = tmp_path / "exp.yaml"
    path.write_text(builtin_text().replace("inertia: 0.0015", "inertia: 15e-4"), encoding="utf-8")
    scenario = mpcc.load_scenario(path)
    assert scenario.arms[0].links[0].inertia == pytest.approx(0.0015)


# -- options ----------------------------------------------------------------------------------

OPTION_CASES = [
    (
        ["solve", BUILTIN, "--method", "nope", "--json"],
        "--method: ",
        ("unknown method 'nope'", "methods are", "paper"),
    ),
    (
        ["solve", BUILTIN, "--frobnicate"],
        "--frobnicate: ",
        ("no such option", "--method", "--json"),
    ),
    (["solve", BUILTIN, "--method"], "--method: ", ("requires an argument",)),
    (["solve", "--json"], "SCENARIO: ", ("missing",)),
    (["solve", BUILTIN, "extra", "--json"], "extra: ", ("unexpected",)),
    (["frobnicate"], "frobnicate: ", ("no such command", "solve", "scenarios")),
]


@pytest.mark.parametrize(
    ("argv", "start", "words"), OPTION_CASES, ids=[c[0][-1] for c in OPTION_CASES]
)
def test_bad_options(
    argv: list[str], start: str, words: tuple[str, ...], capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(argv)
    captured = capsys.readouterr()
    assert rc != 0
    assert captured.out == ""
    assert captured.err.count("\n") == 1
    assert captured.err.startswith("mpcc: error: " + start), captured.err
    for word in words:
        assert word in captured.err


@pytest.mark.parametrize("argv", [c[0] for c in OPTION_CASES[:2]], ids=["method", "option"])
def test_bad_options_subprocess(argv: list[str]) -> None:
    r = run_mpcc(*argv, timeout=60)
    assert r.returncode != 0
    assert r.stdout == ""
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("mpcc: error: --")
    assert "Traceback" not in r.stderr


# -- known problems outside the scenario/CLI layer ------------------------------------------------


def test_closure_error_names_the_grasp_as_listed() -> None:
    data = base()
    data["grasps"].reverse()  # arm2's grasp is grasps[0] in the file
    data["grasps"][0]["point"] = [3.0, 0.0]  # out of arm2's reach; arm1's grasp still closes
    with pytest.raises(mpcc.ClosureError) as info:
        mpcc.solve(mpcc.scenario_from_dict(data), "paper")
    assert "'arm2'" in info.value.message
    assert info.value.field == "grasps[0]"


def test_numpy_values_are_accepted_by_the_api() -> None:
    """The stricter number checks refuse strings and booleans, not NumPy arrays and scalars."""
    import numpy as np

    data = base()
    data["object"]["pose"] = np.array(data["object"]["pose"])
    data["arms"][0]["q"] = np.array(data["arms"][0]["q"])
    data["arms"][0]["links"][0]["mass"] = np.int64(1)
    data["virtual_objects"][0]["link"] = np.int64(3)
    data["compliance"]["object"] = np.diag(data["compliance"]["object"])
    scenario = mpcc.scenario_from_dict(data)
    assert scenario.virtual_objects[0].link == 3
    assert scenario.compliance.object[2] == [0.0, 0.0, 0.1]


def test_yaml_merge_keys_are_not_duplicate_keys(tmp_path: Path) -> None:
    """``<<: *anchor`` then an override is ordinary YAML, not a key given twice."""
    text = (
        builtin_text()
        .replace(
            "links: *links",
            "links:\n      - {<<: *link, mass: 0.6}\n      - *link\n      - *link\n"
            "      - *link\n      - *link",
            1,
        )
        .replace("links: &links\n      - {length", "links: &links\n      - &link {length", 1)
    )
    path = tmp_path / "merge.yaml"
    path.write_text(text, encoding="utf-8")
    scenario = mpcc.load_scenario(path)
    assert scenario.arms[1].links[0].mass == 0.6
    assert scenario.arms[1].links[0].length == 0.2
