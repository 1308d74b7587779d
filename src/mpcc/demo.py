"""``mpcc demo``: the paper's collision-avoidance experiment (section 4), measured.

Runs the built-in ``planar-collision-avoidance`` scenario under the paper's load
f_ext = [−5, −50, 0] (N, N, N·m, world axes, at the object's centre of mass) with MPCC and
with object-only compliance control, for the ``paper`` method and the project's best
method, then writes plots, ``results.json`` and ``report.md`` (see
:mod:`mpcc.report.demo_markdown`). Besides the four runs it measures what explains them:
a load sweep (how far from linear the response is), the limit (buckling) load of each
stiffness from the independent static analysis, and the claims (a)–(c) in the linear
model as well.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from mpcc.analysis.spatial_statics import statics_for
from mpcc.analysis.statics_base import PlanarLoad
from mpcc.methods import METHODS
from mpcc.scenario.load import load_planar_scenario
from mpcc.scenario.schema import Scenario
from mpcc.simulation import simulate
from mpcc.simulation.claims import evaluate_claims, judge_claims, linear_claims, vo_link
from mpcc.simulation.clearance import parse_obstacles
from mpcc.simulation.result import SimulationResult
from mpcc.solve import prepare

SCENARIO = "planar-collision-avoidance"
SWEEP_SCALES = (0.001, 0.01, 0.03, 0.1, 0.3, 1.0)
"""Load magnitudes of the sweep, as fractions of the paper's f_ext."""
RECOMPUTE = "+recompute"
"""Suffix of a variant whose K_j is re-solved at the current posture while simulating."""
RECOMPUTE_INTERVAL = 0.05
"""s between stiffness updates of a ``+recompute`` variant."""


def variant(name: str) -> tuple[str, dict[str, Any]]:
    """The method and the extra settings of a run name (``exact`` or ``exact+recompute``)."""
    if name.endswith(RECOMPUTE):
        return name.removesuffix(RECOMPUTE), {"recompute_stiffness": RECOMPUTE_INTERVAL}
    return name, {}


def best_method(declared_load: bool = True) -> str:
    """The project's best method for the experiment: ``load-aware`` when the scenario
    declares its load (the paper's protocol keeps K_j fixed from t = 0, and only a K_j
    designed for the load holds it), else ``exact``; ``paper`` if neither is registered."""
    if declared_load and "load-aware" in METHODS:
        return "load-aware"
    return "exact" if "exact" in METHODS else "paper"


def control_name(object_only: bool) -> str:
    return "object only" if object_only else "MPCC"


def progress_bar(width: int = 34) -> Progress:
    """The demos' progress display on standard error: a bar per run, percent, time."""
    return Progress(
        TextColumn(f"{{task.description:<{width}}}"),
        BarColumn(),
        TextColumn("{task.percentage:>5.1f} %"),
        TimeElapsedColumn(),
        console=Console(stderr=True),
    )


def run_demo(
    out: str | Path = "mpcc-demo",
    *,
    scenario: str | Path = SCENARIO,
    duration: float = 20.0,
    methods: list[str] | None = None,
    extra: list[str] | None = None,
    sweep: bool = True,
    console: Console | None = None,
) -> dict[str, Any]:
    """Run the experiment and write everything to ``out``; returns ``results.json``'s data.

    Args:
        out: Output directory (created).
        scenario: A planar scenario (name or path); default the paper's experiment.
        duration: Simulated time of each main run, s.
        methods: Methods to compare (default: ``paper`` and :func:`best_method`, i.e.
            ``load-aware`` for the paper's declared load); their runs
            are ``results.json``'s ``runs``.
        extra: Further runs, reported in ``extra_runs``: method names, or a method name
            with ``+recompute`` (K_j re-solved at the current posture every 0.05 s). Default:
            ``exact`` (the design for small loads) and ``exact+recompute``.
        sweep: Also run the load sweep of ``exact`` (default on): how far its response
            to the load direction stays linear.
        console: Where progress and the summary go (default: standard output for the
            summary, standard error for progress).
    """
    from mpcc.report.demo_markdown import write_report

    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    sc = load_planar_scenario(scenario, user="the planar demo")
    methods, extra, linear_method = _plan(sc, methods, extra)
    f_ext = tuple(float(x) for x in (sc.declared_load.object or (-5.0, -50.0, 0.0)))
    system, closure, mats = prepare(sc)
    sweep_rows: list[dict[str, Any]] = []
    with progress_bar() as prog:
        results = _runs(prog, sc, methods + extra, f_ext, duration)
        if sweep:
            sweep_rows = _load_sweep(prog, sc, linear_method, f_ext, duration)
        limits = _limit_loads(prog, system, closure.q, results, f_ext)
    claims = _claims(sc, (system, mats, closure.q), methods + extra, results, sweep_rows, f_ext)
    data = _results_data(sc, f_ext, duration, (methods, extra), results, claims, limits)
    data["load_sweep"] = sweep_rows
    (outdir / "results.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    discs, _ = parse_obstacles(list(sc.obstacles))
    write_report(outdir, sc, system, mats, closure.q, results, data, discs)
    _print_summary(console, sc, data, outdir)
    return data


def _plan(
    sc: Scenario, methods: list[str] | None, extra: list[str] | None
) -> tuple[list[str], list[str], str]:
    """The compared methods (default ``paper`` and the best one for the declared load),
    the extra runs (default the linear design, with and without recompute) and the
    linear design's method (the load sweep's)."""
    has_load = sc.declared_load.object is not None and any(sc.declared_load.object)
    methods = methods or list(dict.fromkeys(["paper", best_method(has_load)]))
    linear_method = "exact" if "exact" in METHODS else methods[-1]
    if extra is None:
        extra = [linear_method, linear_method + RECOMPUTE]
    return methods, [m for m in extra if m not in methods], linear_method


def _runs(
    prog: Any, sc: Scenario, names: list[str], f_ext: tuple[float, ...], duration: float
) -> dict[tuple[str, bool], SimulationResult]:
    """Every run name with MPCC and with object-only control, at the full load."""
    results: dict[tuple[str, bool], SimulationResult] = {}
    for name in names:
        method, more = variant(name)
        for oo in (False, True):
            task = prog.add_task(f"{name}, {control_name(oo)}", total=1.0)

            def advance(f: float, task: TaskID = task) -> None:
                prog.update(task, completed=f)

            settings = {"load": {"object": list(f_ext)}, "duration": duration}
            results[(name, oo)] = simulate(
                sc,
                method,
                object_only=oo,
                settings={**settings, "stop_when_steady": False, **more},
                progress=advance,
            )
            prog.update(task, completed=1.0)
    return results


def _load_sweep(
    prog: Any, sc: Scenario, best: str, f_ext: tuple[float, ...], duration: float
) -> list[dict[str, Any]]:
    """The linear design's runs at scaled loads: how far its response stays linear."""
    rows = []
    task = prog.add_task(f"load sweep ({best})", total=2 * len(SWEEP_SCALES))
    for oo in (False, True):
        for s in SWEEP_SCALES:
            r = simulate(
                sc,
                best,
                object_only=oo,
                settings={"load": {"object": [s * x for x in f_ext]}, "duration": duration},
            )
            rows.append(_sweep_row(best, oo, s, f_ext, r))
            prog.advance(task)
    return rows


def _limit_loads(
    prog: Any,
    system: Any,
    q: Any,
    results: dict[tuple[str, bool], SimulationResult],
    f_ext: tuple[float, ...],
) -> dict[str, float | None]:
    """The limit (buckling) load of every fixed K_j, N (``None``: none found)."""
    fixed = {k: r for k, r in results.items() if not variant(k[0])[1]}
    task = prog.add_task("limit loads (static analysis)", total=len(fixed))
    limits: dict[str, float | None] = {}
    for (method, oo), sol in fixed.items():
        load_f = PlanarLoad(object=np.asarray(f_ext, dtype=float))
        s_crit = statics_for(system, q, sol.K_j, load_f).limit_factor()
        limits[f"{method}, {control_name(oo)}"] = (
            None if s_crit is None else s_crit * float(np.linalg.norm(f_ext[:2]))
        )
        prog.advance(task)
    return limits


def _claims(
    sc: Scenario,
    chain: tuple[Any, Any, Any],
    names: list[str],
    results: dict[tuple[str, bool], SimulationResult],
    sweep_rows: list[dict[str, Any]],
    f_ext: tuple[float, ...],
) -> dict[str, Any]:
    """The paper's claims per run name, judged on the simulation, on the small-load runs
    and on the linear model (``chain``: the system, its matrices and θ(0)); none without
    a virtual object on a link."""
    target = vo_link(sc)
    if target is None:
        return {}
    system, mats, q = chain
    claims: dict[str, Any] = {}
    for method in names:
        mp, base = results[(method, False)], results[(method, True)]
        claims[method] = {
            "simulated": evaluate_claims(mp, base, *target),
            "linear_model": linear_claims(sc, system, mats, q, mp, base, f_ext, *target),
            "simulated_small_load": _small_load_claims(sweep_rows, method, target[0]),
        }
    return claims


def _results_data(
    sc: Scenario,
    f_ext: tuple[float, ...],
    duration: float,
    names: tuple[list[str], list[str]],
    results: dict[tuple[str, bool], SimulationResult],
    claims: dict[str, Any],
    limits: dict[str, float | None],
) -> dict[str, Any]:
    """``results.json``'s data (the load sweep's rows are added after)."""
    methods, extra = names
    return {
        "scenario": sc.name,
        "load": {"object": list(f_ext)},
        "duration": duration,
        "methods": methods,
        "extra_methods": extra,
        "runs": [
            {"method": m, "object_only": oo, "variant": m, **r.to_dict()}
            for (m, oo), r in results.items()
            if m in methods
        ],
        "extra_runs": [
            {"variant": m, **r.to_dict(), "object_only": oo}
            for (m, oo), r in results.items()
            if m in extra
        ],
        "claims": claims,
        "limit_loads_N": limits,
    }


def _print_summary(
    console: Console | None, sc: Scenario, data: dict[str, Any], outdir: Path
) -> None:
    """The runs' table and where the files went."""
    from mpcc.report.sim_table import summary_table

    vo = sc.virtual_objects[0].name if sc.virtual_objects else None
    if console is None:
        console = Console()
        if not console.is_terminal:
            console = Console(width=110)
    console.print(summary_table(data["runs"] + data["extra_runs"], vo))
    console.print(f"wrote {outdir / 'report.md'} and {outdir / 'results.json'}")


def _sweep_row(
    method: str, oo: bool, s: float, f_ext: tuple[float, ...], r: SimulationResult
) -> dict[str, Any]:
    ratio = None
    if r.prediction is not None and r.object_displacement is not None:
        lin = float(np.linalg.norm(r.prediction.object[:2]))
        ratio = float(np.linalg.norm(r.object_displacement[:2])) / lin if lin > 0 else None
    return {
        "label": f"{method}, {control_name(oo)}",
        "method": method,
        "object_only": oo,
        "scale": s,
        "load": s * float(np.linalg.norm(f_ext[:2])),
        "ratio": ratio,
        "relative_error": r.relative_error(),
        "steady": r.steady,
        "diverged": r.diverged,
        "object_displacement": None
        if r.object_displacement is None
        else [float(x) for x in r.object_displacement],
        "virtual_object_displacements": None
        if r.virtual_object_displacements is None
        else {k: [float(x) for x in v] for k, v in r.virtual_object_displacements.items()},
        "linear_prediction": None
        if r.prediction is None
        else [float(x) for x in r.prediction.object],
    }


def _small_load_claims(rows: list[dict[str, Any]], method: str, vo: str) -> dict[str, Any] | None:
    """Claims (a)–(b) from the sweep's smallest load (the linear regime), if it was run."""
    scale = SWEEP_SCALES[0]
    pick = {
        r["object_only"]: r
        for r in rows
        if r["method"] == method and r["scale"] == scale and not r["diverged"]
    }
    if set(pick) != {False, True}:
        return None
    mp, oo = pick[False], pick[True]
    out = judge_claims(
        (np.array(mp["object_displacement"]), np.array(oo["object_displacement"])),
        (
            np.array(mp["virtual_object_displacements"][vo]),
            np.array(oo["virtual_object_displacements"][vo]),
        ),
        None,
    )
    out["load_scale"] = scale
    return out
