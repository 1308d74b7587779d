"""Counter-based random numbers for sweeps: a sample's random pose offsets and its
closure starts are functions of (seed, index, dimension) alone, never of the order in
which samples are computed."""

from __future__ import annotations

import numpy as np


def uniform(seed: int, index: np.ndarray, dim: int) -> np.ndarray:
    """Uniform numbers in [0, 1), one per index: splitmix64 of (seed, index, dim), so a
    sample's value depends on nothing but these three."""
    with np.errstate(over="ignore"):
        z = np.asarray(index, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)
        z ^= np.uint64((seed * 0xD1B54A32D192ED03 + dim * 0x8CB92BA72F3D8DD7) % 2**64)
        for a, b in ((30, 0xBF58476D1CE4E5B9), (27, 0x94D049BB133111EB)):
            z = (z ^ (z >> np.uint64(a))) * np.uint64(b)
        z ^= z >> np.uint64(31)
    return (z >> np.uint64(11)).astype(np.float64) / float(2**53)


def start_postures(
    q0: np.ndarray, pose_index: np.ndarray, start: int, spread: float, seed: int
) -> np.ndarray:
    r"""Closure start ``start`` ``(N, m)`` (rad) of poses ``pose_index`` ``(N,)``: start 0
    is the scenario's posture ``q0`` ``(m,)``; start :math:`k \ge 1` is
    :math:`q_{0,j} + s\,(2u_{kj} - 1)`, :math:`u_{kj}` = :func:`uniform` of
    ``(seed, pose index, 16 + (k - 1) m + j)`` and s the ``spread`` (rad): a function of
    the pose and the start only, shared by every design of the pose."""
    m = q0.size
    out = np.tile(np.asarray(q0, dtype=float), (pose_index.size, 1))
    if start > 0:
        for j in range(m):
            u = uniform(seed, pose_index, 16 + (start - 1) * m + j)
            out[:, j] += spread * (2.0 * u - 1.0)
    return out
