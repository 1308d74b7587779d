"""The paper's scenario through the Python API: the paper's method against `exact`.

Two 5-link planar arms hold a box; a virtual object on link 3 of arm 1 asks for stiffness
towards two obstacles. For each method: K_j's eigenvalue range, the motions of the closed
chain it leaves free, and how far the true compliance of the closed chain is from C* at
each point.

Run: ``python examples/paper_scenario.py``
"""

from __future__ import annotations

import numpy as np

import mpcc


def main() -> dict[str, dict[str, float]]:
    """Per method, per point: the relative error of the true compliance against C*."""
    errors: dict[str, dict[str, float]] = {}
    for method in ("paper", "exact"):
        sol = mpcc.solve("planar-collision-avoidance", method=method)
        k = np.linalg.eigvalsh(sol.K_j)
        free = sol.true.zero_stiffness_modes
        print(
            f"{method}: K_j eigenvalues {k.min():.3g} … {k.max():.3g} N·m/rad, "
            f"{free} free motion(s) of the closed chain"
        )
        errors[method] = {e.name: e.relative_error for e in sol.true_errors}
        for name, err in errors[method].items():
            print(f"  {name:8s} true compliance off C* by {err:.2%}")
    return errors


if __name__ == "__main__":
    main()
