"""The demo's plots and ``report.md`` (the paper's section 4, measured and explained)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mpcc.analysis.compliance import joint_compliance, model_compliance, true_compliance
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.models.task_space import rot2
from mpcc.report.template import lines as template_lines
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

_FILE = "planar_demo.md"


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


def _summary_table(results: dict[tuple[str, bool], SimulationResult], vo: str | None) -> list[str]:
    """Every run's end state in one table (the virtual object's column where there is one)."""
    head = "| method | control | object [dx, dy, dphi] (m, m, rad) |"
    sep = "|---|---|---|"
    if vo:
        head += f" {vo} [dx, dy, dphi]_vo (m, m, rad) |"
        sep += "---|"
    head += " min clearance (m) | steady | diverged | Δt (s) | real-time factor |"
    sep += "---|---|---|---|---|"
    lines = ["## Summary", "", head, sep]
    for (m, oo), r in results.items():
        row = f"| {m} | {'object only' if oo else 'MPCC'} | {_vec(r.object_displacement)} |"
        if vo:
            v = r.virtual_object_displacements
            row += f" {_vec(None if v is None else v[vo])} |"
        row += (
            f" {_fmt(r.min_clearance)} | {_fmt(r.steady)} | {_fmt(r.diverged)} |"
            f" {r.timestep:.3g} | {_fmt(r.info.get('real_time_factor'))} |"
        )
        lines.append(row)
    return [*lines, ""]


def _figures(data: dict[str, Any], figs: dict[str, str], vo: str | None) -> list[str]:
    """The figures of every method (postures, histories) and the clearance, with captions."""
    lines = ["## Figures", ""]
    for m in data["methods"] + data.get("extra_methods", []):
        lines += template_lines(_FILE, "figures_method", method=m, figure=figs[f"postures_{m}"])
        lines.append("")
        if vo:
            lines += template_lines(_FILE, "figures_vo", method=m, vo=vo, figure=figs[f"vo_{m}"])
            lines.append("")
        lines += template_lines(_FILE, "figures_object", method=m, figure=figs[f"object_{m}"])
        lines.append("")
    if "clearance" in figs:
        lines += [*template_lines(_FILE, "figures_clearance", figure=figs["clearance"]), ""]
    return lines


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
    lines += _summary_table(results, vo)
    lines += claims_section(data, vo, link)
    lines += _figures(data, figs, vo)
    lines += explanation_section(data, results, figs)
    return "\n".join(lines) + "\n"
