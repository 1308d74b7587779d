"""Tables and JSON of ``mpcc compare``."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
from rich.console import Group
from rich.markup import escape
from rich.table import Table
from rich.text import Text

from mpcc.analysis.prediction import Prediction
from mpcc.compare import Comparison, ComparisonRow


def _f(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _pred(p: Prediction | None) -> dict[str, Any] | None:
    if p is None:
        return None
    return {
        "object": [float(x) for x in p.object],
        "virtual_objects": {k: [float(x) for x in v] for k, v in p.virtual_objects.items()},
        "basis": p.basis,
    }


def comparison_to_dict(c: Comparison) -> dict[str, Any]:
    """JSON-ready form: one entry per (method, object_only)."""
    return {
        "scenario": c.scenario,
        "points": c.points,
        "load": c.load,
        "object_weight": c.weight,
        "units": {
            "k": "N·m/rad",
            "load": "N, N·m, world axes at each body's frame origin",
            "object_weight": "N, world axes",
            "object_displacement": "world axes [m, m, rad]",
            "virtual_object_displacement": "own frame at the unloaded posture [m, m, rad]",
        },
        "runs": [
            {
                "method": r.method,
                "object_only": r.object_only,
                "errors": r.errors,
                "errors_basis": r.errors_basis if r.errors is not None else None,
                "tangent_errors_under_load": r.tangent_errors,
                "k_min": _f(r.k_min),
                "k_max": _f(r.k_max),
                "condition": _f(r.condition),
                "zero_stiffness_modes": r.zero_stiffness_modes,
                "linear_prediction": _pred(r.prediction),
                "static_displacement": _pred(r.static),
                "note": r.note,
                "warnings": r.warnings,
            }
            for r in c.rows
        ],
    }


def comparison_to_json(c: Comparison) -> str:
    return json.dumps(comparison_to_dict(c), indent=2, allow_nan=False)


def _pct(x: float | None) -> Text:
    if x is None:
        return Text("—", style="dim")
    style = "green" if x < 1e-6 else ("yellow" if x < 0.1 else "red")
    return Text(f"{100 * x:.3g} %", style=style)


def _label(r: ComparisonRow) -> list[str]:
    return [r.method, "object only" if r.object_only else "MPCC"]


def _vec(v: np.ndarray | None) -> str:
    return "—" if v is None else "[" + ", ".join(f"{x:+.3g}" for x in v) + "]"


def _load_table(c: Comparison) -> Table:
    """The declared load, one row per part, and the object's weight (spatial)."""
    title = f"{c.scenario}: the load the 'under load' results are for"
    t = Table(title=title, title_justify="left")
    for col in ("part", "acts on", "value", "unit"):
        t.add_column(col)
    wrench_unit = "N, N, N·m" if _dim(c) == 3 else "N, N, N, N·m, N·m, N·m"
    for name, value in c.load.items():
        if name == "squeeze":
            t.add_row("squeeze", "the contacts", f"{value:.4g}", "N")
            continue
        assert isinstance(value, list)
        part = "declared wrench"
        where = "object (its origin)" if name == "object" else f"{name} (its point)"
        t.add_row(part, where, _vec(np.asarray(value)), wrench_unit)
    if c.weight is not None:
        t.add_row("weight m_o·g", "object (its centre of mass)", _vec(np.asarray(c.weight)), "N")
    t.caption = "world axes, at each body's frame origin. " + (
        "The object's weight is part of every 'under load' result (it always acts; "
        "the servo's feed-forward τ_o carries it at the reference posture, so it "
        "changes the tangent compliance, not the posture); the linear C·F column "
        "is for the declared wrenches only."
        if c.weight is not None
        else "Planar scenarios have no gravity: the declared wrenches are the whole load."
    )
    t.caption_justify = "left"
    return t


def _dim(c: Comparison) -> int:
    obj = c.load.get("object")
    return len(obj) if isinstance(obj, list) else 3


def _error_table(c: Comparison) -> Table:
    """Compliance errors (unloaded and under load) and K_j's conditioning per run."""
    t = Table(title=f"{c.scenario}: true compliance against C* per block", title_justify="left")
    for col in ("method", "control"):
        t.add_column(col)
    for p in c.points:
        t.add_column(f"{p} error", justify="right")
    for p in c.points:
        t.add_column(f"{p} under load", justify="right")
    for col in ("k_min (N·m/rad)", "k_max (N·m/rad)", "cond K_j", "free modes"):
        t.add_column(col, justify="right")
    for r in c.rows:
        errs = [_pct(r.errors[p]) if r.errors else _pct(None) for p in c.points]
        tan = [_pct(r.tangent_errors[p]) if r.tangent_errors else _pct(None) for p in c.points]
        stats = (
            [f"{r.k_min:.3g}", f"{r.k_max:.3g}", f"{r.condition:.3g}", str(r.zero_stiffness_modes)]
            if math.isfinite(r.k_max)
            else ["—"] * 4
        )
        t.add_row(*_label(r), *errs, *tan, *stats)
    weight = " and the object's weight" if c.weight is not None else ""
    t.caption = (
        "error: ‖C_true,ii − C*_ii‖/‖C*_ii‖ at the unloaded posture (over the resisted motions "
        "when free modes leave the points still); under load: the same for the tangent "
        f"compliance at the equilibrium under the declared load{weight} (load table below)"
    )
    t.caption_justify = "left"
    return t


def _point(p: Prediction | None, name: str) -> np.ndarray | None:
    if p is None:
        return None
    return p.object if name == "object" else p.virtual_objects.get(name)


def render_comparison(c: Comparison) -> Group:
    """Tables: compliance errors and stiffness; the load; displacements under the load."""
    parts: list[Table | Text] = [_error_table(c), _load_table(c)]
    if any(r.prediction is not None or r.static is not None for r in c.rows):
        d = Table(title="Displacement under the load above", title_justify="left")
        unit = escape(" [m, m, rad]" if _dim(c) == 3 else " [m, m, m, rad, rad, rad]")
        for col in ("method", "control", "point", "linear C·F" + unit, "nonlinear statics" + unit):
            d.add_column(col)
        for r in c.rows:
            for k, p in enumerate(c.points):
                d.add_row(
                    *(_label(r) if k == 0 else ["", ""]),
                    p,
                    _vec(_point(r.prediction, p)),
                    _vec(_point(r.static, p)),
                    end_section=k == len(c.points) - 1,
                )
        d.caption = (
            "object: world axes; virtual objects: their own frame at the unloaded posture. "
            "— : unbounded (free modes that move the point), no equilibrium, or singular K_j"
        )
        d.caption_justify = "left"
        parts.append(d)
    notes = [
        f"{r.method} ({'object only' if r.object_only else 'MPCC'}): {r.note}"
        for r in c.rows
        if r.note
    ]
    if notes:
        parts.append(Text("\n".join(notes), style="yellow"))
    return Group(*parts)
