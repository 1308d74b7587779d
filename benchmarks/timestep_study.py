"""How the simulated response depends on ω_max·dt: ``python -m benchmarks.timestep_study``.

For each of the demo's runs (the paper's load, 20 s) and a small-load ``exact`` run (against the
linear prediction C_true·F), the run is repeated with dt = min(1 ms, f / ω_max) for
several factors f, ω_max the closed chain's highest natural frequency, and compared with
the reference f = 0.02:

* ``steady``: the largest difference of the final displacements (object, virtual objects,
  joints) to the reference's, over the largest reference displacement of the run;
* ``transient``: the same over the first 3 s, sampled every 10 ms (linear interpolation);
* ``linear``: for the small-load run, ``relative_error`` against C_true·F.

Prints one JSON object (the numbers quoted in docs/simulation.md).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from mpcc.bench.sim import DEMO_SCENARIO, demo_runs
from mpcc.scenario.load import load_scenario
from mpcc.simulation import simulate
from mpcc.simulation.result import SimulationResult

FACTORS = (0.02, 0.1, 0.2, 0.5, 1.0, 1.5)
GRID = np.arange(0.0, 3.0, 0.01)


def _final(r: SimulationResult) -> np.ndarray:
    h = r.history
    parts = [h.array("object")[-1], h.array("joints")[-1]]
    parts += [h.vo(v)[-1] for v in h.virtual_objects]
    return np.concatenate(parts)


def _series(r: SimulationResult) -> np.ndarray:
    h = r.history
    t = h.array("t")
    cols = [h.array("object"), h.array("joints")] + [h.vo(v) for v in h.virtual_objects]
    x = np.hstack(cols)
    return np.stack([np.interp(GRID, t, x[:, i]) for i in range(x.shape[1])], axis=1)


def study(
    duration: float = 20.0, factors: tuple[float, ...] = FACTORS, runs: str = ""
) -> dict[str, Any]:
    """Per run (those whose name contains ``runs``) and factor: time step, steady and
    transient differences to the first factor's run."""
    sc = load_scenario(DEMO_SCENARIO)
    f_ext = [-5.0, -50.0, 0.0]
    cases: list[tuple[str, str, bool, dict[str, Any]]] = []
    for method, oo, extra in demo_runs():
        name = method + ("+recompute" if extra else "") + (", object only" if oo else ", MPCC")
        cases.append((name, method, oo, {"load": {"object": f_ext}, **extra}))
    cases.append(
        ("exact, MPCC, 0.05 N (linear)", "exact", False, {"load": {"object": [-0.005, -0.05, 0]}})
    )
    out: dict[str, Any] = {}
    for name, method, oo, extra in cases:
        if runs not in name:
            continue
        probe = simulate(sc, method, object_only=oo, settings={**extra, "duration": 1e-3})
        w_max = max(probe.info["frequencies"])
        rows: dict[str, Any] = {}
        ref_final = ref_series = None
        for f in factors:
            dt = min(1e-3, f / w_max)
            settings = {
                **extra,
                "duration": duration,
                "timestep": dt,
                "stop_when_steady": False,
                "record_interval": 0.01,
            }
            r = simulate(sc, method, object_only=oo, settings=settings)
            row: dict[str, Any] = {"timestep_s": dt, "omega_dt": w_max * dt, "diverged": r.diverged}
            if not r.diverged:
                fin, ser = _final(r), _series(r)
                if ref_final is None:
                    ref_final, ref_series = fin, ser
                else:
                    assert ref_series is not None
                    scale = float(np.abs(ref_final).max())
                    row["steady"] = float(np.abs(fin - ref_final).max()) / scale
                    row["transient"] = float(np.abs(ser - ref_series).max()) / float(
                        np.abs(ref_series).max()
                    )
                rel = r.relative_error()
                if rel is not None and "linear" in name:
                    row["linear"] = max(rel.values())
                row["steady_state_reached"] = r.steady
            rows[f"{f:g}"] = row
            print(name, f, row, file=sys.stderr, flush=True)
        out[name] = {"omega_max": w_max, "factors": rows}
    return out


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--factors", default=",".join(f"{f:g}" for f in FACTORS))
    p.add_argument("--runs", default="", help="only the runs whose name contains this")
    a = p.parse_args()
    fs = tuple(float(x) for x in a.factors.split(","))
    print(json.dumps(study(factors=fs, runs=a.runs), indent=2))
