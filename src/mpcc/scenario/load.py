"""Reading scenarios from files or from the built-in collection.

Every failure becomes a :class:`mpcc.ScenarioError` whose one-line message names the field,
e.g. ``arms[1].links[0].mass: must be greater than 0``.
"""

from __future__ import annotations

import difflib
import json
import re
import typing
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from mpcc.errors import ScenarioError
from mpcc.scenario.ranges import check_ranges
from mpcc.scenario.schema import Scenario, _FieldError
from mpcc.scenario.spatial import AnyScenario, SpatialScenario

_BUILTIN_PACKAGE = "mpcc.scenario"
_BUILTIN_DIR = "builtins"


class _DuplicateKeyError(ValueError):
    pass


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, with two fixes for scenario files.

    * ``1e-3`` is a float (YAML 1.2), not the string ``"1e-3"`` (PyYAML's YAML 1.1);
    * a key given twice in one mapping is an error, not silently the last value.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag.endswith(":merge"):
                continue  # merge keys (<<) and complex keys: left to PyYAML
            key = self.construct_object(key_node, deep=True)
            duplicate = key in seen
            seen.add(key)
            if duplicate:
                mark = key_node.start_mark
                raise _DuplicateKeyError(
                    f"key {key!r} is given twice (line {mark.line + 1}, column {mark.column + 1})"
                )
        return super().construct_mapping(node, deep=deep)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _parse(text: str, label: str) -> Any:
    """The data of a YAML or JSON document; a :class:`ScenarioError` naming the file."""
    try:
        if label.lower().endswith(".json"):
            return json.loads(text, object_pairs_hook=_json_object)
        return yaml.load(text, Loader=_Loader)  # a SafeLoader subclass
    except _DuplicateKeyError as exc:
        raise ScenarioError(str(exc), field=label) from None
    except yaml.MarkedYAMLError as exc:
        where = exc.problem_mark or exc.context_mark
        what = exc.problem or exc.context or "syntax error"
        at = f" at line {where.line + 1}, column {where.column + 1}" if where else ""
        raise ScenarioError(f"not valid YAML: {what}{at}", field=label) from None
    except yaml.YAMLError as exc:
        first = (str(exc).strip().splitlines() or ["syntax error"])[0]
        raise ScenarioError(f"not valid YAML: {first}", field=label) from None
    except json.JSONDecodeError as exc:
        raise ScenarioError(
            f"not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}", field=label
        ) from None


def _json_object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKeyError(f"key {key!r} is given twice")
        out[key] = value
    return out


def builtin_scenarios() -> dict[str, str]:
    """Names of the built-in scenarios, mapped to their one-line descriptions."""
    out: dict[str, str] = {}
    folder = resources.files(_BUILTIN_PACKAGE).joinpath(_BUILTIN_DIR)
    for entry in sorted(folder.iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".yaml"):
            data = yaml.load(entry.read_text(encoding="utf-8"), Loader=_Loader)
            out[entry.name[: -len(".yaml")]] = str(data.get("description", "")).strip()
    return out


PLANAR_ONLY = "the compiled Controller fast path, BatchAnalysis and mpcc bench"
"""What reads planar scenarios only (everything else takes both kinds)."""


def load_scenario(source: str | Path) -> AnyScenario:
    """Load a planar or spatial scenario from a YAML/JSON file, or by a built-in's name.

    ``kind: spatial`` gives a :class:`~mpcc.scenario.spatial.SpatialScenario`, anything
    else (``planar``, the default) a :class:`Scenario`; every mpcc entry point
    (``solve``, ``analyze``, ``compare``, ``simulate``, the controllers) takes either.

    Args:
        source: A path to a ``.yaml``/``.yml``/``.json`` file, or a built-in's name
            (see :func:`builtin_scenarios`).

    Raises:
        ScenarioError: The file is missing, unreadable, or does not validate.
    """
    return load_any_scenario(source)


def load_planar_scenario(source: str | Path, *, user: str = PLANAR_ONLY) -> Scenario:
    """:func:`load_scenario` for the tools that read planar scenarios only (``user``
    names them in the error).

    Raises:
        ScenarioError: As :func:`load_scenario`, or the scenario is spatial (on ``kind``).
    """
    sc = load_any_scenario(source)
    if not isinstance(sc, Scenario):
        raise ScenarioError(
            f"the scenario is spatial, and {user} support planar scenarios only "
            "(mpcc.load_scenario reads both kinds)",
            field="kind",
        )
    return sc


def load_any_scenario(source: str | Path) -> AnyScenario:
    """Load a planar or spatial scenario (file path or built-in name); the same as
    :func:`load_scenario`.

    Raises:
        ScenarioError: The file is missing, unreadable, or does not validate.
    """
    text, label = _read_source(source)
    data = _parse(text, label)
    if data is None:
        raise ScenarioError("the file is empty (a scenario is a mapping of keys)", field=label)
    folder = Path(label).parent if Path(source).is_file() else None
    return scenario_from_dict(data, label=label, folder=folder)


def scenario_from_dict(
    data: Any, *, label: str = "scenario", folder: str | Path | None = None
) -> AnyScenario:
    """Validate a parsed scenario mapping (the keys of a scenario file).

    ``kind: spatial`` selects :class:`~mpcc.scenario.spatial.SpatialScenario`; anything
    else (``planar``, the default) :class:`Scenario`.

    Args:
        folder: Where relative paths in the scenario (a URDF's) are taken from: the
            scenario file's folder; the working directory when None.
    """
    if not isinstance(data, dict):
        raise ScenarioError(
            f"a scenario must be a mapping of keys, got {_type_name(data)}", field=label
        )
    check_ranges(data)  # implausible magnitudes, before anything computes with them
    if "name" not in data and label != "scenario":
        data = {**data, "name": Path(label).stem}
    root: type[Scenario] | type[SpatialScenario] = (
        SpatialScenario if data.get("kind") == "spatial" else Scenario
    )
    try:
        context = None if folder is None else {"folder": str(folder)}
        return root.model_validate(data, context=context)
    except ValidationError as exc:
        raise _to_scenario_error(exc, root) from None


def _read_source(source: str | Path) -> tuple[str, str]:
    path = Path(source)
    if path.is_file():
        try:
            return path.read_text(encoding="utf-8"), str(path)
        except UnicodeDecodeError:
            raise ScenarioError("cannot read: not UTF-8 text", field=str(path)) from None
        except OSError as exc:
            raise ScenarioError(f"cannot read ({exc.strerror or exc})", field=str(path)) from None
    name = str(source)
    builtins = builtin_scenarios()
    if name in builtins:
        folder = resources.files(_BUILTIN_PACKAGE).joinpath(_BUILTIN_DIR)
        return folder.joinpath(f"{name}.yaml").read_text(encoding="utf-8"), f"{name}.yaml"
    what = "is a directory, not a scenario file" if path.is_dir() else "no such file"
    raise ScenarioError(
        f"{what}, and no built-in scenario has that name; built-ins are {', '.join(builtins)}",
        field=name,
    )


_TAG = re.compile(r"^(?:function-\w+|[a-z_]+\[.*\]|\[key\])$")
"""Parts of a pydantic error location that name a validator or a union member, not a key."""


def _loc(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif _TAG.match(str(part)):
            continue
        else:
            out += f".{part}" if out else str(part)
    return out


def _join(prefix: str, field: str) -> str:
    if not prefix:
        return field
    return prefix + (field if field.startswith("[") else f".{field}")


def _model_at(loc: tuple[Any, ...], root: type[BaseModel] = Scenario) -> type[BaseModel] | None:
    """The schema model whose keys an error location's last part is among."""
    model: type[BaseModel] = root
    for part in loc[:-1]:
        if isinstance(part, int) or _TAG.match(str(part)):
            continue
        info = model.model_fields.get(str(part))
        inner = _inner_model(info.annotation) if info is not None else None
        if inner is None:
            return None
        model = inner
    return model


def _inner_model(tp: Any) -> type[BaseModel] | None:
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return tp
    for arg in typing.get_args(tp):
        found = _inner_model(arg)
        if found is not None:
            return found
    return None


def _type_name(value: Any) -> str:
    names = {dict: "a mapping", list: "a list", str: "a string", bool: "a boolean"}
    if value is None:
        return "nothing (null)"
    return names.get(type(value), f"a {type(value).__name__}")


def _scalar(value: Any) -> bool:
    return value is None or isinstance(value, bool | int | float | str)


def _message(err: Any, root: type[BaseModel] = Scenario) -> str:
    kind = err["type"]
    msg = str(err["msg"]).removeprefix("Value error, ")
    value = err.get("input")
    if kind == "missing":
        return "required field is missing"
    if kind == "extra_forbidden":
        key = str(err["loc"][-1])
        model = _model_at(tuple(err["loc"]), root)
        if model is None:
            return "unknown key"
        keys = list(model.model_fields)
        close = difflib.get_close_matches(key, keys, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        return f"unknown key {key!r}{hint}; keys are {', '.join(keys)}"
    if msg.startswith("Input should be "):
        msg = "must be " + msg.removeprefix("Input should be ")
        if _scalar(value):
            msg = msg.replace(", got ", " (got ", 1) + ")" if ", got " in msg else msg
            msg += f", got {value!r}"
        elif kind.endswith("_type"):
            msg += f", got {_type_name(value)}"
    elif msg.startswith(("List should have", "Tuple should have", "Dictionary should have")):
        rest = msg.split("should have", 1)[1].replace(" after validation, not ", ", got ")
        msg = "must have" + rest
    return msg


def _to_scenario_error(exc: ValidationError, root: type[BaseModel] = Scenario) -> ScenarioError:
    errors = exc.errors()
    err = errors[0]
    field = _loc(tuple(err["loc"]))
    inner = (err.get("ctx") or {}).get("error")
    if isinstance(inner, _FieldError):
        # A cross-field error carries its own field path, relative to where it was raised.
        field, msg = _join(field, inner.field), inner.message
    else:
        msg = _message(err, root)
    more = len(errors) - 1
    if more:
        msg += f" (and {more} more problem{'s' if more > 1 else ''})"
    return ScenarioError(msg, field=field or "scenario")
