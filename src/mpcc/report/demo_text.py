"""The prose sections of the demo's ``report.md``, written from the measured numbers."""

from __future__ import annotations

from typing import Any

import numpy as np

from mpcc.report.template import lines as template_lines
from mpcc.report.template import phrase
from mpcc.scenario.schema import Scenario
from mpcc.simulation.claims import MUCH_LESS, ROTATION_FLOOR, SAME
from mpcc.simulation.result import SimulationResult

_FILE = "planar_demo.md"


def _g(x: Any) -> str:
    return "–" if x is None else f"{x:.3g}"


def _verdict(x: Any) -> str:
    return {True: "**holds**", False: "**does not hold**", None: "undetermined"}[x]


def setup_section(
    sc: Scenario, data: dict[str, Any], results: dict[tuple[str, bool], SimulationResult]
) -> list[str]:
    """The experiment's set-up: scenario, load, methods, servo, simulation settings."""
    r0 = next(iter(results.values()))
    vo = sc.virtual_objects[0] if sc.virtual_objects else None
    extras = data.get("extra_methods")
    return [
        *template_lines(
            _FILE,
            "setup",
            scenario=sc.name,
            vo=vo.name if vo else "-",
            link=vo.link if vo else "-",
            arm=vo.arm if vo else "-",
            load=data["load"]["object"],
            methods=", ".join(f"`{m}`" for m in data["methods"]),
            extras=phrase(_FILE, "setup_extras", extras=", ".join(f"`{m}`" for m in extras))
            if extras
            else "",
            ratio=r0.info.get("damping_ratio"),
            duration=f"{data['duration']:g}",
            timesteps=", ".join(
                f"{m} {'object only' if oo else 'MPCC'}: {r.timestep:.3g} s"
                for (m, oo), r in results.items()
            ),
        ),
        "",
    ]


_CLAIMS = ("a_object_same", "b_vo_moves_less", "c_link_clear")


def _cell(block: dict[str, Any] | None, key: str, why: str) -> str:
    if block is None or key not in block:
        return f"– ({why})"
    b = block[key]
    if key == "a_object_same":
        return (
            f"{_verdict(b['holds'])}: MPCC {_vec(b['mpcc'])}, object only "
            f"{_vec(b['object_only'])}; translation differs by "
            f"{100 * b['translation_relative_difference']:.3g} %, rotation by "
            f"{_g(b['rotation_difference_rad'])} rad"
        )
    if key == "b_vo_moves_less":
        return (
            f"{_verdict(b['holds'])}: dy_vo {_g(b['mpcc'][1])} vs "
            f"{_g(b['object_only'][1])} m (ratio {_g(b['dy_ratio'])}), dphi_vo "
            f"{_g(b['mpcc'][2])} vs {_g(b['object_only'][2])} rad (ratio {_g(b['dphi_ratio'])})"
        )
    return (
        f"{_verdict(b['holds'])}: min clearance {_g(b['mpcc_min_clearance_m'])} m with MPCC, "
        f"{_g(b['object_only_min_clearance_m'])} m without"
    )


def claims_section(data: dict[str, Any], vo: str | None, link: str | None) -> list[str]:
    lines = [
        *template_lines(
            _FILE,
            "claims",
            same=f"{SAME:.0%}",
            floor=f"{ROTATION_FLOOR:g}",
            much_less=f"{MUCH_LESS:g}",
            link=link,
        ),
        "",
    ]
    for m, c in data["claims"].items():
        sim, lin, small = c["simulated"], c["linear_model"], c.get("simulated_small_load")
        scale = None if small is None else small.get("load_scale")
        lines += [
            f"### Method `{m}`",
            "",
            "| claim | simulated | simulated, small load"
            + (f" ({100 * scale:g} % of f_ext)" if scale else "")
            + " | linear model |",
            "|---|---|---|---|",
        ]
        if "undetermined" in sim:
            lines += [f"| all | undetermined: {sim['undetermined']} | – | – |", ""]
            continue
        labels = (
            "(a) object displacement almost the same",
            f"(b) {vo} moves much less in y_vo, phi_vo with MPCC",
            f"(c) {link} keeps clear with MPCC, not without",
        )
        for key, label in zip(_CLAIMS, labels, strict=True):
            lines.append(
                f"| {label} | {_cell(sim, key, 'no clearance')} | "
                f"{_cell(small, key, 'not run' if small is None else 'needs the full load')} | "
                f"{_cell(lin, key, 'no linear prediction: C_true is unbounded')} |"
            )
        st = sim.get("steady", {})
        lines += [
            "",
            f"Steady at the end: MPCC {st.get('mpcc')}, object only {st.get('object_only')}.",
            "",
        ]
    return lines


def _holds(block: dict[str, Any] | None) -> list[str]:
    if not block:
        return []
    return [k[0] for k in _CLAIMS if k in block and block[k]["holds"]]


def _which(held: list[str], of: str) -> str:
    """'all of (a)–(c) hold', 'only (b) holds', 'none of (a)–(b) holds', '(a) and (b) hold'."""
    span = f"({of[0]})–({of[-1]})"
    if not held:
        return f"none of {span} holds"
    if len(held) == len(of):
        return f"all of {span} hold"
    if len(held) == 1:
        return f"only ({held[0]}) holds"
    return ", ".join(f"({h})" for h in held[:-1]) + f" and ({held[-1]}) hold"


def _finding(m: str, c: dict[str, Any], data: dict[str, Any], full: float) -> str:
    """One method's headline: which claims hold where, and its limit loads."""
    sim, lin, small = c["simulated"], c["linear_model"], c.get("simulated_small_load")
    held = _holds(sim) if "undetermined" not in sim else []
    limits = {k: v for k, v in data["limit_loads_N"].items() if k.startswith(f"{m},")}
    lim_text = ", ".join(
        f"{k.split(', ')[1]} {'> ' + _g(full) if v is None else _g(v)} N" for k, v in limits.items()
    )
    if lin is not None:
        small_text = (
            ""
            if small is None
            else phrase(_FILE, "finding_small", held=_which(_holds(small), "ab"))
        )
        linear = phrase(_FILE, "finding_linear", held=_which(_holds(lin), "abc"), small=small_text)
    else:
        linear = phrase(_FILE, "finding_singular")
    return phrase(
        _FILE,
        "finding",
        method=m,
        full=f"{full:.3g}",
        held=_which(held, "abc"),
        limits=phrase(_FILE, "finding_limits", limits=lim_text)
        if lim_text
        else phrase(_FILE, "finding_no_limits"),
        linear=linear,
    )


def _clearance_finding(data: dict[str, Any]) -> list[str]:
    """The smallest clearances over all runs, and which runs keep clear."""
    runs = data["runs"] + data.get("extra_runs", [])
    clear = [r["min_clearance"] for r in runs if r["min_clearance"] is not None]
    if not clear:
        return []
    kept = [
        f"{r.get('variant', r['method'])} {'object only' if r['object_only'] else 'MPCC'} "
        f"({r['min_clearance']:.3g} m)"
        for r in runs
        if r["min_clearance"] is not None and r["min_clearance"] > 0
    ]
    which = (
        phrase(_FILE, "finding_some_clear", runs=", ".join(kept))
        if kept
        else phrase(_FILE, "finding_none_clear")
    )
    return [
        phrase(
            _FILE,
            "finding_clearance",
            low=f"{min(clear):.3g}",
            high=f"{max(clear):.3g}",
            which=which,
        )
    ]


def findings_section(data: dict[str, Any]) -> list[str]:
    """The headline, written from the numbers."""
    full = float(np.linalg.norm(data["load"]["object"][:2]))
    lines = ["## Findings", ""]
    lines += [_finding(m, c, data, full) for m, c in data["claims"].items()]
    lines += _clearance_finding(data)
    best = data["methods"][-1]
    c = data["claims"].get(best, {})
    sim_held = _holds(c.get("simulated")) if "undetermined" not in c.get("simulated", {}) else []
    if len(_holds(c.get("linear_model"))) == 3 and len(_holds(c.get("simulated_small_load"))) == 2:
        tail = phrase(_FILE, "finding_summary_fails") if len(sim_held) < 3 else "."
        lines.append(phrase(_FILE, "finding_summary", best=best, tail=tail))
    lines.append("")
    return lines


def _vec(v: Any) -> str:
    return "–" if v is None else "[" + ", ".join(f"{x:.3g}" for x in v) + "]"


def _limits_part(data: dict[str, Any], full: float) -> list[str]:
    """The limit loads of the fixed stiffnesses against the paper's load."""
    rows = []
    for label, lim in data["limit_loads_N"].items():
        frac = "stable up to the full load" if lim is None else f"{lim / full:.3g}"
        rows.append(f"| {label} | {_g(lim) if lim is not None else '> ' + _g(full)} | {frac} |")
    return (
        template_lines(_FILE, "why_limits")
        + rows
        + [""]
        + template_lines(_FILE, "why_above_limit", full=f"{full:.3g}")
        + [""]
    )


def _sweep_part(data: dict[str, Any], figs: dict[str, str]) -> list[str]:
    """The load sweep: simulated against linear response as the load grows."""
    if not data["load_sweep"]:
        return []
    rows = []
    for s in data["load_sweep"]:
        err = s["relative_error"] or {}
        errs = ", ".join(f"{k} {100 * v:.3g} %" for k, v in err.items()) or "–"
        rows.append(
            f"| {s['label']} | {s['load']:.3g} | {_g(s['ratio'])} | {errs} | {s['steady']} |"
        )
    return template_lines(_FILE, "why_sweep", figure=figs.get("sweep", "")) + rows + [""]


def _extras_part(data: dict[str, Any]) -> list[str]:
    """How the extra runs (load-aware, recompute) keep the chain near θ(0)."""
    extras = data.get("extra_methods") or []
    if not extras:
        return []
    lines = [*template_lines(_FILE, "why_extras"), ""]
    for m in extras:
        c = data["claims"].get(m, {}).get("simulated", {})
        if "undetermined" in c or "b_vo_moves_less" not in c:
            continue
        b, a_ = c["b_vo_moves_less"], c["a_object_same"]
        cl = c.get("c_link_clear", {})
        how = "extra_recompute" if m.endswith("+recompute") else "extra_load_aware"
        lines.append(
            phrase(
                _FILE,
                "extra_run",
                run=m,
                how=phrase(_FILE, how),
                translation=f"{100 * a_['translation_relative_difference']:.3g}",
                rotation=_g(a_["rotation_difference_rad"]),
                dy=_g(b["dy_ratio"]),
                dphi=_g(b["dphi_ratio"]),
                mpcc=_g(cl.get("mpcc_min_clearance_m")),
                other=_g(cl.get("object_only_min_clearance_m")),
            )
        )
    return [*lines, ""]


def _control(oo: bool) -> str:
    return "object only" if oo else "MPCC"


def _paper_part(results: dict[tuple[str, bool], SimulationResult]) -> list[str]:
    """Why the ``paper`` stiffness has no linear prediction."""
    lines = [*template_lines(_FILE, "why_paper"), ""]
    for (m, oo), r in results.items():
        if m == "paper":
            end = phrase(_FILE, "paper_rest" if r.steady else "paper_moving")
            lines.append(
                phrase(_FILE, "paper_run", control=_control(oo), free=r.info["free_modes"], end=end)
            )
    return lines


def _check_part(results: dict[tuple[str, bool], SimulationResult]) -> list[str]:
    """The simulation's own accuracy: constraint softness, timing, divergence."""
    lines = ["", *template_lines(_FILE, "why_check")]
    for (m, oo), r in results.items():
        soft = r.info["constraint_softness"]
        end = (
            phrase(_FILE, "check_diverged", failure=str(r.failure))
            if r.diverged
            else phrase(_FILE, "check_ok")
        )
        lines.append(
            phrase(
                _FILE,
                "check_run",
                run=m,
                control=_control(oo),
                violation=f"{soft['max_violation_m']:.3g}",
                force=f"{soft['max_force']:.3g}",
                softness=_g(soft["compliance"]),
                duration=f"{r.duration:.3g}",
                wall=f"{r.info['wall_time']:.3g}",
                factor=_g(r.info["real_time_factor"]),
                end=end,
            )
        )
    return [*lines, ""]


def explanation_section(
    data: dict[str, Any],
    results: dict[tuple[str, bool], SimulationResult],
    figs: dict[str, str],
) -> list[str]:
    """Why the numbers are what they are: limit loads, the load sweep, the extra runs,
    the singular ``paper`` stiffness, and the simulation's accuracy."""
    full = float(np.linalg.norm(data["load"]["object"][:2]))
    return (
        _limits_part(data, full)
        + _sweep_part(data, figs)
        + _extras_part(data)
        + _paper_part(results)
        + _check_part(results)
    )
