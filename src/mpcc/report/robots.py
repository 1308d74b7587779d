"""``mpcc robots``: the built-in robot names, their arms and suggested tip frames."""

from __future__ import annotations

import json
from typing import Any

from rich.table import Table

from mpcc.scenario.robots import RobotEntry


def robots_to_dict(entries: list[RobotEntry]) -> list[dict[str, Any]]:
    """One record per robot: name, description, URDF path, problem, arms (label, joints,
    tip, joints to lock between the root and the arm)."""
    return [
        {
            "name": e.name,
            "description": e.robot.description,
            "urdf": None if e.path is None else str(e.path),
            "available": e.problem is None,
            "problem": e.problem,
            "arms": [
                {
                    "label": a.label,
                    "n_joints": len(a.joints),
                    "joints": list(a.joints),
                    "tip": a.tip,
                    "lock": list(a.lock),
                }
                for a in e.robot.arms
            ],
        }
        for e in entries
    ]


def robots_to_json(entries: list[RobotEntry]) -> str:
    return json.dumps(robots_to_dict(entries), indent=2)


def robots_table(entries: list[RobotEntry]) -> Table:
    """The rich table: a row per arm of each robot."""
    t = Table(title="Built-in robots (urdf: NAME)", title_justify="left")
    for col in ("name", "arm", "joints", "tip frame", "lock", "robot"):
        t.add_column(col)
    for e in entries:
        for k, a in enumerate(e.robot.arms):
            first = k == 0
            joints = f"{len(a.joints)}: {a.joints[0]} … {a.joints[-1]}"
            about = e.robot.description if e.problem is None else f"unavailable: {e.problem}"
            t.add_row(
                e.name if first else "",
                a.label,
                joints,
                a.tip,
                ", ".join(a.lock) or "-",
                about if first else "",
            )
    return t
