"""``mpcc close``: the scenario file with the joint angles that close its chain.

The scenario is read as written (its keys, not the validated model), closed as ``solve``
closes it (:func:`mpcc.solve.prepare`: given angles by limit-aware inverse kinematics,
missing ones by the posture finder, :mod:`mpcc.models.posture`), and written back as
YAML with each arm's ``q`` set to the closed posture and its ``q_init`` dropped; a relative
``urdf`` path is rewritten relative to the written file's folder. YAML comments of the
source are not kept. Nothing is written when closing fails.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mpcc.errors import ScenarioError
from mpcc.models.closure import Closure
from mpcc.models.ik import joint_name
from mpcc.scenario.load import _parse, _read_source, scenario_from_dict
from mpcc.scenario.spatial import AnyScenario, SpatialScenario
from mpcc.solve import prepare

DIGITS = 12
"""Decimals of the written joint angles (rad): 1e-12 rad moves a 1 m arm's tip 1e-12 m."""


@dataclass(frozen=True)
class ClosedScenario:
    """A scenario's data with the closed posture.

    Attributes:
        data: The scenario's keys with every arm's ``q`` set (``q_init`` dropped).
        closure: How the chain was closed.
        source: Where the scenario came from (a path or a built-in's file name).
        joints: Per arm, its joint names.
    """

    data: dict[str, Any]
    closure: Closure
    source: str
    joints: list[list[str]]
    urdfs: dict[int | None, str] = field(default_factory=dict)
    """Resolved URDF paths of relative ``urdf`` keys: arm index, or None for the top-level
    ``robot`` → absolute path."""
    moved: dict[str, float] = field(default_factory=dict)
    """Per arm with a given ``q``: its largest joint change by the closure, rad."""


def close_scenario(source: str | Path) -> ClosedScenario:
    """Close the chain of the scenario at ``source`` (a path or a built-in's name).

    Raises:
        ScenarioError: the scenario does not validate.
        ClosureError: the chain cannot be closed within the joint limits.
    """
    text, label = _read_source(source)
    data = _parse(text, label)
    if not isinstance(data, dict):
        raise ScenarioError("a scenario must be a mapping of keys", field=label)
    folder = Path(label).parent if Path(source).is_file() else None
    sc = scenario_from_dict(data, label=label, folder=folder)
    system, closure, _ = prepare(sc)
    robot = system.robot
    out = {**data, "arms": [dict(a) for a in data["arms"]]}
    joints, moved = [], {}
    for spec, arm in zip(out["arms"], robot.arms, strict=True):
        new = closure.q[arm.joints]
        if spec.get("q") is not None:
            moved[arm.name] = float(np.abs(new - np.asarray(spec["q"], dtype=float)).max())
        spec["q"] = [round(float(x), DIGITS) + 0.0 for x in new]
        spec.pop("q_init", None)
        joints.append([joint_name(robot, arm, i) for i in range(arm.n_joints)])
    return ClosedScenario(out, closure, label, joints, _relative_urdfs(data, sc), moved)


def _relative_urdfs(data: dict[str, Any], sc: AnyScenario) -> dict[int | None, str]:
    """The resolved paths of the scenario's relative ``urdf`` keys (see ClosedScenario)."""
    out: dict[int | None, str] = {}
    if not isinstance(sc, SpatialScenario):
        return out
    specs: list[tuple[int | None, Any, Any]] = [(None, data.get("robot"), sc.robot)]
    specs += [
        (i, a.get("robot"), s.robot)
        for i, (a, s) in enumerate(zip(data["arms"], sc.arms, strict=True))
    ]
    for key, raw, spec in specs:
        if not isinstance(raw, dict) or spec is None:
            continue
        given, resolved = str(raw.get("urdf", "")), str(spec.urdf)
        if given != resolved and not Path(given).is_absolute() and Path(resolved).is_absolute():
            out[key] = resolved
    return out


def write_closed(closed: ClosedScenario, out: str | Path) -> Path:
    """Write the closed scenario as YAML to ``out`` (created or replaced)."""
    path = Path(out)
    data = closed.data
    if closed.urdfs:  # relative paths: from the written file's folder
        data = {**data, "arms": [dict(a) for a in data["arms"]]}
        for key, resolved in closed.urdfs.items():
            holder = data if key is None else data["arms"][key]
            rel = os.path.relpath(resolved, path.resolve().parent)
            holder["robot"] = {**holder["robot"], "urdf": Path(rel).as_posix()}
    header = (
        f"# Written by `mpcc close` from {closed.source}: each arm's q closes the chain\n"
        f"# (largest tip gap {closed.closure.gap_after:.2g} m) within the joint limits.\n"
    )
    text = header + yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=96)
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"cannot write ({exc.strerror or exc})", field="--out") from None
    return path


def summary_lines(closed: ClosedScenario) -> list[str]:
    """What ``mpcc close`` prints: per arm, where its q came from and how good it is."""
    c = closed.closure
    found = {p.arm: p for p in c.found}
    lines = [f"closed: largest tip gap {c.gap_after:.3g} m (before {c.gap_before:.3g} m)"]
    for spec, names in zip(closed.data["arms"], closed.joints, strict=True):
        p = found.get(spec["name"])
        if p is None:
            change = closed.moved.get(spec["name"], 0.0)
            how = (
                f"given q, closed by inverse kinematics (largest joint change {change:.3g} rad)"
                if change > 0
                else "given q, already closed"
            )
        else:
            how = (
                f"found from {p.start} ({p.closed} of {p.starts} starts closed): residual "
                f"{p.residual:.2g} m, limit margin {p.margin:.3g}, sigma_min "
                f"{p.sigma_min:.3g}, score {p.score:.3g}"
            )
        lines.append(f"{spec['name']}: {how}")
        lines.append(
            "  q: " + ", ".join(f"{j} {x:.6f}" for j, x in zip(names, spec["q"], strict=True))
        )
    return lines
