"""Timings of the core pipeline on ``planar-collision-avoidance``, side by side in one run.

Run: ``python -m benchmarks.bench_core [--json]``. Each figure is the median of repeated
calls (:func:`mpcc.bench.timing.side_by_side`, one round); the Pinocchio frame-Jacobian
call is the yardstick, so ratios are comparable across machines.
"""

from __future__ import annotations

import argparse
import json
import platform
from collections.abc import Callable

import numpy as np
import pinocchio as pin

import mpcc
from mpcc.analysis import true_compliance
from mpcc.bench.timing import side_by_side
from mpcc.methods import PaperMethod, Problem


def run() -> dict[str, float]:
    scenario = mpcc.load_scenario("planar-collision-avoidance")
    system, closure, mats = mpcc.prepare(scenario)
    q = closure.q
    robot = system.robot
    fid = robot.frame_id("arm1/tip")
    model, data = robot.model, robot.model.createData()
    C_star = mpcc.desired_compliance(scenario, mats.points)
    problem = Problem(mats, C_star, (1.0, 1.0))
    K_j = PaperMethod().synthesize(problem).K_j
    rng = np.random.default_rng(0)

    def fresh_q() -> np.ndarray:  # defeat the kinematics cache
        return q + rng.normal(scale=1e-9, size=q.size)

    fns: dict[str, Callable[[], object]] = {
        "pinocchio_frame_jacobian_us": lambda: pin.computeFrameJacobian(
            model, data, q, fid, pin.LOCAL
        ),
        "chain_matrices_us": lambda: system.matrices(fresh_q()),
        "paper_synthesis_us": lambda: PaperMethod().synthesize(problem),
        "true_compliance_us": lambda: true_compliance(mats, K_j),
        "solve_end_to_end_us": lambda: mpcc.solve(scenario, "paper"),
    }
    reps = {name: 30 if name == "solve_end_to_end_us" else 200 for name in fns}
    res = side_by_side(fns, rounds=1, reps=reps, warmup=20)
    return {name: r["median_us"] for name, r in res.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args()
    res = run()
    if args.json:
        print(json.dumps({"machine": platform.platform(), **res}, indent=2))
        return
    base = res["pinocchio_frame_jacobian_us"]
    print(f"machine: {platform.platform()}, python {platform.python_version()}")
    print(f"{'quantity':34s} {'median µs':>10s} {'× frame Jacobian':>17s}")
    for k, v in res.items():
        print(f"{k:34s} {v:10.1f} {v / base:17.1f}")


if __name__ == "__main__":
    main()
