r"""The fast solver for the per-tick update: the barrier method of :mod:`.barrier` on the
internal-force coordinates z, with everything that depends on the grasp alone (the SVD of
G, the blocks' maps) computed once.

Per contact k with a normal force, two blocks: the ray :math:`f_{n,k} - f_{min} \ge 0`
and, with friction, the cone :math:`u f_{n,k} \ge \|(f_t/\mu, m_n/\gamma)\|`. With
:math:`f = G^+(-w) + E z` each block is :math:`y = P_b f - q_b = M_b z + m_b(w)`,
:math:`M_b = P_b E`. The objectives: :math:`\sum f_n = s^T G^+(-w) + (E^T s)^T z`
(s selects the normal components) or :math:`\|E z\|^2 = z^T z` (E is orthonormal).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mpcc.analysis.grasp_force.barrier import INFEASIBLE, OK, barrier_solve
from mpcc.analysis.grasp_force.errors import GraspForceError
from mpcc.analysis.grasp_force.loads import WrenchBox, load_vertices
from mpcc.analysis.grasp_force.problem import (
    GraspForceProblem,
    GraspForceSettings,
    decompose,
    friction_rows,
    load_part,
)
from mpcc.analysis.grasp_force.result import GraspForces, assemble, normal_selector
from mpcc.types import Matrix, Vector

REL_GAP = 1e-8
"""The barrier's bound on the relative suboptimality at which the fast solver stops."""


def _blocks(
    problem: GraspForceProblem, settings: GraspForceSettings
) -> tuple[Matrix, Matrix, Vector, Vector]:
    """P ``(n_b, 4, L)``, q ``(n_b, 4)``, kind ``(n_b,)``, size ``(n_b,)``."""
    L, u = problem.G.shape[1], settings.max_friction_usage
    P, q, kind, size = [], [], [], []
    for k, c in enumerate(problem.layouts):
        if not c.has_cone:
            raise GraspForceError(
                f"the fast solver takes unilateral contacts only; {problem.names[k]} is "
                "rigid (use the SOCP)"
            )
        o = problem.offsets[k]
        ray = np.zeros((4, L))
        ray[0, o + c.normal] = 1.0
        P.append(ray)
        q.append([settings.min_normal_force, 0.0, 0.0, 0.0])
        kind.append(0)
        size.append(1)
        idx, scale = friction_rows(problem, k)
        if idx:
            cone = np.zeros((4, L))
            cone[0, o + c.normal] = u
            for i, (r, s) in enumerate(zip(idx, scale, strict=True)):
                cone[1 + i, o + r] = 1.0 / s
            P.append(cone)
            q.append([0.0] * 4)
            kind.append(1)
            size.append(1 + len(idx))
    return np.array(P), np.array(q), np.array(kind, dtype=np.int64), np.array(size, np.int64)


@njit(cache=True, error_model="numpy")
def _tick(data, ints, W, work):  # type: ignore[no-untyped-def]
    """barrier_solve, then f = G⁺(-w_1) + E z, on the packed arrays of :func:`_pack`
    (three arguments: calling a compiled function costs per argument)."""
    nb, d, l, L = ints[0], ints[1], ints[2], ints[3]
    kind, size, n = ints[4 : 4 + nb], ints[4 + nb : 4 + 2 * nb], ints[1] + 1
    shapes = ((nb, 4, n), (nb, n, n), (nb, 4, l), (nb, 4), (d, d), (L, l), (L, d))
    o = 0
    M = data[o : o + nb * 4 * n].reshape(shapes[0])
    o += nb * 4 * n
    MJM = data[o : o + nb * n * n].reshape(shapes[1])
    o += nb * n * n
    PG = data[o : o + nb * 4 * l].reshape(shapes[2])
    o += nb * 4 * l
    q = data[o : o + nb * 4].reshape(shapes[3])
    o += nb * 4
    c, cw = data[o : o + d], data[o + d : o + d + l]
    o += d + l
    Q = data[o : o + d * d].reshape(shapes[4])
    o += d * d
    G_pinv = data[o : o + L * l].reshape(shapes[5])
    o += L * l
    E = data[o : o + L * d].reshape(shapes[6])
    o += L * d
    rel_gap, floor = data[o], data[o + 1]
    z, f, x = work[:d], work[d : d + L], work[d + L : d + L + n]
    o = d + L + n
    g, dx, xn, y, a = (
        work[o : o + n],
        work[o + n : o + 2 * n],
        work[o + 2 * n : o + 3 * n],
        work[o + 3 * n : o + 3 * n + 4],
        work[o + 3 * n + 4 : o + 4 * n + 4],
    )
    o += 4 * n + 4
    H = work[o : o + n * n].reshape((n, n))
    Lc = work[o + n * n : o + 2 * n * n].reshape((n, n))
    o += 2 * n * n
    off = work[o : o + W.shape[0] * nb * 4].reshape((W.shape[0], nb, 4))
    ws = (g, H, dx, xn, Lc, y, a)
    status, steps = barrier_solve(
        M, MJM, PG, q, kind, size, W, c, cw, Q, rel_gap, floor, z, off, x, ws
    )
    for i in range(L):
        acc = 0.0
        for k in range(l):
            acc -= G_pinv[i, k] * W[0, k]
        for k in range(d):
            acc += E[i, k] * z[k]
        f[i] = acc
    return status, steps


def _work_size(d: int, L: int, nb: int, n_loads: int) -> int:
    n = d + 1
    return d + L + n + 4 * n + 4 + 2 * n * n + n_loads * nb * 4


class FastGraspForce:
    """The compiled solver of one grasp, prepared once, solved per tick.

    Args:
        problem: The grasp (unilateral contacts only).
        settings: Usage margin, least normal force, objective.
    """

    def __init__(self, problem: GraspForceProblem, settings: GraspForceSettings | None = None):
        self.problem, self.settings = problem, settings or GraspForceSettings()
        self.dec = dec = decompose(problem.G)
        if dec.E.shape[1] == 0:
            raise GraspForceError("this grasp has no internal force to optimise (null G = 0)")
        P, self.q, self.kind, self.size = _blocks(problem, self.settings)
        M = np.einsum("bil,ld->bid", P, dec.E)
        s_col = np.zeros((M.shape[0], 4, 1))
        s_col[:, 0, 0] = 1.0  # phase I's s adds to y_0
        self.M = np.ascontiguousarray(np.concatenate([M, s_col], axis=2))
        J = np.diag([1.0, -1.0, -1.0, -1.0])
        self.MJM = np.ascontiguousarray(np.einsum("bik,ij,bjm->bkm", self.M, J, self.M))
        self.PG = np.ascontiguousarray(np.einsum("bil,lk->bik", P, dec.G_pinv))
        sel = normal_selector(problem)
        d = dec.E.shape[1]
        if self.settings.objective == "normal_sum":
            self.c, self.cw, self.Q = dec.E.T @ sel, -(sel @ dec.G_pinv), np.zeros((d, d))
            self.floor = max(np.count_nonzero(sel) * self.settings.min_normal_force, 1e-6)
        else:
            self.c, self.cw, self.Q = np.zeros(d), np.zeros(problem.G.shape[0]), 2.0 * np.eye(d)
            self.floor = 1e-6
        self.G_pinv, self.E = dec.G_pinv, dec.E
        parts = (self.M, self.MJM, self.PG, self.q, self.c, self.cw, self.Q, self.G_pinv, self.E)
        self._data = np.concatenate([*(a.ravel() for a in parts), [REL_GAP, self.floor]])
        L, nb = problem.G.shape[1], self.M.shape[0]
        self._ints = np.array([nb, d, problem.G.shape[0], L, *self.kind, *self.size], np.int64)
        self._n_loads = 0
        self._reserve(1)
        self.steps = 0

    def _reserve(self, n_loads: int) -> None:
        """Scratch for n_loads loads; z and f are views of it."""
        d, L, nb = self.E.shape[1], self.E.shape[0], self.M.shape[0]
        self._work = np.zeros(_work_size(d, L, nb, n_loads))
        self._n_loads = n_loads
        self.z, self.f = self._work[:d], self._work[d : d + L]

    def forces(self, W: Matrix) -> tuple[int, Vector]:
        """The per-tick call: the optimal contact forces for the loads W ``(n_v, l)``
        (the first is the nominal one), unchecked. Returns (status, f ``(L,)``), status
        0 optimal, 1 infeasible, 2 not converged; f is a buffer the next call overwrites."""
        if W.shape[0] > self._n_loads:
            self._reserve(W.shape[0])
        status, self.steps = _tick(self._data, self._ints, W, self._work)
        return int(status), self.f

    def solve(self, load: Vector | WrenchBox) -> GraspForces | None:
        """The optimal forces for ``load`` (checked), or None when it cannot be held.

        Raises:
            GraspForceError: the method did not converge in its step budget.
        """
        w0, verts = load_vertices(load)
        parts = np.array([load_part(self.problem, self.dec, w) for w in (w0, *verts)])
        W = np.ascontiguousarray(np.vstack([w0, verts]))
        status, _ = self.forces(W)
        if status == INFEASIBLE:
            return None
        if status != OK:
            raise GraspForceError(
                f"the fast grasp-force solver did not converge ({self.steps} steps)"
            )
        return assemble(
            self.problem, self.dec, parts, self.z.copy(), self.settings.objective, "fast"
        )
