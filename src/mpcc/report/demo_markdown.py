"""The demo's plots and ``report.md`` (the paper's section 4, measured and explained)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mpcc.analysis.compliance import joint_compliance, model_compliance, true_compliance
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.models.task_space import rot2
from mpcc.scenario.schema import Scenario
from mpcc.simulation.clearance import Disc
from mpcc.simulation.prediction import frame_angles
from mpcc.simulation.result import SimulationResult
from mpcc.solve import desired_compliance
from mpcc.types import Matrix, Vector
from mpcc.viz import (
    Ellipse,
    Scene,
    plot_clearance_histories,
    plot_displacement_histories,
    plot_load_sweep,
    plot_postures,
)

ELLIPSE_FORCE = 5.0
"""Ellipses show the translation under this force in every direction, N."""


def _realised(mats: ChainMatrices, K_j: Matrix) -> tuple[Matrix, str]:
    tc = true_compliance(mats, K_j)
    if tc.C is not None:
        return tc.C, "C_true"
    if tc.C_stiff is not None:
        return tc.C_stiff, "C_true (resisted modes)"
    return model_compliance(mats, joint_compliance(K_j)), "C_model (eq. 50; C_true unbounded)"


def _scene(
    sc: Scenario,
    system: DualArmSystem,
    mats: ChainMatrices,
    q0: Vector,
    r: SimulationResult,
    discs: list[Disc],
) -> Scene:
    angles = frame_angles(system, q0)
    C_star = desired_compliance(sc, mats.points)
    C_real, kind = _realised(mats, r.K_j)
    vo_points: dict[str, Vector] = {}
    ellipses = []
    for i, p in enumerate(mats.points):
        R = rot2(angles[p])
        if p == "object":
            center = np.array(sc.object.pose[:2])
        else:
            center = np.asarray(system.robot.placement(q0, f"vo/{p}").translation[:2])
            vo_points[p] = center
        blk = slice(3 * i, 3 * i + 2)
        ellipses.append(Ellipse(center, R @ C_star[blk, blk] @ R.T, f"C* {p}", "desired"))
        ellipses.append(Ellipse(center, R @ C_real[blk, blk] @ R.T, f"{kind} {p}", "realised"))
    shape = sc.object.shape or {}
    size = tuple(shape["box"]) if "box" in shape else None
    zoom = None
    if vo_points:
        c = next(iter(vo_points.values()))
        zoom = (float(c[0]), float(c[1]), 0.16)
    return Scene(
        discs,
        size,
        np.array(sc.object.pose),
        ellipses,
        ELLIPSE_FORCE,
        zoom,
        vo_points,
    )


def _fmt(x: Any, unit: str = "") -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float | int):
        return f"{x:.4g}{(' ' + unit) if unit else ''}"
    return str(x)


def _vec(v: Any) -> str:
    return "–" if v is None else "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


def write_report(
    outdir: Path,
    sc: Scenario,
    system: DualArmSystem,
    mats: ChainMatrices,
    q0: Vector,
    results: dict[tuple[str, bool], SimulationResult],
    data: dict[str, Any],
    discs: list[Disc],
) -> Path:
    """Write the plots and ``report.md`` into ``outdir``; returns the report's path."""
    methods: list[str] = data["methods"] + data.get("extra_methods", [])
    vo = sc.virtual_objects[0].name if sc.virtual_objects else None
    link = f"{sc.virtual_objects[0].arm}/link{sc.virtual_objects[0].link}" if vo else None
    figs: dict[str, str] = {}
    for m in methods:
        pair = [
            (f"{m}: {'object only' if oo else 'MPCC'}", results[(m, oo)]) for oo in (False, True)
        ]
        figs[f"postures_{m}"] = plot_postures(
            [(t, r, _scene(sc, system, mats, q0, r, discs)) for t, r in pair],
            outdir / f"postures_{m}.png",
            f"Initial and final postures, method {m}, f_ext = {data['load']['object']} (N, N, N·m)",
        ).name
        if vo:
            figs[f"vo_{m}"] = plot_displacement_histories(
                pair, vo, outdir / f"vo_history_{m}.png", f"Virtual object {vo}, method {m}: dX_vo"
            ).name
        figs[f"object_{m}"] = plot_displacement_histories(
            pair, "object", outdir / f"object_history_{m}.png", f"Object, method {m}: dX_o"
        ).name
    everything = [(f"{m}: {'object only' if oo else 'MPCC'}", r) for (m, oo), r in results.items()]
    any_run = next(iter(results.values()))
    names = list((any_run.info.get("link_clearances") or {}).keys())
    if link and discs and link in names:
        figs["clearance"] = plot_clearance_histories(
            everything,
            link,
            names,
            outdir / "clearance.png",
            f"Clearance of {link} (centre line) to the nearest obstacle",
        ).name
    if data["load_sweep"]:
        full = float(np.linalg.norm(data["load"]["object"][:2]))
        figs["sweep"] = plot_load_sweep(
            data["load_sweep"], data["limit_loads_N"], full, outdir / "load_sweep.png"
        ).name
    text = _markdown(sc, data, results, figs, vo, link)
    path = outdir / "report.md"
    path.write_text(text)
    return path


def _markdown(
    sc: Scenario,
    data: dict[str, Any],
    results: dict[tuple[str, bool], SimulationResult],
    figs: dict[str, str],
    vo: str | None,
    link: str | None,
) -> str:
    from mpcc.report.demo_text import (
        claims_section,
        explanation_section,
        findings_section,
        setup_section,
    )

    lines = ["# mpcc demo: the paper's collision-avoidance experiment (section 4), measured", ""]
    lines += findings_section(data)
    lines += setup_section(sc, data, results)
    lines += ["## Summary", ""]
    head = "| method | control | object [dx, dy, dphi] (m, m, rad) |"
    sep = "|---|---|---|"
    if vo:
        head += f" {vo} [dx, dy, dphi]_vo (m, m, rad) |"
        sep += "---|"
    head += " min clearance (m) | steady | diverged | Δt (s) | real-time factor |"
    sep += "---|---|---|---|---|"
    lines += [head, sep]
    for (m, oo), r in results.items():
        row = f"| {m} | {'object only' if oo else 'MPCC'} | {_vec(r.object_displacement)} |"
        if vo:
            v = (
                None
                if r.virtual_object_displacements is None
                else r.virtual_object_displacements[vo]
            )
            row += f" {_vec(v)} |"
        row += (
            f" {_fmt(r.min_clearance)} | {_fmt(r.steady)} | {_fmt(r.diverged)} |"
            f" {r.timestep:.3g} | {_fmt(r.info.get('real_time_factor'))} |"
        )
        lines.append(row)
    lines += [""]
    lines += claims_section(data, vo, link)
    lines += ["## Figures", ""]
    for m in data["methods"] + data.get("extra_methods", []):
        lines += [
            f"### Method `{m}`",
            "",
            f"![postures, {m}]({figs[f'postures_{m}']})",
            "",
            "*Like the paper's Fig. 6(a)/7(a): initial (grey, dashed) and final (blue) postures, "
            "the obstacles, and the compliance ellipses of the object and the virtual object at "
            "t = 0; below, a zoom on the obstacles with the posture of least clearance "
            "(orange).*",
            "",
        ]
        if vo:
            lines += [
                f"![virtual object history, {m}]({figs[f'vo_{m}']})",
                "",
                f"*Like the paper's Fig. 6(b)/7(b): dX_vo of {vo} in its frame at t = 0; dashed: "
                "the linear prediction C_true·F (absent when C_true is unbounded).*",
                "",
            ]
        lines += [
            f"![object history, {m}]({figs[f'object_{m}']})",
            "",
            "*The object's displacement, world axes; dashed: the linear prediction.*",
            "",
        ]
    if "clearance" in figs:
        lines += [
            "### Clearance",
            "",
            f"![clearance]({figs['clearance']})",
            "",
            "*Distance of the link's centre line to the nearest obstacle; below 0 it overlaps "
            "(the obstacles exert no force in the simulation).*",
            "",
        ]
    lines += explanation_section(data, results, figs)
    return "\n".join(lines) + "\n"
