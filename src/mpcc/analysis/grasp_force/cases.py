"""Seeded random grasps and loads, and the two-finger box, for the tests and `mpcc bench`."""

from __future__ import annotations

import numpy as np

from mpcc.analysis.grasp_force import (
    GraspForceProblem,
    decompose,
    grasp_map,
    grasp_problem,
    layout,
    normal_axes,
)


def tilted_inward(rng: np.random.Generator, u: np.ndarray, max_tilt: float) -> np.ndarray:
    """-u tilted by up to ``max_tilt`` rad in a random direction."""
    n = -u + np.tan(max_tilt) * rng.uniform(0, 1) * _perp(rng, u)
    return n / np.linalg.norm(n)


def _perp(rng: np.random.Generator, u: np.ndarray) -> np.ndarray:
    v = rng.normal(size=u.size)
    v -= (v @ u) * u
    return v / np.linalg.norm(v)


def random_grasp(
    rng: np.random.Generator, kinds: list[str], planar: bool = False
) -> tuple[GraspForceProblem, list[np.ndarray], list[np.ndarray]]:
    """Contacts of ``kinds`` spread around an object of radius 0.05–0.3 m, normals
    inward within 20°, μ ∈ [0.3, 1], γ ∈ [5, 30] mm; returns the problem, the points
    and the axes."""
    dim = 2 if planar else 3
    r = rng.uniform(0.05, 0.3)
    first = rng.normal(size=dim)
    first /= np.linalg.norm(first)
    points, axes = [], []
    for k in range(len(kinds)):
        u = rng.normal(size=dim) + (-first if k % 2 else first) * 1.5
        u /= np.linalg.norm(u)
        points.append(r * u)
        axes.append(normal_axes(tilted_inward(rng, u, np.radians(20))))
    lays = [layout(k, planar) for k in kinds]
    G = grasp_map(lays, points, axes)
    sv = np.linalg.svd(G, compute_uv=False)
    if sv[-1] < 1e-3 * sv[0] and np.linalg.matrix_rank(G, 1e-9 * sv[0]) == G.shape[0]:
        return random_grasp(rng, kinds, planar)  # nearly singular: draw again
    mu = rng.uniform(0.3, 1.0, len(kinds))
    gam = rng.uniform(0.005, 0.03, len(kinds))
    return (
        grasp_problem(lays, G, mu, gam, [f"grasps[{k}]" for k in range(len(kinds))]),
        points,
        axes,
    )


def random_load(rng: np.random.Generator, problem: GraspForceProblem) -> np.ndarray:
    """A load of forces ~10 N and moments ~0.5 N m, projected onto what G can balance
    (its range, at mpcc's rank tolerance)."""
    l = problem.G.shape[0]
    w = np.concatenate([rng.normal(0, 10, l // 2), rng.normal(0, 0.5, l - l // 2)])
    if l == 3:
        w = np.array([w[0], w[1], w[2]])
    dec = decompose(problem.G)
    return np.asarray(problem.G @ dec.G_pinv @ w)


def box_grasp(
    kind: str, mu: float = 0.5, gamma: float = 0.01, half: float = 0.1
) -> GraspForceProblem:
    """Two opposed contacts of ``kind`` on the faces x = ∓half of a box (3-D)."""
    lays = [layout(kind, False)] * 2
    pts = [np.array([-half, 0.0, 0.0]), np.array([half, 0.0, 0.0])]
    axes = [normal_axes(np.array([1.0, 0.0, 0.0])), normal_axes(np.array([-1.0, 0.0, 0.0]))]
    return grasp_problem(lays, grasp_map(lays, pts, axes), [mu, mu], [gamma, gamma],
                         ["grasps[0]", "grasps[1]"])  # fmt: skip
