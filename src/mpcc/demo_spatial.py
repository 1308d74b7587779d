"""``mpcc demo baxter-wall``: the paper's Fig. 1 in 3-D, simulated and measured.

Baxter holds a 2 kg box beyond a wall, both forearms through holes in it; gravity is on
and compensated by the servo (:mod:`mpcc.models.gravity`). The box takes the scenario's
declared load, or :data:`PUSH` when it declares none (an insertion push with a lateral
disturbance). Each method runs with multi-point compliance control (MPCC: the box and the
virtual object on the left wrist) and with object-only control, and the demo measures
what Fig. 1 motivates:

(a) the box moves as C* asks: its displacement against C*·F;
(b) each virtual object (a wrist) stays stiff towards the wall: its motion across its own
    axis (the hole's plane) with MPCC against object-only control;
(c) each arm that carries one keeps its clearance to the rim of its hole.

It writes ``results.json``, ``report.md`` and three plots (:mod:`mpcc.report.spatial_demo`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import TaskID

from mpcc.analysis.prediction import wrench_to_body
from mpcc.demo import control_name, progress_bar
from mpcc.errors import MpccError, ScenarioError
from mpcc.methods import METHODS
from mpcc.models.urdf import object_placement
from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.result import SimulationResult
from mpcc.simulation.spatial.run import simulate_spatial
from mpcc.solve import desired_compliance, solve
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


def box_target(sc: SpatialScenario) -> Vector:
    """C*·F for the box ``(6,)`` (m, rad), F the declared load in the box's frame."""
    points = [v.name for v in sc.virtual_objects] + ["object"]
    C_star = desired_compliance(sc, points)
    R = np.asarray(object_placement(sc.object.pose).rotation)
    F = wrench_to_body(np.asarray(sc.declared_load.object), R)
    k = 6 * points.index("object")
    return np.asarray(C_star[k : k + 6, k : k + 6] @ F, dtype=float)


def run_measures(r: SimulationResult, vos: list[str], arms: list[str]) -> dict[str, Any]:
    """What the claims look at in one run (m, rad; keys missing where the run has no value).

    Per virtual object (``virtual_objects``): its motion across its own z axis (the link's
    direction) ``across_m`` = √(dx² + dy²), along it ``along_m`` = dz, its tilt ``tilt_rad``
    = √(rx² + ry²) at the end, and ``across_max_m`` over the run; per arm that passes a
    hole its clearance at t = 0 and its smallest over the run.
    """
    out: dict[str, Any] = {"diverged": r.diverged, "steady": r.steady}
    if r.diverged or r.object_displacement is None:
        return out
    d = np.asarray(r.object_displacement)
    out["box_translation_m"] = [float(x) for x in d[:3]]
    out["box_rotation_rad"] = [float(x) for x in d[3:]]
    if vos and r.virtual_object_displacements:
        out["virtual_objects"] = {}
        for vo in vos:
            v = np.asarray(r.virtual_object_displacements[vo])
            series = r.history.vo(vo)
            out["virtual_objects"][vo] = {
                "across_m": float(np.hypot(v[0], v[1])),
                "along_m": float(v[2]),
                "tilt_rad": float(np.hypot(v[3], v[4])),
                "across_max_m": float(np.hypot(series[:, 0], series[:, 1]).max()),
            }
    clear = r.history.array("clearance")
    if clear.size:
        out["clearance_t0_m"] = dict(zip(arms, (float(x) for x in clear[0]), strict=True))
        out["clearance_min_m"] = dict(zip(arms, (float(x) for x in clear.min(axis=0)), strict=True))
    return out


def judge(
    measures: dict[str, dict[bool, dict[str, Any]]], target: Vector, vo_arms: dict[str, str]
) -> dict[str, dict[str, Any]]:
    """Claims (a)–(c) per method from the MPCC and object-only runs' measures.

    Args:
        measures: Method → {object_only: :func:`run_measures`}.
        target: C*·F of the box ``(6,)``.
        vo_arms: Virtual object → the arm it is on: (b) is judged per virtual object,
            (c) per arm that carries one.
    """
    out: dict[str, dict[str, Any]] = {}
    t = np.asarray(target[:3])
    for method, pair in measures.items():
        mp, oo = pair.get(False, {}), pair.get(True, {})
        c: dict[str, Any] = {}
        if "box_translation_m" in mp:
            err = float(np.linalg.norm(np.asarray(mp["box_translation_m"]) - t) / np.linalg.norm(t))
            c["a"] = {"box_relative_error": err, "holds": err <= BOX_TOLERANCE}
        b = {}
        for vo in vo_arms:
            v_mp = (mp.get("virtual_objects") or {}).get(vo)
            v_oo = (oo.get("virtual_objects") or {}).get(vo)
            if v_mp is None or v_oo is None:
                continue
            ratio = v_mp["across_m"] / max(v_oo["across_m"], 1e-300)
            b[vo] = {
                "across_mpcc_m": v_mp["across_m"],
                "across_object_only_m": v_oo["across_m"],
                "ratio": ratio,
                "holds": ratio <= WRIST_RATIO,
            }
        if b:
            c["b"] = b
        cl = {}
        for arm in dict.fromkeys(vo_arms.values()):
            a_mp = (mp.get("clearance_min_m") or {}).get(arm)
            a_oo = (oo.get("clearance_min_m") or {}).get(arm)
            if a_mp is None or a_oo is None:
                continue
            cl[arm] = {
                "min_clearance_mpcc_m": a_mp,
                "min_clearance_object_only_m": a_oo,
                "holds": a_mp >= a_oo and a_mp > 0,
            }
        if cl:
            c["c"] = cl
        out[method] = c
    return out


def run_spatial_demo(
    scenario: SpatialScenario | str | Path = SCENARIO,
    out: str | Path = "mpcc-demo-baxter",
    *,
    duration: float = 20.0,
    methods: list[str] | None = None,
    console: Console | None = None,
) -> dict[str, Any]:
    """Run the spatial experiment and write everything to ``out``; returns the JSON data.

    Args:
        scenario: A spatial scenario (loaded, a name or a path); default ``baxter-wall``.
        out: Output directory (created).
        duration: Simulated time of each run, s.
        methods: Methods to run (default: ``paper``, ``exact``, ``load-aware``).
        console: Where the summary goes (progress goes to standard error).

    Raises:
        ScenarioError: The scenario is not spatial.
    """
    from mpcc.report.spatial_demo import write_spatial_report

    base = scenario if isinstance(scenario, SpatialScenario) else load_any_scenario(scenario)
    if not isinstance(base, SpatialScenario):
        raise ScenarioError(
            "the spatial demo needs a spatial scenario (kind: spatial)", field="kind"
        )
    sc = with_load(base, PUSH)
    methods = methods or [m for m in METHOD_ORDER if m in METHODS]
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    vos = [v.name for v in sc.virtual_objects]
    results, failures = _runs(sc, methods, duration)
    data = _results_data(sc, methods, duration, results)
    data["failures"] = failures
    data["units"] = {"displacement": "m, rad (each body's frame at t = 0)", "clearance": "m"}
    (outdir / "results.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    write_spatial_report(outdir, sc, results, data, vos, data["clearance_arms"])
    _print_summary(console, data, vos, outdir)
    return data


def _runs(
    sc: SpatialScenario, methods: list[str], duration: float
) -> tuple[dict[tuple[str, bool], SimulationResult], dict[str, str]]:
    """Every method with MPCC and with object-only control; a run that cannot start is
    listed in the failures with its error, not raised."""
    results: dict[tuple[str, bool], SimulationResult] = {}
    failures: dict[str, str] = {}
    with progress_bar(30) as prog:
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
    return results, failures


def _results_data(
    sc: SpatialScenario,
    methods: list[str],
    duration: float,
    results: dict[tuple[str, bool], SimulationResult],
) -> dict[str, Any]:
    """``results.json``'s data: the runs, their measures and the claims judged on them
    (failures and units are added after)."""
    vo_arms = {v.name: v.arm for v in sc.virtual_objects}
    any_run = next(iter(results.values()), None)
    arms = list(any_run.info.get("clearance_arms") or []) if any_run else []
    measures: dict[str, dict[bool, dict[str, Any]]] = {}
    for (method, oo), r in results.items():
        measures.setdefault(method, {})[oo] = run_measures(r, list(vo_arms), arms)
    target = box_target(sc)
    realisable = None
    if "exact" in methods:
        realisable = bool(solve(sc, "exact").synthesis.details.get("realisable", False))
    return {
        "scenario": sc.name,
        "kind": "spatial",
        "load": {"object": [float(x) for x in sc.declared_load.object or PUSH]},
        "gravity": [float(x) for x in sc.gravity],
        "virtual_objects": vo_arms,
        "clearance_arms": arms,
        "exact_realises_C_star": realisable,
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
        "claims": judge(measures, target, vo_arms),
    }


def _print_summary(
    console: Console | None, data: dict[str, Any], vos: list[str], outdir: Path
) -> None:
    from mpcc.report.spatial_demo import summary_table

    if console is None:
        console = Console()
        if not console.is_terminal:
            console = Console(width=120)
    console.print(summary_table(data, vos, data["clearance_arms"]))
    console.print(f"wrote {outdir / 'report.md'} and {outdir / 'results.json'}")
