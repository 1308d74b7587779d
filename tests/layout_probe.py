"""Run by tests/test_layout.py in a subprocess on a copy of the package: one compiled
kernel (the servo torque and its clipping, two cached dispatchers) on a packed planar
chain, printed as JSON with NumPy's answer and numba's cache counters."""

from __future__ import annotations

import json

import numpy as np

from mpcc.control import kernels as kn
from mpcc.control.pack import PackedChain
from mpcc.control.planar import PlanarChain
from mpcc.scenario.load import load_planar_scenario
from mpcc.solve import prepare


def main() -> None:
    sc = load_planar_scenario("planar-collision-avoidance")
    system, closure, _mats = prepare(sc)
    chain = PlanarChain.from_system(sc, system, closure.q)
    m, nl = chain.n_joints, chain.n_points
    rng = np.random.default_rng(5)
    A = rng.standard_normal((m, m))
    B = np.diag(rng.uniform(1.0, 2.0, m))
    pk = PackedChain(chain, 1e-3 * np.eye(nl), (1.0,) * len(chain.points), B, closure.q)
    pk.K[:] = A @ A.T + m * np.eye(m)
    limits = np.full(m, 0.5)
    pk.set_effort_limits(limits)
    q = closure.q + 0.1 * rng.standard_normal(m)
    dq = rng.standard_normal(m)
    tau = np.zeros(m)
    clipped = kn._torque(pk.ip, pk.fp, pk.ws, q, dq, tau, False)
    expected = np.clip(pk.K @ (closure.q - q) - B @ dq, -limits, limits)
    stats = kn._torque.stats
    print(
        json.dumps(
            {
                "tau": tau.tolist(),
                "expected": expected.tolist(),
                "clipped": bool(clipped),
                "hits": sum(stats.cache_hits.values()),
                "misses": sum(stats.cache_misses.values()),
                "slot_m1": kn.I_M1,
            }
        )
    )


if __name__ == "__main__":
    main()
