r"""Batched, compiled re-closure of a planar chain on N object poses.

For each sample, each arm's tip is brought onto its grasp point (and, for a rigid grasp,
to the orientation it has relative to the object at the scenario's posture) by damped
Gauss–Newton on the closed-form planar kinematics

.. math::

   \varphi_i = \theta_b + \sum_{k\le i} q_k, \qquad
   p_{i+1} = p_i + \ell_i\,[\cos\varphi_i,\ \sin\varphi_i],

with minimum-norm steps :math:`\Delta q = J^T (J J^T + \lambda^2 I)^{-1} e`,
:math:`\lambda = 10^{-6} + 10^{-2}\min(1, \|e\|)`, scaled so that no joint moves more than
0.3 rad per step, as :func:`mpcc.models.closure.close_chain` does. A sample starts from
the scenario's ``q`` and, with ``closure.starts`` > 1, from seeded perturbations of it
(:func:`mpcc.sweep.seeds.start_postures`, functions of the pose alone); of the starts that
close, :func:`close_from_starts` keeps one by the spec's rule. So a result depends on
nothing but the sample's parameters: not on the order, the chunk or the worker. A sample
is closed when every tip ends within :data:`mpcc.models.closure.CLOSURE_TOL` of its target.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from mpcc.control.planar import PlanarChain, compose, inverse
from mpcc.models.closure import CLOSURE_TOL
from mpcc.sweep.spec import ClosureSpec
from mpcc.types import Matrix, Vector


def grasp_targets(chain: PlanarChain, q0: Vector, poses: Matrix) -> tuple[np.ndarray, np.ndarray]:
    """Per sample and arm the tip's target ``[x, y, angle]`` ``(N, 2, 3)`` for object
    poses ``(N, 3)``, and per arm the number of rows to meet (3 rigid, else 2)."""
    pose0 = chain.object_pose(q0)
    rigid = [r == (0, 1, 2) for r in chain.grasp_rows]
    N = poses.shape[0]
    out = np.zeros((N, 2, 3))
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    for a in (0, 1):
        local = compose(inverse(pose0), chain.tip_pose(q0, a)) if rigid[a] else None
        rel = local if local is not None else chain.grasp_placements[a]
        out[:, a, 0] = poses[:, 0] + c * rel[0] - s * rel[1]
        out[:, a, 1] = poses[:, 1] + s * rel[0] + c * rel[1]
        out[:, a, 2] = poses[:, 2] + rel[2]
    return out, np.array([3 if r else 2 for r in rigid], dtype=np.int64)


@njit(cache=True, error_model="numpy")
def _solve_small(A: np.ndarray, b: np.ndarray, n: int) -> None:
    """Solve A x = b in place (b becomes x) for a symmetric positive-definite n ≤ 3."""
    for k in range(n):
        piv = math.sqrt(A[k, k])
        A[k, k] = piv
        for i in range(k + 1, n):
            A[i, k] /= piv
        for j in range(k + 1, n):
            for i in range(j, n):
                A[i, j] -= A[i, k] * A[j, k]
    for i in range(n):
        t = b[i]
        for k in range(i):
            t -= A[i, k] * b[k]
        b[i] = t / A[i, i]
    for i in range(n - 1, -1, -1):
        t = b[i]
        for k in range(i + 1, n):
            t -= A[k, i] * b[k]
        b[i] = t / A[i, i]


@njit(cache=True, error_model="numpy")
def _close_arm(base, lengths, q, target, rows, max_iterations, tol, px, py, J, A, e) -> float:  # type: ignore[no-untyped-def]
    """Newton on one arm's joint angles ``q`` (modified in place); the final gap, m.
    ``px``, ``py`` ``(n + 1,)``, ``J`` ``(3, n)``, ``A`` ``(3, 3)``, ``e`` ``(3,)`` are
    scratch."""
    n = q.size
    gap = np.inf
    for it in range(max_iterations + 1):
        px[0], py[0] = base[0], base[1]
        phi = base[2]
        for i in range(n):
            phi += q[i]
            px[i + 1] = px[i] + lengths[i] * math.cos(phi)
            py[i + 1] = py[i] + lengths[i] * math.sin(phi)
        e[0] = target[0] - px[n]
        e[1] = target[1] - py[n]
        e[2] = 0.0
        if rows == 3:
            d = target[2] - phi
            e[2] = math.atan2(math.sin(d), math.cos(d))
        gap = math.hypot(e[0], e[1])
        worst = max(abs(e[0]), abs(e[1]), abs(e[2]))
        if worst <= tol or it == max_iterations:
            break
        for j in range(n):
            J[0, j] = -(py[n] - py[j])
            J[1, j] = px[n] - px[j]
            J[2, j] = 1.0
        norm = math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
        lam = 1e-6 + 1e-2 * min(1.0, norm)
        for r in range(rows):
            for c in range(rows):
                t = 0.0
                for j in range(n):
                    t += J[r, j] * J[c, j]
                A[r, c] = t + (lam * lam if r == c else 0.0)
        _solve_small(A, e, rows)
        big = 0.0
        for j in range(n):
            t = 0.0
            for r in range(rows):
                t += J[r, j] * e[r]
            px[j] = t  # reuse as the step
            big = max(big, abs(t))
        scale = min(1.0, 0.3 / max(big, 1e-300))
        for j in range(n):
            q[j] += scale * px[j]
    return gap if rows == 2 else max(gap, abs(e[2]))


@njit(cache=True, error_model="numpy")
def close_batch(  # type: ignore[no-untyped-def]
    bases, lengths, m1, targets, rows, Q0, max_iterations, tol, Q, gaps
) -> None:
    """Close the chain at every target ``(N, 2, 3)`` from the starts ``Q0`` ``(N, m)``
    into ``Q`` ``(N, m)`` (rad) and the largest tip gap per sample ``gaps`` ``(N,)`` (m)."""
    m = Q0.shape[1]
    px = np.empty(m + 1)
    py = np.empty(m + 1)
    J = np.empty((3, m))
    A = np.empty((3, 3))
    e = np.empty(3)
    for s in range(targets.shape[0]):
        for j in range(m):
            Q[s, j] = Q0[s, j]
        worst = 0.0
        for a in range(2):
            lo = 0 if a == 0 else m1
            hi = m1 if a == 0 else m
            qa = Q[s, lo:hi]
            g = _close_arm(
                bases[a],
                lengths[lo:hi],
                qa,
                targets[s, a],
                rows[a],
                max_iterations,
                tol,
                px,
                py,
                J,
                A,
                e,
            )
            worst = max(worst, g)
        gaps[s] = worst


def close_poses(
    chain: PlanarChain,
    q0: Vector,
    poses: Matrix,
    max_iterations: int = 200,
    tol: float = 1e-12,
    starts: Matrix | None = None,
) -> tuple[Matrix, np.ndarray]:
    """Joint angles ``(N, m)`` (rad) closing the chain on object poses ``(N, 3)`` from
    ``starts`` ``(N, m)`` (default: ``q0`` for all), and whether each closed (every gap
    within CLOSURE_TOL, finite angles). ``q0``, the scenario's posture, fixes a rigid
    grasp's orientation relative to the object."""
    targets, rows = grasp_targets(chain, q0, np.ascontiguousarray(poses, dtype=float))
    N = targets.shape[0]
    Q0 = np.tile(q0, (N, 1)) if starts is None else starts
    Q = np.empty((N, chain.n_joints))
    gaps = np.empty(N)
    close_batch(
        np.ascontiguousarray(chain.bases, dtype=float),
        np.ascontiguousarray(chain.lengths, dtype=float),
        chain.arm_joints[0],
        targets,
        rows,
        np.ascontiguousarray(Q0, dtype=float),
        max_iterations,
        tol,
        Q,
        gaps,
    )
    closed = (gaps <= CLOSURE_TOL) & np.isfinite(Q).all(axis=1)
    return Q, closed


class Closure(NamedTuple):
    """The kept closure of N samples (:func:`close_from_starts`).

    Attributes:
        Q: ``(N, m)`` closed postures, rad (the first start's result where none closed).
        closed: ``(N,)`` some start closed.
        start: ``(N,)`` the kept start's number (0: the scenario's posture).
        start_q: ``(N, m)`` the kept start's posture, rad.
        starts_closed: ``(N,)`` how many starts closed.
    """

    Q: Matrix
    closed: np.ndarray
    start: np.ndarray
    start_q: Matrix
    starts_closed: np.ndarray


def wrapped_distance(Q: Matrix, q0: Vector) -> np.ndarray:
    r""":math:`\|\operatorname{wrap}(q - q_0)\|_2` per row (rad), each joint's difference
    wrapped to :math:`(-\pi, \pi]` (a posture and the same posture turned by 2π are one)."""
    d = np.asarray(Q) - np.asarray(q0)
    return np.linalg.norm(np.arctan2(np.sin(d), np.cos(d)), axis=1)


def close_from_starts(
    chain: PlanarChain,
    q0: Vector,
    poses: Matrix,
    starts: list[Matrix],
    closure: ClosureSpec,
) -> Closure:
    """Close every sample from each of its ``starts`` (each ``(N, m)``, rad) and keep, of
    the starts that close, the one whose posture is nearest ``q0`` in
    :func:`wrapped_distance` (``keep: nearest``, ties to the lower start) or the first
    (``keep: first``)."""
    N, m = poses.shape[0], q0.size
    Q, closed = close_poses(chain, q0, poses, closure.max_iterations, closure.tol, starts[0])
    start = np.zeros(N, dtype=np.int64)
    start_q = starts[0].copy()
    count = closed.astype(np.int64)
    best = np.where(closed, wrapped_distance(Q, q0), np.inf)
    for k in range(1, len(starts)):
        Qk, ok = close_poses(chain, q0, poses, closure.max_iterations, closure.tol, starts[k])
        count += ok
        dist = np.where(ok, wrapped_distance(Qk, q0), np.inf)
        better = ok & (dist < best) if closure.keep == "nearest" else ok & ~closed
        Q[better], start[better], start_q[better], best[better] = (
            Qk[better],
            k,
            starts[k][better],
            dist[better],
        )
        closed = closed | ok
    return Closure(Q, closed, start, start_q.reshape(N, m), count)


def closure_columns(
    starts: int,
    start: np.ndarray,
    n_closed: np.ndarray,
    start_q: np.ndarray,
    Q: np.ndarray,
    poses: np.ndarray,
    closed: np.ndarray,
) -> dict[str, np.ndarray]:
    """A chunk's closure columns in table order: the kept start and how many closed (with
    several ``starts``), ``start_*``, ``q_*`` (rad), ``pose_*`` and ``closed``."""
    cols: dict[str, np.ndarray] = {}
    if starts > 1:
        cols["start"], cols["starts_closed"] = start, n_closed
    cols.update({f"start_{j}": start_q[:, j] for j in range(start_q.shape[1])})
    cols.update({f"q_{j}": Q[:, j] for j in range(Q.shape[1])})
    cols.update({f"pose_{j}": poses[:, j] for j in range(poses.shape[1])})
    cols["closed"] = closed
    return cols
