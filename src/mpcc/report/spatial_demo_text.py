"""The spatial demo's ``report.md`` text: claims, runs, plots and why, from the numbers
(the prose lives in ``report/templates/spatial_demo.md``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mpcc.report.template import lines as template_lines
from mpcc.report.template import phrase
from mpcc.scenario.spatial import SpatialScenario

_FILE = "spatial_demo.md"


def _mm(x: float | None) -> str:
    return "–" if x is None else f"{1e3 * x:.3g}"


def _name(run: dict[str, Any]) -> str:
    return f"{run['method']}, {'object only' if run['object_only'] else 'MPCC'}"


def _word(holds: bool) -> str:
    return "**holds**" if holds else "does not hold"


def _claim_line(c: dict[str, Any] | None, key: str) -> str:
    if not c or key not in c:
        return "–"
    x = c[key]
    if key == "a":
        return phrase(
            _FILE, "claim_a", word=_word(x["holds"]), error=f"{100 * x['box_relative_error']:.3g}"
        )
    parts = []
    for name, y in x.items():
        if key == "b":
            values = (y["across_mpcc_m"], y["across_object_only_m"])
            extra = {"ratio": f"{y['ratio']:.3g}"}
        else:
            values = (y["min_clearance_mpcc_m"], y["min_clearance_object_only_m"])
            extra = {}
        parts.append(
            phrase(
                _FILE,
                f"claim_{key}",
                name=name,
                word=_word(y["holds"]),
                mpcc=_mm(values[0]),
                other=_mm(values[1]),
                **extra,
            )
        )
    return "; ".join(parts)


def _intro(sc: SpatialScenario, data: dict[str, Any]) -> list[str]:
    return [
        f"# `mpcc demo {sc.name}`: multi-point compliance in 3-D (the paper's Fig. 1)",
        "",
        sc.description.strip(),
        "",
        *template_lines(
            _FILE,
            "intro",
            gravity=data["gravity"],
            load=data["load"]["object"],
            target=[round(1e3 * x, 4) for x in data["box_target_C_star_F"][:3]],
            duration=f"{data['duration']:g}",
        ),
        "",
    ]


def _claims(data: dict[str, Any]) -> list[str]:
    lines = template_lines(_FILE, "claims_head")
    for m in data["methods"]:
        c = data["claims"].get(m)
        lines.append(
            f"| {m} | {_claim_line(c, 'a')} | {_claim_line(c, 'b')} | {_claim_line(c, 'c')} |"
        )
    return [*lines, "", *template_lines(_FILE, "claims_rule"), ""]


def _run_cells(run: dict[str, Any], m: dict[str, Any], vos: list[str], arms: list[str]) -> str:
    tr = m.get("box_translation_m")
    cells = [_name(run), "–" if tr is None else ", ".join(_mm(x) for x in tr)]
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
    return "| " + " | ".join(cells) + " |"


def _runs_table(data: dict[str, Any], vos: list[str], arms: list[str]) -> list[str]:
    lines = [
        "## Runs",
        "",
        "| run | box dx, dy, dz (mm) | "
        + "".join(f"{vo} across / along / tilt (mm, mm, mrad) | " for vo in vos)
        + " | ".join(f"min clearance {a} (mm)" for a in arms)
        + " | state | dt (s) | real-time factor |",
        "| --- | --- | " + "--- | " * (len(vos) + len(arms)) + "--- | --- | --- |",
    ]
    for run in data["runs"]:
        lines.append(_run_cells(run, data["measures"][_name(run)], vos, arms))
    for name, why in data.get("failures", {}).items():
        lines.append(f"\n* {name} could not run: {why}")
    return lines


def spatial_markdown(
    sc: SpatialScenario,
    data: dict[str, Any],
    figs: dict[str, Path],
    vos: list[str],
    arms: list[str],
) -> str:
    """``report.md`` of the spatial demo."""
    lines = _intro(sc, data) + _claims(data) + _runs_table(data, vos, arms)
    lines += ["", "## Plots", ""]
    for key, path in figs.items():
        lines += [f"![{key}]({path.name})", "", phrase(_FILE, f"caption_{key}"), ""]
    lines += ["## Why", "", *_why(data)]
    return "\n".join(lines) + "\n"


def _scale(data: dict[str, Any]) -> str:
    """How small the motions are against the clearance (empty without both)."""
    clear0 = [
        c for m in data["measures"].values() for c in (m.get("clearance_t0_m") or {}).values()
    ]
    ok = [r for r in data["runs"] if r.get("free_modes") == 0 and not r["diverged"]]
    across = [
        v["across_m"]
        for r in ok
        for v in (data["measures"][_name(r)].get("virtual_objects") or {}).values()
    ]
    if not (across and clear0):
        return ""
    return phrase(_FILE, "why_scale", across=_mm(max(across)), clearance=_mm(min(clear0)))


def _why(data: dict[str, Any]) -> list[str]:
    out = []
    runs = {_name(r): r for r in data["runs"]}
    paper = runs.get("paper, MPCC")
    if paper is not None and paper.get("free_modes"):
        out.append(phrase(_FILE, "why_paper", free=paper["free_modes"]))
    exact = data["claims"].get("exact", {}).get("a")
    aware = data["claims"].get("load-aware", {}).get("a")
    if exact and aware and data.get("exact_realises_C_star"):
        out.append(
            phrase(
                _FILE,
                "why_load_aware",
                exact=f"{100 * exact['box_relative_error']:.3g}",
                aware=f"{100 * aware['box_relative_error']:.3g}",
            )
        )
    out.append(phrase(_FILE, "why_mpcc", scale=_scale(data)))
    carried = set(data.get("virtual_objects", {}).values())
    bare = [a for a in data.get("clearance_arms", []) if a not in carried]
    if bare:
        out.append(phrase(_FILE, "why_bare", arms=", ".join(bare)))
    if len(carried) > 1 or len(data.get("virtual_objects", {})) > 1:
        out.append(phrase(_FILE, "why_counting"))
    return out
