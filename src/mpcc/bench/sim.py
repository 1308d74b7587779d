"""Simulation overhead: ``simulate`` against bare MuJoCo stepping of the same model.

For each of the demo's runs (:mod:`mpcc.demo`: every method of the demo, with and without
the virtual objects, the paper's load, 20 s, ``stop_when_steady`` off) the benchmark times
:func:`mpcc.simulation.simulate` as a whole (set-up, synthesis, stepping, recording,
monitors, prediction), then rebuilds the same MuJoCo model the way ``simulate`` does (same
closed posture, time step, constraint time constant, servo tendons with the run's K_j
and B_j at t = 0, the same loads) and times ``mj_step`` for the same number of steps.

* overhead ratio = simulate wall time / bare stepping wall time (ideally just above 1;
  the machine's noise can put single rounds below 1), medians over the
  rounds (``overhead_ratio_rounds``: the range of the rounds' own ratios); the loop-only
  ratio leaves out the set-up (synthesis, model, time step, prediction: ``setup_s``);
* real-time factor = simulated time / simulate wall time.

Each run and its bare stepping are timed :data:`ROUNDS` times, interleaved, and the
medians are reported.

The ``+recompute`` run re-solves K_j every 0.05 s through :class:`mpcc.Controller` (B_j
fixed at t = 0, the Controller's law and ``simulate``'s default); its bare stepping keeps
K_j fixed, so its ratio includes the cost of recomputing.
"""

from __future__ import annotations

import time
from typing import Any

import mujoco
import numpy as np

from mpcc.scenario.load import load_planar_scenario
from mpcc.scenario.schema import Scenario
from mpcc.simulation import simulate
from mpcc.simulation.impedance import set_servo_tendons
from mpcc.simulation.mjcf import MjLayout, build_model
from mpcc.simulation.result import SimulationResult

DEMO_SCENARIO = "planar-collision-avoidance"
ROUNDS = 7
"""Each run and its bare stepping are timed this many times, interleaved; medians (7, was
5 and 3: on the shared 2-core machine single rounds' ratios range over ±0.2)."""


def demo_runs() -> list[tuple[str, bool, dict[str, Any]]]:
    """(method, object_only, extra settings) of each of the demo's main runs."""
    from mpcc.demo import RECOMPUTE_INTERVAL, best_method

    methods = list(dict.fromkeys(["paper", best_method(), "exact"]))
    runs: list[tuple[str, dict[str, Any]]] = [(m, {}) for m in methods]
    runs.append(("exact", {"recompute_stiffness": RECOMPUTE_INTERVAL}))
    return [(m, oo, extra) for m, extra in runs for oo in (False, True)]


def bare_model(sc: Scenario, r: SimulationResult) -> tuple[mujoco.MjModel, mujoco.MjData, MjLayout]:
    """The run's MuJoCo model rebuilt as ``simulate`` builds it (closed posture, time step,
    constraint time constant, servo tendons with the run's K_j and B_j, the loads), reset
    and forwarded, ready to step."""
    q0 = np.asarray(r.info["q0"], dtype=float)
    model, layout = build_model(sc, q0, timestep=1e-3, solref_time=2e-3)
    data = mujoco.MjData(model)
    model.opt.timestep = r.timestep
    model.eq_solref[:, 0] = 2.0 * r.timestep
    model.eq_solref[:, 1] = 1.0
    set_servo_tendons(model, layout, r.K_j, r.B_j, q0)
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    bodies = {"object": layout.object_body, **layout.vo_bodies}
    for name, w in r.loads.items():
        data.xfrc_applied[bodies[name]] = [w[0], w[1], 0.0, 0.0, 0.0, w[2]]
    return model, data, layout


def bare_stepping(sc: Scenario, r: SimulationResult) -> tuple[float, int]:
    """Wall time (s) of stepping the run's model bare (:func:`bare_model`) for as many steps
    as the run took, and that number of steps."""
    model, data, _layout = bare_model(sc, r)
    steps = round(r.duration / r.timestep)
    t0 = time.perf_counter()
    mujoco.mj_step(model, data, nstep=steps)
    return time.perf_counter() - t0, steps


def sim_benchmarks(quick: bool = False) -> dict[str, Any]:
    """Per demo run: steps, simulated time, simulate wall, bare wall, ratio, real-time
    factor; and the worst ratio and real-time factor over the runs."""
    sc = load_planar_scenario(DEMO_SCENARIO)
    assert isinstance(sc, Scenario)
    f_ext = list(sc.declared_load.object or (-5.0, -50.0, 0.0))
    duration = 0.2 if quick else 20.0
    runs = demo_runs()[:1] if quick else demo_runs()
    rounds = 1 if quick else ROUNDS
    rows: list[dict[str, Any]] = []
    for method, oo, extra in runs:
        settings = {
            "load": {"object": f_ext},
            "duration": duration,
            "stop_when_steady": False,
            **extra,
        }
        walls, loops, bares = [], [], []
        for _ in range(rounds):  # interleaved: a slow episode of the machine hits both
            t0 = time.perf_counter()
            r = simulate(sc, method, object_only=oo, settings=settings)
            walls.append(time.perf_counter() - t0)
            loops.append(float(r.info["wall_time"]))
            bare, steps = bare_stepping(sc, r)
            bares.append(bare)
        wall, loop, bare = (float(np.median(x)) for x in (walls, loops, bares))
        per_round = [w / b for w, b in zip(walls, bares, strict=True)]  # the noise, shown
        name = method + ("+recompute" if extra else "") + (", object only" if oo else ", MPCC")
        rows.append(
            {
                "run": name,
                "steps": steps,
                "timestep_s": r.timestep,
                "omega_max_dt": r.timestep * max(r.info["frequencies"]),
                "samples": len(r.history.t),
                "simulated_s": r.duration,
                "simulate_wall_s": wall,
                "loop_wall_s": loop,
                "setup_s": wall - loop,
                "bare_wall_s": bare,
                "overhead_ratio": wall / bare,
                "overhead_ratio_rounds": [min(per_round), max(per_round)],
                "loop_overhead_ratio": loop / bare,
                "realtime_factor": r.duration / wall,
                "diverged": r.diverged,
            }
        )
    return {
        "runs": rows,
        "sim_overhead_ratio": max(row["overhead_ratio"] for row in rows),
        "sim_overhead_ratio_total": sum(r["simulate_wall_s"] for r in rows)
        / sum(r["bare_wall_s"] for r in rows),
        "realtime_factor": min(row["realtime_factor"] for row in rows),
        "loop_overhead_ratio": max(row["loop_overhead_ratio"] for row in rows),
    }
