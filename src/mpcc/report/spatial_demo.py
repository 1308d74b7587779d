"""The spatial demo's plots, summary table and ``report.md`` (``mpcc demo baxter-wall``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from rich import box
from rich.table import Table

from mpcc.models.virtual_object import virtual_object_frame
from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.result import SimulationResult
from mpcc.simulation.spatial.wall import parse_walls
from mpcc.solve import prepare
from mpcc.viz.scene3d import Posture, crossing_shift, plot_scene
from mpcc.viz.spatial_histories import Run, plot_arm_clearances, plot_spatial_displacements

COLORS = {
    "paper": "tab:red",
    "exact": "tab:blue",
    "load-aware": "tab:green",
    "diagonal": "tab:purple",
}
DRIFT = 0.05
"""A run whose box or wrist moves more than this (m) is drawn without setting axis limits."""


def _mm(x: float | None) -> str:
    return "–" if x is None else f"{1e3 * x:.3g}"


def _name(run: dict[str, Any]) -> str:
    return f"{run['method']}, {'object only' if run['object_only'] else 'MPCC'}"


def summary_table(data: dict[str, Any], vos: list[str], arms: list[str]) -> Table:
    """One row per run: box translation, each virtual object's motion across its axis,
    clearances (mm)."""
    t = Table(
        title="Spatial demo at the end of each run (mm; box: its frame = world axes; "
        + ("virtual objects: across their axis = √(dx²+dy²) in their frame; " if vos else "")
        + "clearance: smallest over the run)",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        show_edge=False,
        pad_edge=False,
    )
    cols = ["run", "box dx", "box dy", "box dz"]
    cols += [f"{vo} across" for vo in vos]
    cols += [f"clear {a}" for a in arms] + ["state"]
    for c in cols:
        t.add_column(c, justify="left" if c in ("run", "state") else "right", no_wrap=c == "run")
    target = data["box_target_C_star_F"]
    t.add_row("C*·F (target)", *[_mm(x) for x in target[:3]], *([""] * (len(cols) - 4)))
    for run in data["runs"]:
        m = data["measures"][_name(run)]
        row = [_name(run)]
        tr = m.get("box_translation_m")
        row += ["–"] * 3 if tr is None else [_mm(x) for x in tr]
        row += [_mm((m.get("virtual_objects") or {}).get(vo, {}).get("across_m")) for vo in vos]
        row += [_mm((m.get("clearance_min_m") or {}).get(a)) for a in arms]
        row.append("DIVERGED" if run["diverged"] else ("steady" if run["steady"] else "moving"))
        t.add_row(*row)
    return t


def _runs(results: dict[tuple[str, bool], SimulationResult], vos: list[str]) -> list[Run]:
    out = []
    for k, ((method, oo), r) in enumerate(results.items()):
        if r.diverged:
            continue
        reach = float(np.abs(r.history.array("object")[:, :3]).max())
        for vo in vos:
            reach = max(reach, float(np.abs(r.history.vo(vo)[:, :3]).max()))
        label = f"{method}, {'object only' if oo else 'MPCC'}"
        color = COLORS.get(method, f"C{k}")
        out.append(Run(label, r, color, oo, sets_limits=reach <= DRIFT))
    return out


def _magnification(displacement: float, shown: float = 0.03) -> float:
    """A 1-2-5 factor that shows ``displacement`` (m) as about ``shown`` (m)."""
    if displacement <= 0:
        return 1.0
    raw = shown / displacement
    exp = np.floor(np.log10(raw))
    for f in (5.0, 2.0, 1.0):
        if f * 10**exp <= raw:
            return float(f * 10**exp)
    return float(10**exp)


def write_spatial_report(
    outdir: Path,
    sc: SpatialScenario,
    results: dict[tuple[str, bool], SimulationResult],
    data: dict[str, Any],
    vos: list[str],
    arms: list[str],
) -> Path:
    """Write the three plots and ``report.md`` into ``outdir``; returns the report's path."""
    system, closure, _ = prepare(sc)
    walls, _ = parse_walls(list(sc.obstacles))
    runs = _runs(results, vos)
    load = data["load"]["object"]
    figs = {
        "displacements": plot_spatial_displacements(
            runs,
            vos,
            np.asarray(data["box_target_C_star_F"]),
            outdir / "displacements.png",
            f"{sc.name}: box and {', '.join(vos)} under gravity + {load} (N, N·m, world axes)",
        ),
    }
    if arms:  # arms that pass a wall's hole (a scenario without a wall has none)
        figs["clearance"] = plot_arm_clearances(
            runs, arms, outdir / "clearance.png", f"{sc.name}: clearance to the wall's holes"
        )
    best = next((m for m in ("load-aware", "exact") if (m, False) in results), None)
    if best is not None and (best, True) in results:
        pair = [
            r
            for r in (results[(best, False)], results[(best, True)])
            if not r.diverged and r.object_displacement is not None
        ]
        box_reach = max(
            (float(np.linalg.norm(np.asarray(r.object_displacement)[:3])) for r in pair),
            default=0.0,
        )
        q_end = [np.asarray(r.info["q0"]) + r.history.array("joints")[-1] for r in pair]
        wall_factors = {}
        for w in walls:
            for h in w.holes:
                i = next((k for k, a in enumerate(system.robot.arms) if a.name == h.arm), None)
                if i is not None:
                    shift = max(
                        (crossing_shift(system.robot, closure.q, q, w, i) for q in q_end),
                        default=0.0,
                    )
                    wall_factors[h.arm] = _magnification(shift, 0.3 * h.radius)
        postures = [
            Posture(
                np.asarray(r.info["q0"]) + np.asarray(r.history.array("joints")[-1]),
                np.asarray(r.object_displacement),
                f"{best}, {'object only' if r.object_only else 'MPCC'} (end)",
                "tab:green" if not r.object_only else "tab:orange",
                "-" if not r.object_only else "--",
            )
            for r in pair
            if r.object_displacement is not None
        ]
        shape = sc.object.shape or {}
        figs["scene"] = plot_scene(
            outdir / "scene.png",
            system.robot,
            closure.q,
            system.object_pose,
            postures,
            np.asarray(shape["box"]) if "box" in shape else None,
            walls,
            vo_frames={v.name: virtual_object_frame(v.name) for v in sc.virtual_objects},
            magnify=_magnification(box_reach, 0.05),
            magnify_wall=wall_factors,
            title=f"{sc.name}: {best} with MPCC and with object-only control at the end of the run",
        )
    report = outdir / "report.md"
    report.write_text(_markdown(sc, data, figs, vos, arms))
    return report


def _claim_line(c: dict[str, Any] | None, key: str) -> str:
    if not c or key not in c:
        return "–"
    x = c[key]
    if key == "a":
        word = "**holds**" if x["holds"] else "does not hold"
        return f"{word} (box translation {100 * x['box_relative_error']:.3g} % off C*·F)"
    parts = []
    for name, y in x.items():
        word = "**holds**" if y["holds"] else "does not hold"
        if key == "b":
            parts.append(
                f"{name}: {word} (across its axis {_mm(y['across_mpcc_m'])} mm with MPCC, "
                f"{_mm(y['across_object_only_m'])} mm object-only: ×{y['ratio']:.3g})"
            )
        else:
            parts.append(
                f"arm {name}: {word} (smallest clearance {_mm(y['min_clearance_mpcc_m'])} mm "
                f"with MPCC, {_mm(y['min_clearance_object_only_m'])} mm object-only)"
            )
    return "; ".join(parts)


def _markdown(
    sc: SpatialScenario,
    data: dict[str, Any],
    figs: dict[str, Path],
    vos: list[str],
    arms: list[str],
) -> str:
    load = data["load"]["object"]
    lines = [
        f"# `mpcc demo {sc.name}`: multi-point compliance in 3-D (the paper's Fig. 1)",
        "",
        sc.description.strip(),
        "",
        f"* Gravity {data['gravity']} m/s², compensated by the servo: the arms' weight g(θ) at "
        "the current posture, the box's weight by a constant feed-forward at t = 0 "
        "(`mpcc.models.gravity`). The box's weight remains a load of the closed chain: its "
        "geometric stiffness changes the compliance the chain shows.",
        f"* Load on the box (step at t = 0): {load} (N, N·m, world axes at its centre). "
        f"C*·F for the box: {[round(1e3 * x, 4) for x in data['box_target_C_star_F'][:3]]} mm.",
        f"* Each run: {data['duration']:g} s simulated in MuJoCo (model built from the same "
        "reduced Pinocchio model; grasps per contact type; the wall is geometry, its clearance "
        "is measured, not enforced).",
        "",
        "## Claims",
        "",
        "| method | (a) box follows C* | (b) wrist stiff across its hole | (c) clearance kept |",
        "| --- | --- | --- | --- |",
    ]
    for m in data["methods"]:
        c = data["claims"].get(m)
        lines.append(
            f"| {m} | {_claim_line(c, 'a')} | {_claim_line(c, 'b')} | {_claim_line(c, 'c')} |"
        )
    lines += [
        "",
        "(a) holds within 10 % of C*·F; (b) when MPCC moves the virtual object across its "
        "own z axis (the link's direction, so across the hole) at most half as far as "
        "object-only control; (c) when the arm's smallest clearance to its hole's rim with "
        "MPCC is positive and at least the object-only one.",
        "",
        "## Runs",
        "",
        "| run | box dx, dy, dz (mm) | "
        + "".join(f"{vo} across / along / tilt (mm, mm, mrad) | " for vo in vos)
        + " | ".join(f"min clearance {a} (mm)" for a in arms)
        + " | state | dt (s) | real-time factor |",
        "| --- | --- | " + "--- | " * (len(vos) + len(arms)) + "--- | --- | --- |",
    ]
    for run in data["runs"]:
        name = _name(run)
        m = data["measures"][name]
        tr = m.get("box_translation_m")
        cells = [name, "–" if tr is None else ", ".join(_mm(x) for x in tr)]
        for vo in vos:
            v = (m.get("virtual_objects") or {}).get(vo)
            cells.append(
                "–"
                if v is None
                else f"{_mm(v['across_m'])} / {_mm(v['along_m'])} / {1e3 * v['tilt_rad']:.3g}"
            )
        cells += [_mm((m.get("clearance_min_m") or {}).get(a)) for a in arms]
        state = "diverged" if run["diverged"] else ("steady" if run["steady"] else "moving")
        rt = run.get("real_time_factor")
        cells += [state, f"{run['timestep']:.3g}", "–" if rt is None else f"{rt:.3g}"]
        lines.append("| " + " | ".join(cells) + " |")
    for name, why in data.get("failures", {}).items():
        lines.append(f"\n* {name} could not run: {why}")
    lines += ["", "## Plots", ""]
    captions = {
        "scene": "Top, side and wall views; the end postures of the best method with and "
        "without the virtual objects, displacements magnified (factor in the titles).",
        "displacements": "Box translation against C*·F (dotted); each virtual object's motion "
        "across and along its axis and its tilt. Runs that drift far (free modes) do not set "
        "the axes.",
        "clearance": "Each arm's clearance to the rim of its hole, as its change from t = 0.",
    }
    for key, path in figs.items():
        lines += [f"![{key}]({path.name})", "", captions[key], ""]
    lines += ["## Why", "", *_why(data)]
    return "\n".join(lines) + "\n"


def _why(data: dict[str, Any]) -> list[str]:
    out = []
    runs = {_name(r): r for r in data["runs"]}
    paper = runs.get("paper, MPCC")
    if paper is not None and paper.get("free_modes"):
        out.append(
            f"* `paper`: its K_j leaves {paper['free_modes']} free mode(s) of the closed chain "
            "(zero joint stiffness along motions the grasp allows, methods.md §1), so nothing "
            "holds the posture against the load: the arms drift, the compliance is unbounded "
            "and there is no linear prediction."
        )
    exact = data["claims"].get("exact", {}).get("a")
    aware = data["claims"].get("load-aware", {}).get("a")
    if exact and aware and data.get("exact_realises_C_star"):
        out.append(
            f"* `exact` realises C* in the unloaded chain (C_true = C*), but the box's weight "
            f"and the push add geometric stiffness: its box translation is "
            f"{100 * exact['box_relative_error']:.3g} % off C*·F. `load-aware` designs K_j so "
            f"that the *tangent* compliance at the loaded equilibrium is C*: "
            f"{100 * aware['box_relative_error']:.3g} % off (the rest is the difference "
            "between the tangent and the secant over the load step)."
        )
    clear0 = [
        c for m in data["measures"].values() for c in (m.get("clearance_t0_m") or {}).values()
    ]
    ok = [r for r in data["runs"] if r.get("free_modes") == 0 and not r["diverged"]]
    across = [
        v["across_m"]
        for r in ok
        for v in (data["measures"][_name(r)].get("virtual_objects") or {}).values()
    ]
    scale = ""
    if across and clear0:
        scale = (
            f" At this load the motions are small (at most {_mm(max(across))} mm across a hole for "
            f"the methods without free modes, against {_mm(min(clear0))} mm of clearance): "
            "the gain is in the ratio, which carries over while the response is linear."
        )
    out.append(
        "* Object-only control sets the box's compliance only: how the links move under the "
        "box's load is then whatever the rest of K_j (the posture stiffness of the "
        "self-motions) makes it. MPCC adds each virtual object's compliance (stiff across the "
        "hole and in tilt, soft along the forearm) as a controlled point, which is why its "
        "motion across the hole drops by the ratio in claim (b)." + scale
    )
    carried = set(data.get("virtual_objects", {}).values())
    bare = [a for a in data.get("clearance_arms", []) if a not in carried]
    if bare:
        out.append(
            f"* Arm(s) {', '.join(bare)} carry no virtual object, so their clearance changes "
            "the same with and without MPCC."
        )
    if len(carried) > 1 or len(data.get("virtual_objects", {})) > 1:
        out.append(
            "* With more controlled coordinates than the closed chain has free motions "
            "(docs/scenarios.md, the counting argument) no K_j realises C*: `exact` solves a "
            "weighted least-squares problem (the `weights` key sets which block gives way) "
            "and `solve` lists the blocks it misses."
        )
    return out
