"""``mpcc bench``: the real-time controller's benchmarks, every figure from one run.

Parts (each can be run alone with ``--only``):

* ``tick`` (:mod:`.tick`): ``Controller.update`` for ``exact`` and ``paper`` on every
  backend, side by side with one Pinocchio frame-Jacobian call on the same model, and
  the stiffness algebra alone per flavour (numba, direct LAPACK, NumPy);
* ``batch`` (:mod:`.batch`): batched true compliance, postures per second;
* ``sim`` (:mod:`.sim`): ``simulate`` against bare MuJoCo stepping, real-time factor,
  for the demo's runs;
* ``sweep`` (:mod:`.sweep`): the planar-workspace sweep, samples per second on one
  core, and a 2-worker Dask local cluster against one worker;
* ``scaling`` (:mod:`.scaling`): tick time against virtual objects and joints, with the
  fitted growth exponents;
* ``spatial`` (:mod:`.spatial`): ``SpatialController.update`` (exact, its least squares,
  paper) against one Pinocchio frame Jacobian on Baxter, exact and paper on the two-Panda
  built-in against a frame Jacobian on the Panda (``spatial_panda_*`` keys), and the
  growth with 1–4 six-dimensional virtual objects;
* ``gfo`` (:mod:`.gfo`): the per-tick grasp-force optimisation (the compiled solver)
  against the reference SOCP (cvxpy, Clarabel) on three box grasps, with their agreement.

``--json`` prints one JSON object (keys in :data:`HEADLINE` first); ``--quick`` runs a
short version of everything (for tests: its numbers mean nothing).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from collections.abc import Callable
from typing import Any

from mpcc.bench.timing import machine

PARTS = ("tick", "batch", "sim", "scaling", "spatial", "sweep", "gfo")
HEADLINE = (
    "tick_exact_us",
    "tick_paper_us",
    "jacobian_us",
    "batch_postures_per_s",
    "sim_overhead_ratio",
    "realtime_factor",
    "spatial_tick_exact_us",
    "spatial_tick_lsq_us",
    "spatial_tick_paper_us",
    "spatial_jacobian_us",
    "gfo_us",
)
COMMAND = "mpcc bench --json   (or: python -m benchmarks.run --json)"

TARGETS: dict[str, tuple[str, float, Callable[[float, float], bool]]] = {
    "tick_exact_us": ("exact update, median µs", 30.0, lambda v, t: v <= t),
    "tick_exact_over_jacobian": ("exact update / frame Jacobian", 10.0, lambda v, t: v <= t),
    "tick_paper_us": ("paper update, median µs", 20.0, lambda v, t: v <= t),
    "batch_postures_per_s": ("batched true compliance, postures/s", 2e4, lambda v, t: v >= t),
    "sweep_samples_per_s": ("sweep closure+exact+C_true, samples/s", 2e4, lambda v, t: v >= t),
    "sweep_dask_efficiency": ("sweep 2 workers / 1 worker / 2", 0.85, lambda v, t: v >= t),
    "sim_overhead_ratio": ("simulate / bare MuJoCo (worst run)", 1.2, lambda v, t: v <= t),
    "realtime_factor": ("real-time factor (worst demo run)", 20.0, lambda v, t: v >= t),
    "spatial_tick_exact_us": ("spatial exact update (baxter-wall), µs", 30.0, lambda v, t: v <= t),
    "spatial_tick_exact_over_jacobian": (
        "spatial exact update / frame Jacobian",
        50.0,
        lambda v, t: v <= t,
    ),
    "spatial_tick_lsq_us": (
        "spatial exact, least squares (two wrists), µs",
        60.0,
        lambda v, t: v <= t,
    ),
    "spatial_tick_paper_us": ("spatial paper update (baxter-wall), µs", 60.0, lambda v, t: v <= t),
    "gfo_us": ("grasp-force update (two soft fingers), µs", 25.0, lambda v, t: v <= t),
    "spatial_panda_tick_exact_us": (
        "spatial exact update (dual-panda-box), µs",
        30.0,
        lambda v, t: v <= t,
    ),
    "spatial_panda_tick_exact_over_jacobian": (
        "spatial exact update / frame Jacobian (dual-panda-box)",
        50.0,
        lambda v, t: v <= t,
    ),
    "spatial_panda_tick_paper_us": (
        "spatial paper update (dual-panda-box), µs",
        60.0,
        lambda v, t: v <= t,
    ),
}


def run(quick: bool = False, parts: tuple[str, ...] = PARTS) -> dict[str, Any]:
    """Run the benchmarks; returns the JSON-ready results."""
    res: dict[str, Any] = {"machine": machine(), "command": COMMAND, "quick": quick}
    if "tick" in parts:
        from mpcc.bench.tick import tick_benchmarks

        t = tick_benchmarks(quick)
        res["tick"] = t
        res["jacobian_us"] = t["jacobian"]["median_us"]
        res["tick_exact_us"] = t["tick_exact_numba"]["median_us"]
        res["tick_paper_us"] = t["tick_paper_numba"]["median_us"]
        res["tick_exact_over_jacobian"] = res["tick_exact_us"] / res["jacobian_us"]
        res["tick_paper_over_jacobian"] = res["tick_paper_us"] / res["jacobian_us"]
    if "batch" in parts:
        from mpcc.bench.batch import batch_benchmarks

        b = batch_benchmarks(quick)
        res["batch"] = b
        res["batch_postures_per_s"] = b["true_compliance_fixed_K_per_s"]
    if "sim" in parts:
        from mpcc.bench.sim import sim_benchmarks

        s = sim_benchmarks(quick)
        res["sim"] = s
        res["sim_overhead_ratio"] = s["sim_overhead_ratio"]
        res["realtime_factor"] = s["realtime_factor"]
    if "scaling" in parts:
        from mpcc.bench.scaling import scaling_benchmarks

        res["scaling"] = scaling_benchmarks(quick)
    if "spatial" in parts:
        from mpcc.bench.spatial import spatial_benchmarks

        sp = spatial_benchmarks(quick)
        res["spatial"] = sp
        calls = sp["calls"]
        for key in ("exact", "lsq", "paper"):
            res[f"spatial_tick_{key}_us"] = calls[f"tick_{key}"]["median_us"]
        res["spatial_jacobian_us"] = calls["jacobian"]["median_us"]
        for key in ("exact", "lsq", "paper"):
            res[f"spatial_tick_{key}_over_jacobian"] = (
                res[f"spatial_tick_{key}_us"] / res["spatial_jacobian_us"]
            )
        res["spatial_panda_jacobian_us"] = calls["panda/jacobian"]["median_us"]
        for key in ("exact", "paper"):
            t = calls[f"panda/tick_{key}"]["median_us"]
            res[f"spatial_panda_tick_{key}_us"] = t
            res[f"spatial_panda_tick_{key}_over_jacobian"] = t / res["spatial_panda_jacobian_us"]
    if "sweep" in parts:
        from mpcc.bench.sweep import sweep_benchmarks

        w = sweep_benchmarks(quick)
        res["sweep"] = w
        res["sweep_samples_per_s"] = w["samples_per_s"]
        res["sweep_dask_efficiency"] = w["dask_efficiency"]
    if "gfo" in parts:
        from mpcc.bench.gfo import gfo_benchmarks

        g = gfo_benchmarks(quick)
        res["gfo"] = g
        res["gfo_us"] = g["two_soft_fingers"]["fast_us"]
        res["gfo_socp_us"] = g["two_soft_fingers"]["socp_us"]
    res["targets"] = {
        key: {"what": what, "target": target, "measured": res[key], "met": ok(res[key], target)}
        for key, (what, target, ok) in TARGETS.items()
        if key in res
    }
    head = {k: res[k] for k in HEADLINE if k in res}
    return {**head, **{k: v for k, v in res.items() if k not in head}}


def _f(v: float) -> str:
    return f"{v:.3g}" if abs(v) < 1e4 else f"{v:,.0f}"


def render(res: dict[str, Any]) -> str:
    """A plain-text report of :func:`run`'s results."""
    m = res["machine"]
    lines = [
        f"machine: {m['nproc']} cores, {m['cpu']}, Python {m['python']}, numpy {m['numpy']}, "
        f"pinocchio {m['pinocchio']}, numba {m['numba']}, mujoco {m['mujoco']}"
        f" (load average {m['load_average_1min']})",
        "",
    ]
    if "targets" in res:
        lines.append(f"{'target':44s} {'goal':>9s} {'measured':>11s}  met")
        for t in res["targets"].values():
            lines.append(
                f"{t['what']:44s} {_f(t['target']):>9s} {_f(t['measured']):>11s}  "
                + ("yes" if t["met"] else "NO")
            )
        lines.append("")
    if "tick" in res:
        lines.append(f"{'per call (median, µs)':34s} {'median':>9s} {'rounds':>17s}")
        for name, v in res["tick"].items():
            spread = f"{v['min_round_us']:.3g}–{v['max_round_us']:.3g}"
            lines.append(f"{name:34s} {v['median_us']:9.3g} {spread:>17s}")
        lines.append("")
    if "batch" in res:
        for k, v in res["batch"].items():
            lines.append(f"batch {k:38s} {_f(float(v)):>12s}")
        lines.append("")
    if "sim" in res:
        lines.append(
            f"{'simulation run':32s} {'steps':>7s} {'sim s':>6s} {'wall s':>7s} "
            f"{'bare s':>7s} {'ratio':>6s} {'RTF':>6s}"
        )
        for r in res["sim"]["runs"]:
            lines.append(
                f"{r['run']:32s} {r['steps']:7d} {r['simulated_s']:6.3g} "
                f"{r['simulate_wall_s']:7.3g} {r['bare_wall_s']:7.3g} "
                f"{r['overhead_ratio']:6.3g} {r['realtime_factor']:6.3g}"
            )
        lines.append("")
    if "scaling" in res:
        sc = res["scaling"]
        lines.append("tick µs (exact / paper) against virtual objects, 14+14 joints:")
        lines.append(
            "  "
            + ", ".join(
                f"{k}: {v['exact']:.3g}/{v['paper']:.3g}" for k, v in sc["virtual_objects"].items()
            )
        )
        lines.append("tick µs (exact / paper) against joints, 1 virtual object:")
        lines.append(
            "  "
            + ", ".join(f"{k}: {v['exact']:.3g}/{v['paper']:.3g}" for k, v in sc["joints"].items())
        )
        lines.append(
            f"growth exponents: virtual objects {sc['exponent_vo_exact']:.2f} (exact), "
            f"{sc['exponent_vo_paper']:.2f} (paper); joints {sc['exponent_joints_exact']:.2f} "
            f"(exact), {sc['exponent_joints_paper']:.2f} (paper)"
        )
    if "spatial" in res:
        lines += _render_spatial(res["spatial"])
    if "gfo" in res:
        lines += _render_gfo(res["gfo"])
    if "sweep" in res:
        lines.append("")
        for k, v in res["sweep"].items():
            lines.append(f"sweep {k:38s} {_f(float(v)):>12s}")
    return "\n".join(lines)


def _render_spatial(sp: dict[str, Any]) -> list[str]:
    lines = ["", f"{'spatial, per call (median, µs)':40s} {'median':>9s} {'rounds':>17s}"]
    for name, v in sp["calls"].items():
        spread = f"{v['min_round_us']:.3g}–{v['max_round_us']:.3g}"
        lines.append(f"{name:40s} {v['median_us']:9.3g} {spread:>17s}")
    for method in ("exact", "paper"):
        t = sp[f"virtual_objects_{method}_us"]
        lines.append(
            f"spatial {method} tick against 6-D virtual objects: "
            + ", ".join(f"{k}: {v:.3g}" for k, v in t.items())
            + f" µs; exponent {sp[f'exponent_vo_{method}']:.2f}"
        )
    return lines


def _render_gfo(g: dict[str, Any]) -> list[str]:
    lines = ["", f"{'grasp-force optimisation':24s} {'d':>2s} {'fast µs':>8s} {'SOCP µs':>9s} "
             f"{'Clarabel µs':>11s} {'max rel diff':>12s} {'Newton steps':>12s}"]  # fmt: skip
    for name, v in g.items():
        lines.append(
            f"{name:24s} {v['internal_dims']:2.0f} {v['fast_us']:8.3g} {v['socp_us']:9.4g} "
            f"{v['clarabel_solve_us']:11.4g} {v['max_rel_diff']:12.1e} "
            f"{v['newton_steps_median']:12.0f}"
        )
    return lines


SINGLE_THREAD_BLAS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""The benchmarks run with one BLAS thread: the matrices are at most 30×30, where BLAS
threads only add hand-over cost; on the 2-core machine of benchmarks/README.md OpenBLAS's
threads stalled some NumPy/LAPACK calls for 8 ms when the other core was busy."""


def main(argv: list[str] | None = None) -> int:
    """``python -m mpcc.bench [--json] [--quick] [--only PARTS]``.

    Unless BLAS is already limited to one thread, the benchmarks run in a child process
    that is (:data:`SINGLE_THREAD_BLAS`: the variables must be set before NumPy loads).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if any(os.environ.get(k) != v for k, v in SINGLE_THREAD_BLAS.items()):
        env = {**os.environ, **SINGLE_THREAD_BLAS}
        return subprocess.call([sys.executable, "-m", "mpcc.bench", *args], env=env)
    p = argparse.ArgumentParser(prog="mpcc bench", description=__doc__.split("\n")[0])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="a short run (numbers mean nothing)")
    p.add_argument("--only", default=",".join(PARTS), help=f"comma-separated parts of {PARTS}")
    a = p.parse_args(args)
    parts = tuple(x for x in a.only.split(",") if x)
    bad = [x for x in parts if x not in PARTS]
    if bad:
        p.error(f"unknown parts {bad}; parts are {', '.join(PARTS)}")
    res = run(a.quick, parts)
    sys.stdout.write((json.dumps(res, indent=2) if a.json else render(res)) + "\n")
    return 0


__all__ = ["HEADLINE", "PARTS", "main", "render", "run"]
