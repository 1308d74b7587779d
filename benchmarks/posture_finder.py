"""Wall time of the posture finder (``mpcc.close_system``) on the spatial built-ins with
their ``q`` removed: ``python -m benchmarks.posture_finder`` prints, per scenario, the
median of 3 calls (s), the starts tried and closed per arm, and each arm's limit margin."""

from __future__ import annotations

import time

import numpy as np

import mpcc
from mpcc.models.build import build_system

SCENARIOS = ("baxter-wall", "dual-panda-box", "talos-box")


def main() -> None:
    for name in SCENARIOS:
        system = build_system(mpcc.load_any_scenario(name))
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            closure = mpcc.close_system(system, [None, None])
            times.append(time.perf_counter() - t0)
        arms = ", ".join(
            f"{p.arm}: {p.closed}/{p.starts} closed, margin {p.margin:.3f}" for p in closure.found
        )
        print(f"{name}: {np.median(times):.2f} s (median of 3); {arms}")


if __name__ == "__main__":
    main()
