"""The prose sections of the demo's ``report.md``, written from the measured numbers."""

from __future__ import annotations

from typing import Any

import numpy as np

from mpcc.scenario.schema import Scenario
from mpcc.simulation.claims import MUCH_LESS, ROTATION_FLOOR, SAME
from mpcc.simulation.result import SimulationResult


def _g(x: Any) -> str:
    return "–" if x is None else f"{x:.3g}"


def _verdict(x: Any) -> str:
    return {True: "**holds**", False: "**does not hold**", None: "undetermined"}[x]


def setup_section(
    sc: Scenario, data: dict[str, Any], results: dict[tuple[str, bool], SimulationResult]
) -> list[str]:
    r0 = next(iter(results.values()))
    dts = ", ".join(
        f"{m} {'object only' if oo else 'MPCC'}: {r.timestep:.3g} s"
        for (m, oo), r in results.items()
    )
    return [
        "## Setup",
        "",
        f"* Scenario `{sc.name}` (built in; geometry ours, see `docs/scenarios.md`): two 5-link "
        "planar arms hold a 5 kg box with point contacts with friction; the virtual object "
        f"`{sc.virtual_objects[0].name if sc.virtual_objects else '-'}` sits on link "
        f"{sc.virtual_objects[0].link if sc.virtual_objects else '-'} of "
        f"{sc.virtual_objects[0].arm if sc.virtual_objects else '-'}, between two obstacles.",
        f"* Load: f_ext = {data['load']['object']} (N, N, N·m), world axes, at the object's "
        "centre of mass, applied as a step at t = 0 (the paper's).",
        f"* Methods: {', '.join(f'`{m}`' for m in data['methods'])}"
        + (
            f" (and, reported as extra runs, {', '.join(f'`{m}`' for m in data['extra_methods'])}"
            "; `load-aware` realises C* as the tangent compliance at the loaded equilibrium, "
            "`+recompute` re-solves K_j at the current posture every 0.05 s while θ(0) stays "
            "the set point)"
            if data.get("extra_methods")
            else ""
        )
        + "; each with MPCC (C* for the virtual object and the object) and with object-only "
        "control (C* for the object alone). K_j is computed once at t = 0 and kept, as in "
        "the paper.",
        "* Servo (the paper's eq. 51): τ = K_j (θ(0) − θ) − B_j θ̇, realised exactly by "
        "MuJoCo fixed tendons (one per eigenvector of K_j and of B_j), integrated with "
        "`implicitfast` (damping implicit). B_j: every mode of the closed chain critically damped "
        f"(ratio {r0.info.get('damping_ratio')}) at t = 0.",
        "* Plane horizontal, gravity zero (as in the paper). The grasps are MuJoCo `connect` "
        "constraints; the obstacles are drawn but not physical (no contact forces): the "
        "clearance of the links' centre lines to the discs is measured, negative when they "
        "overlap.",
        f"* {data['duration']:g} s simulated per run; time steps from the closed chain's "
        f"highest frequency (ω·Δt ≤ 0.1): {dts}.",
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
        "## The paper's claims",
        "",
        "Thresholds (ours; the paper gives none): (a) the object's final translations differ by "
        f"at most {SAME:.0%} (rotations by at most {SAME:.0%} or {ROTATION_FLOOR:g} rad); "
        f"(b) the magnitudes of dy_vo and dphi_vo with MPCC are at most {MUCH_LESS:g} times "
        f"those without; (c) {link} stays clear (> 0 m) with MPCC and does not without.",
        "",
        "* *Simulated*: the end of the MuJoCo runs at the paper's load.",
        "* *Simulated, small load*: MuJoCo runs at a small fraction of the paper's load (the "
        "linear regime; the ratios in (a) and (b) do not depend on the scale; (c) needs the "
        "full load).",
        "* *Linear model*: dX = C_true·F at the paper's load; for (c) the clearance of the "
        "posture θ(0) + dθ_linear.",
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


def findings_section(data: dict[str, Any]) -> list[str]:
    """The headline, written from the numbers."""
    full = float(np.linalg.norm(data["load"]["object"][:2]))
    lines = ["## Findings", ""]
    runs = data["runs"] + data.get("extra_runs", [])
    clear = [r["min_clearance"] for r in runs if r["min_clearance"] is not None]
    kept = [
        f"{r.get('variant', r['method'])} {'object only' if r['object_only'] else 'MPCC'} "
        f"({r['min_clearance']:.3g} m)"
        for r in runs
        if r["min_clearance"] is not None and r["min_clearance"] > 0
    ]
    for m, c in data["claims"].items():
        sim, lin, small = c["simulated"], c["linear_model"], c.get("simulated_small_load")
        held = _holds(sim) if "undetermined" not in sim else []
        limits = {k: v for k, v in data["limit_loads_N"].items() if k.startswith(f"{m},")}
        lim_text = ", ".join(
            f"{k.split(', ')[1]} {'> ' + _g(full) if v is None else _g(v)} N"
            for k, v in limits.items()
        )
        text = (
            f"* **`{m}`**, at the paper's load (|f_ext| = {full:.3g} N): "
            + _which(held, "abc")
            + " in the simulation. "
            + (
                f"Limit (buckling) load of its stiffnesses: {lim_text}."
                if lim_text
                else "(No limit load: K_j changes with the posture.)"
            )
        )
        if lin is not None:
            text += " In the linear model at the same load " + _which(_holds(lin), "abc")
            if small is not None:
                text += "; simulated at a small load (the linear regime), " + _which(
                    _holds(small), "ab"
                )
            text += "."
        else:
            text += " Its K_j is singular: there is no linear prediction and no linear regime."
        lines.append(text)
    if clear:
        lines.append(
            f"* Smallest link–obstacle clearance over the runs: {min(clear):.3g} to "
            f"{max(clear):.3g} m: "
            + (
                "in every run an arm passes through the obstacles."
                if not kept
                else "the arms keep clear only in " + ", ".join(kept) + "."
            )
        )
    best = data["methods"][-1]
    c = data["claims"].get(best, {})
    sim_held = _holds(c.get("simulated")) if "undetermined" not in c.get("simulated", {}) else []
    if len(_holds(c.get("linear_model"))) == 3 and len(_holds(c.get("simulated_small_load"))) == 2:
        lines.append(
            "* So the paper's qualitative result (with MPCC the virtual object stays still and "
            "the link clear while the object moves the same) is what the realised compliances "
            f"say for `{best}`, and the simulation confirms it at loads in the linear range"
            + (
                "; at the paper's load the response is far from linear and the claims fail "
                "(see *Why the numbers are what they are*)."
                if len(sim_held) < 3
                else "."
            )
        )
    lines.append("")
    return lines


def _vec(v: Any) -> str:
    return "–" if v is None else "[" + ", ".join(f"{x:.3g}" for x in v) + "]"


def explanation_section(
    data: dict[str, Any],
    results: dict[tuple[str, bool], SimulationResult],
    figs: dict[str, str],
) -> list[str]:
    full = float(np.linalg.norm(data["load"]["object"][:2]))
    lines = [
        "## Why the numbers are what they are",
        "",
        "### The paper's load is far outside the linear range",
        "",
    ]
    lines += [
        "The linear prediction C_true·F holds only while the load's geometric stiffness "
        "(dJᵀ/dθ·F, of order |F|·lever arm) is small against K_j. The static analysis "
        "(`StaticsBase.limit_factor`: path-following continuation of the loaded closed "
        "chain's equilibrium, geometric stiffness included, independent of MuJoCo) follows "
        "the equilibrium as the paper's load is ramped up and finds where it stops being "
        "stable (a limit point: the chain buckles):",
        "",
        "| stiffness | limit load (N, along f_ext) | fraction of the paper's load |",
        "|---|---|---|",
    ]
    for label, lim in data["limit_loads_N"].items():
        frac = "stable up to the full load" if lim is None else f"{lim / full:.3g}"
        lines.append(f"| {label} | {_g(lim) if lim is not None else '> ' + _g(full)} | {frac} |")
    lines += [
        "",
        f"Above its limit load a stiffness has no stable equilibrium near θ(0): under the "
        f"the paper's {full:.3g} N the chain collapses to a far-away posture, and no linear "
        "compliance, desired or realised, says anything about where it ends. A zero limit "
        "means the stiffness is singular (the `paper` method): its zero-stiffness modes are "
        "destabilised by any load.",
        "",
    ]
    if data["load_sweep"]:
        lines += [
            "The load sweep (the paper's direction, growing magnitude, MuJoCo) shows the same: "
            "the ratio of the simulated to the linear object translation departs from 1 well "
            "below the paper's load.",
            "",
            f"![load sweep]({figs.get('sweep', '')})",
            "",
            "| stiffness | load (N) | simulated / linear | relative error vs C_true·F | steady |",
            "|---|---|---|---|---|",
        ]
        for s in data["load_sweep"]:
            err = s["relative_error"] or {}
            errs = ", ".join(f"{k} {100 * v:.3g} %" for k, v in err.items()) or "–"
            lines.append(
                f"| {s['label']} | {s['load']:.3g} | {_g(s['ratio'])} | {errs} | {s['steady']} |"
            )
        lines.append("")
    extras = data.get("extra_methods") or []
    if extras:
        lines += ["### What keeps the chain near θ(0) under the paper's load", ""]
        for m in extras:
            c = data["claims"].get(m, {}).get("simulated", {})
            if "undetermined" in c or "b_vo_moves_less" not in c:
                continue
            b, a_ = c["b_vo_moves_less"], c["a_object_same"]
            cl = c.get("c_link_clear", {})
            how = (
                "K_j re-solved at the current posture every 0.05 s; not passive, so the energy "
                "test is off"
                if m.endswith("+recompute")
                else "C* realised as the tangent compliance at the loaded equilibrium, the "
                "load's geometric stiffness included"
            )
            lines.append(
                f"* `{m}` ({how}): object translation differs by "
                f"{100 * a_['translation_relative_difference']:.3g} % and rotation by "
                f"{_g(a_['rotation_difference_rad'])} rad between MPCC and object only; "
                f"{'|dy_vo|'} ratio {_g(b['dy_ratio'])}, |dphi_vo| ratio {_g(b['dphi_ratio'])}; "
                f"least clearance {_g(cl.get('mpcc_min_clearance_m'))} m with MPCC, "
                f"{_g(cl.get('object_only_min_clearance_m'))} m without."
            )
        lines.append("")
    lines += ["### The `paper` stiffness is singular", ""]
    for (m, oo), r in results.items():
        if m != "paper":
            continue
        lines.append(
            f"* `paper`, {'object only' if oo else 'MPCC'}: K_j leaves {r.info['free_modes']} "
            "mode(s) of the closed chain without stiffness, so C_true is unbounded and there is "
            "no linear prediction (`linear_prediction: null`); "
            + (
                "the run was still moving at its end (not steady)."
                if not r.steady
                else "the run came to rest, held only by the load's geometric stiffness."
            )
        )
    lines += [
        "",
        "### Is the simulation right?",
        "",
        "* Small loads: the sweep's smallest load agrees with C_true·F (table above); the test "
        "suite checks 2 % on several scenarios (rigid and frictionless grasps too), and the "
        "steady state against the independent static analysis.",
    ]
    for (m, oo), r in results.items():
        soft = r.info["constraint_softness"]
        lines.append(
            f"* {m}, {'object only' if oo else 'MPCC'}: grasp-constraint violation at the end "
            f"{soft['max_violation_m']:.3g} m under {soft['max_force']:.3g} N (MuJoCo's "
            f"softness, {_g(soft['compliance'])} m/N against compliances of 1e-4 m/N and "
            f"more); simulated {r.duration:.3g} s in {r.info['wall_time']:.3g} s "
            f"(real-time factor {_g(r.info['real_time_factor'])}); "
            + ("**diverged**: " + str(r.failure) if r.diverged else "no divergence.")
        )
    lines.append("")
    return lines
