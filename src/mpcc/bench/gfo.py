r"""Grasp-force optimisation per tick: the compiled solver against the reference SOCP.

Three grasps of a box (:mod:`mpcc.analysis.grasp_force.cases`), each with 64 seeded loads
(weights 5–40 N in random directions, moments up to 0.3 N m) that the grasp holds and
where the friction cones bind (u = 0.8, f_min = 1 N):

* ``two_soft_fingers`` (the headline ``gfo_us``): two opposed soft fingers, μ = 0.5,
  γ = 10 mm, l = 6, L = 8, two internal forces (the squeeze and the opposite twist);
* ``two_point_contacts``: two opposed point contacts (rank G = 5: loads in its range);
* ``four_point_contacts``: four point contacts of a random grasp, six internal forces.

``fast_us`` is :meth:`FastGraspForce.forces` (one load, the optimal forces out), cycling
through the loads; ``socp_us`` is the parametrised SOCP's solve (cvxpy with Clarabel,
compiled once) on the same loads, and ``clarabel_solve_us`` the median solve time Clarabel
itself reports (without cvxpy's parameter update and solution retrieval).
``max_rel_diff`` is the largest relative difference of
the two optima (the sum of the normal forces) over the loads.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mpcc.analysis.grasp_force import (
    FastGraspForce,
    GraspForceProblem,
    GraspForceSettings,
    SocpGraspForce,
)
from mpcc.analysis.grasp_force.cases import box_grasp, random_grasp
from mpcc.bench.timing import side_by_side


def _loads(rng: np.random.Generator, p: GraspForceProblem, n: int) -> list[np.ndarray]:
    proj = p.G @ np.linalg.pinv(p.G)
    out: list[np.ndarray] = []
    while len(out) < n:
        d = rng.normal(size=3)
        w = np.concatenate([rng.uniform(5, 40) * d / np.linalg.norm(d), rng.uniform(-0.3, 0.3, 3)])
        w = proj @ w
        if FastGraspForce(p).solve(w) is not None:
            out.append(w)
    return out


def _case(p: GraspForceProblem, loads: list[np.ndarray], quick: bool) -> dict[str, float]:
    settings = GraspForceSettings()
    fast, socp = FastGraspForce(p, settings), SocpGraspForce(p, settings)
    Ws = [np.ascontiguousarray(w[None, :]) for w in loads]
    diffs, steps, clarabel = [], [], []
    for w in loads:
        a, b = fast.solve(w), socp.solve(w)
        clarabel.append(1e6 * float(socp.cp_problem.solver_stats.solve_time or np.nan))
        if a is None or b is None:
            raise RuntimeError("a benchmark load the grasp cannot hold")
        diffs.append(abs(a.objective - b.objective) / b.objective)
        steps.append(fast.steps)
    i = iter(range(10**9))

    def fast_call() -> object:
        return fast.forces(Ws[next(i) % len(Ws)])

    def socp_call() -> object:
        return socp.solve(loads[next(i) % len(loads)])

    t = side_by_side(
        {"fast": fast_call, "socp": socp_call},
        rounds=2 if quick else 5,
        reps={"fast": 50 if quick else 2000, "socp": 3 if quick else 40},
        warmup=2 if quick else 20,
    )
    return {
        "internal_dims": float(fast.dec.E.shape[1]),
        "fast_us": t["fast"]["median_us"],
        "fast_min_round_us": t["fast"]["min_round_us"],
        "socp_us": t["socp"]["median_us"],
        "clarabel_solve_us": float(np.nanmedian(clarabel)),
        "max_rel_diff": float(max(diffs)),
        "newton_steps_median": float(np.median(steps)),
    }


def gfo_benchmarks(quick: bool = False) -> dict[str, Any]:
    """The three cases' timings and agreement (see the module)."""
    rng = np.random.default_rng(13)
    n = 8 if quick else 64
    four, _, _ = random_grasp(np.random.default_rng(4), ["point_with_friction"] * 4)
    cases = {
        "two_soft_fingers": box_grasp("soft_finger", mu=0.5, gamma=0.01),
        "two_point_contacts": box_grasp("point_with_friction", mu=0.5),
        "four_point_contacts": four,
    }
    return {name: _case(p, _loads(rng, p, n), quick) for name, p in cases.items()}
