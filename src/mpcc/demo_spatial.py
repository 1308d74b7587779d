"""``mpcc demo baxter-wall``: the seed's Fig. 1 in 3-D, simulated and measured.

Baxter holds a 2 kg box beyond a wall, both forearms through holes in it; gravity is on
and compensated by the servo (:mod:`mpcc.models.gravity`). The box takes the scenario's
declared load, or :data:`PUSH` when it declares none (an insertion push with a lateral
disturbance). Each method runs with multi-point compliance control (MPCC: the box and the
virtual object on the left wrist) and with object-only control, and the demo measures
what Fig. 1 motivates:

(a) the box moves as C* asks: its displacement against C*·F;
(b) the wrist stays stiff towards the wall: its motion across its own axis (the hole's
    plane) with MPCC against object-only control;
(c) the left arm keeps its clearance to the rim of its hole.

It writes ``results.json``, ``report.md`` and three plots (:mod:`mpcc.report.spatial_demo`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

from mpcc.errors import MpccError, ScenarioError
from mpcc.methods import METHODS
from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.result import SimulationResult
from mpcc.simulation.spatial.run import simulate_spatial
from mpcc.solve import desired_compliance, prepare
from mpcc.types import Vector

SCENARIO = "baxter-wall"
PUSH = (2.0, 5.0, -5.0, 0.0, 0.0, 0.0)
"""The demo's load on the box when the scenario declares none: [fx, fy, fz, mx, my, mz]
(N, N·m), world axes at its centre: 2 N along the insertion (x), 5 N towards the left
hand (+y: the frictionless fingertip stays pressed) and 5 N down, on top of its weight."""
METHOD_ORDER = ("paper", "exact", "load-aware")
BOX_TOLERANCE = 0.10
"""Claim (a) holds when the box's translation is within this fraction of C*·F."""
WRIST_RATIO = 0.5
"""Claim (b) holds when MPCC moves the wrist across its axis at most this fraction of
what object-only control does."""


def with_load(sc: SpatialScenario, push: Vector | tuple[float, ...]) -> SpatialScenario:
    """The scenario with ``push`` as its declared load on the object (when it has none)."""
    if sc.declared_load.object is not None and any(sc.declared_load.object):
        return sc
    data = sc.model_dump()
    data["load"] = {**(data.get("load") or {}), "object": [float(x) for x in push]}
    return SpatialScenario.model_validate(data)


def control_name(object_only: bool) -> str:
    return "object only" if object_only else "MPCC"


def box_target(sc: SpatialScenario) -> Vector:
    """C*·F for the box ``(6,)`` (m, rad), F the declared load in the box's frame."""
    from mpcc.analysis.prediction import wrench_to_body

    system, _, mats = prepare(sc)
    C_star = desired_compliance(sc, mats.points)
    F = wrench_to_body(np.asarray(sc.declared_load.object), np.asarray(system.object_pose.rotation))
    k = mats.points.index("object")
    block = C_star[6 * k : 6 * k + 6, 6 * k : 6 * k + 6]
    return np.asarray(block @ F, dtype=float)


def run_measures(r: SimulationResult, vo: str | None, arms: list[str]) -> dict[str, Any]:
    """What the claims look at in one run (m, rad; None where the run has no value)."""
    out: dict[str, Any] = {"diverged": r.diverged, "steady": r.steady}
    if r.diverged or r.object_displacement is None:
        return out
    d = np.asarray(r.object_displacement)
    out["box_translation_m"] = [float(x) for x in d[:3]]
    out["box_rotation_rad"] = [float(x) for x in d[3:]]
    if vo and r.virtual_object_displacements:
        v = np.asarray(r.virtual_object_displacements[vo])
        out["wrist_across_m"] = float(np.hypot(v[0], v[1]))
        out["wrist_along_m"] = float(v[2])
        out["wrist_tilt_rad"] = float(np.hypot(v[3], v[4]))
        series = r.history.vo(vo)
        out["wrist_across_max_m"] = float(np.hypot(series[:, 0], series[:, 1]).max())
    clear = r.history.array("clearance")
    if clear.size:
        out["clearance_t0_m"] = dict(zip(arms, (float(x) for x in clear[0]), strict=True))
        out["clearance_min_m"] = dict(zip(arms, (float(x) for x in clear.min(axis=0)), strict=True))
    return out


def judge(
    measures: dict[str, dict[bool, dict[str, Any]]], target: Vector, vo: str | None, arm: str
) -> dict[str, dict[str, Any]]:
    """Claims (a)–(c) per method from the MPCC and object-only runs' measures."""
    out: dict[str, dict[str, Any]] = {}
    t = np.asarray(target[:3])
    for method, pair in measures.items():
        mp, oo = pair.get(False, {}), pair.get(True, {})
        c: dict[str, Any] = {}
        if "box_translation_m" in mp:
            err = float(np.linalg.norm(np.asarray(mp["box_translation_m"]) - t) / np.linalg.norm(t))
            c["a"] = {"box_relative_error": err, "holds": err <= BOX_TOLERANCE}
        if vo and "wrist_across_m" in mp and "wrist_across_m" in oo:
            ratio = mp["wrist_across_m"] / max(oo["wrist_across_m"], 1e-300)
            c["b"] = {
                "wrist_across_mpcc_m": mp["wrist_across_m"],
                "wrist_across_object_only_m": oo["wrist_across_m"],
                "ratio": ratio,
                "holds": ratio <= WRIST_RATIO,
            }
        if "clearance_min_m" in mp and "clearance_min_m" in oo:
            a, b = mp["clearance_min_m"][arm], oo["clearance_min_m"][arm]
            c["c"] = {
                "arm": arm,
                "min_clearance_mpcc_m": a,
                "min_clearance_object_only_m": b,
                "holds": a >= b and a > 0,
            }
        out[method] = c
    return out


def run_spatial_demo(
    scenario: str | Path = SCENARIO,
    out: str | Path = "mpcc-demo-baxter",
    *,
    duration: float = 20.0,
    methods: list[str] | None = None,
    console: Console | None = None,
) -> dict[str, Any]:
    """Run the spatial experiment and write everything to ``out``; returns the JSON data.

    Args:
        scenario: A spatial scenario (name or path); default ``baxter-wall``.
        out: Output directory (created).
        duration: Simulated time of each run, s.
        methods: Methods to run (default: ``paper``, ``exact``, ``load-aware``).
        console: Where the summary goes (progress goes to standard error).

    Raises:
        ScenarioError: The scenario is not spatial.
    """
    from mpcc.report.spatial_demo import summary_table, write_spatial_report

    base = load_any_scenario(scenario)
    if not isinstance(base, SpatialScenario):
        raise ScenarioError(
            "the spatial demo needs a spatial scenario (kind: spatial)", field="kind"
        )
    sc = with_load(base, PUSH)
    methods = methods or [m for m in METHOD_ORDER if m in METHODS]
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    vo = sc.virtual_objects[0].name if sc.virtual_objects else None
    vo_arm = sc.virtual_objects[0].arm if sc.virtual_objects else sc.arms[0].name
    results: dict[tuple[str, bool], SimulationResult] = {}
    failures: dict[str, str] = {}
    err = Console(stderr=True)
    with Progress(
        TextColumn("{task.description:<30}"),
        BarColumn(),
        TextColumn("{task.percentage:>5.1f} %"),
        TimeElapsedColumn(),
        console=err,
    ) as prog:
        for method in methods:
            for oo in (False, True):
                task = prog.add_task(f"{method}, {control_name(oo)}", total=1.0)

                def advance(f: float, task: TaskID = task) -> None:
                    prog.update(task, completed=f)

                try:
                    results[(method, oo)] = simulate_spatial(
                        sc,
                        method,
                        object_only=oo,
                        settings={"duration": duration, "stop_when_steady": False},
                        progress=advance,
                    )
                except MpccError as exc:
                    failures[f"{method}, {control_name(oo)}"] = str(exc)
                prog.update(task, completed=1.0)
    any_run = next(iter(results.values()), None)
    arms = list(any_run.info.get("clearance_arms") or []) if any_run else []
    measures: dict[str, dict[bool, dict[str, Any]]] = {}
    for (method, oo), r in results.items():
        measures.setdefault(method, {})[oo] = run_measures(r, vo, arms)
    target = box_target(sc)
    claims = judge(measures, target, vo, vo_arm)
    data: dict[str, Any] = {
        "scenario": sc.name,
        "kind": "spatial",
        "load": {"object": [float(x) for x in sc.declared_load.object or PUSH]},
        "gravity": [float(x) for x in sc.gravity],
        "duration": duration,
        "methods": methods,
        "box_target_C_star_F": [float(x) for x in target],
        "runs": [
            {"method": m, "variant": m, **r.to_dict(), "object_only": oo}
            for (m, oo), r in results.items()
        ],
        "measures": {
            f"{m}, {control_name(oo)}": v for m, pair in measures.items() for oo, v in pair.items()
        },
        "claims": claims,
        "failures": failures,
        "units": {"displacement": "m, rad (each body's frame at t = 0)", "clearance": "m"},
    }
    (outdir / "results.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    write_spatial_report(outdir, sc, results, data, vo, arms)
    if console is None:
        console = Console()
        if not console.is_terminal:
            console = Console(width=120)
    console.print(summary_table(data, vo, arms))
    console.print(f"wrote {outdir / 'report.md'} and {outdir / 'results.json'}")
    return data
