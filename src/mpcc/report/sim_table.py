"""Human-readable tables of simulation runs (rich)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rich import box
from rich.console import Group
from rich.table import Table
from rich.text import Text

from mpcc.simulation.result import SimulationResult

_COMPONENTS = (("dx", "m"), ("dy", "m"), ("dphi", "rad"))
_SPATIAL = (("dx", "m"), ("dy", "m"), ("dz", "m"), ("rx", "rad"), ("ry", "rad"), ("rz", "rad"))


def _components(r: SimulationResult) -> tuple[tuple[str, str], ...]:
    d = r.object_displacement
    spatial = r.info.get("kind") == "spatial" or (d is not None and len(d) == 6)
    return _SPATIAL if spatial else _COMPONENTS


def _g(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"


def displacement_table(r: SimulationResult) -> Table:
    """Simulated against linearly predicted displacement, per point and component."""
    pred = r.prediction
    basis = "C_true" if pred is None else pred.basis
    t = Table(
        title="Displacements at the end of the run (each body in its frame at t = 0; "
        "object (world): the object's in world axes)",
        title_justify="left",
    )
    for col in ("point", "coord", "unit", "simulated", f"linear ({basis})·F", "difference"):
        t.add_column(col, justify="left" if col in ("point", "coord", "unit") else "right")
    rows: list[tuple[str, Any, Any]] = [
        ("object", r.object_displacement, None if pred is None else pred.object),
        ("object (world)", r.object_displacement_world, r.prediction_object_world),
    ]
    for name in r.history.virtual_objects:
        sim = (
            None if r.virtual_object_displacements is None else r.virtual_object_displacements[name]
        )
        rows.append((name, sim, None if pred is None else pred.virtual_objects[name]))
    for name, sim, lin in rows:
        for i, (coord, unit) in enumerate(_components(r)):
            s = None if sim is None else float(sim[i])
            p = None if lin is None else float(lin[i])
            diff = None if s is None or p is None else s - p
            t.add_row(name if i == 0 else "", coord, unit, _g(s), _g(p), _g(diff))
    return t


def status_lines(r: SimulationResult) -> Text:
    """Steady / diverged, clearance, timing and warnings, one per line."""
    lines = Text()
    state = (
        "DIVERGED: " + (r.failure or "") if r.diverged else ("steady" if r.steady else "not steady")
    )
    lines.append(
        f"run: {state}\n", style="red" if r.diverged else ("green" if r.steady else "yellow")
    )
    lines.append(
        f"simulated {r.duration:.4g} s at dt = {r.timestep:.3g} s "
        f"(stable limit {r.info['stable_timestep']:.3g} s), "
        f"real-time factor {_g(r.info.get('real_time_factor'))}\n"
    )
    if r.min_clearance is not None:
        lines.append(f"min clearance link–obstacle over the run: {r.min_clearance:.4g} m\n")
    errs = r.relative_error()
    if errs:
        lines.append(
            "relative difference to the linear prediction: "
            + ", ".join(f"{k} {100 * v:.3g} %" for k, v in errs.items())
            + "\n"
        )
    soft = r.info["constraint_softness"]
    lines.append(
        f"grasp constraints: largest violation {soft['max_violation_m']:.3g} m "
        f"(MuJoCo's softness, compliance {_g(soft['compliance'])} m/N)\n"
    )
    for w in r.warnings:
        lines.append(f"warning: {w}\n", style="yellow")
    return lines


def render_simulation(r: SimulationResult) -> Group:
    """Everything ``mpcc simulate`` prints without ``--json``."""
    head = Text(
        f"scenario {r.scenario}   method {r.method}"
        + ("   object only" if r.object_only else "")
        + "   loads "
        + ", ".join(f"{k} {list(v)}" for k, v in r.loads.items())
        + (" (N, N·m, world axes)" if len(_components(r)) == 6 else " (N, N, N·m, world axes)")
        + (f"   gravity {r.info['gravity']} m/s² (compensated)" if r.info.get("gravity") else "")
        + "\n"
    )
    return Group(head, displacement_table(r), status_lines(r))


def summary_table(runs: Sequence[dict[str, Any]], vo: str | None) -> Table:
    """One row per demo run: object and virtual-object displacement, clearance, state."""
    t = Table(
        title="Demo summary at the end of each run (m, rad; "
        + (f"virtual object {vo}; " if vo else "")
        + "clearance: smallest over the run, m)",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        show_edge=False,
        pad_edge=False,
    )
    cols = ["run", "obj dx", "obj dy", "obj dphi"]
    if vo:
        cols += ["dy_vo", "dphi_vo"]
    cols += ["clear", "state"]
    for c in cols:
        t.add_column(c, justify="left" if c in ("run", "state") else "right", no_wrap=c == "run")
    for run in runs:
        o = run["object_displacement"]
        v = (run["virtual_object_displacements"] or {}).get(vo) if vo else None
        name = run.get("variant", run["method"])
        row = [f"{name} {'obj-only' if run['object_only'] else 'MPCC'}"]
        row += ["-"] * 3 if o is None else [f"{x:.3g}" for x in o]
        if vo:
            row += ["-"] * 2 if v is None else [f"{v[1]:.3g}", f"{v[2]:.3g}"]
        clear = run["min_clearance"]
        state = "DIVERGED" if run["diverged"] else ("steady" if run["steady"] else "moving")
        row += ["-" if clear is None else f"{clear:.3g}", state]
        t.add_row(*row)
    return t
