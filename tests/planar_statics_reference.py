r"""Nonlinear static equilibrium of the loaded closed chain, by a route independent of
MuJoCo and Pinocchio (plain planar kinematics in NumPy), to check what the simulation
settles to, at loads where the linear prediction no longer holds.

Unknowns z = [θ; x, y, ψ] (joint angles, object pose). The grasp constraints c(z) = 0 per
contact type: the tip on the contact point (``point_with_friction``: 2 rows), plus the tip's
angle relative to the object (``rigid``: 3 rows), or only the tip's offset along the contact
normal (``frictionless``: 1 row, the tip slides along the tangent). The servo's energy is
½ dθᵀ K_j dθ; constant world-axis loads F_p at the object's origin and the virtual objects'
points add −F_p·(x_p − x_p(0)). An equilibrium solves the Lagrange conditions

.. math:: K dθ − \sum_p J_p^T F_p + A(z)^T \lambda = 0, \qquad c(z) = 0,

found by Newton's method (central-difference Jacobian, step halving) with the load
ramped up from zero in steps, so the answer is the equilibrium reached by loading slowly
from θ(0).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np

from mpcc.linalg import null_space, sym
from mpcc.scenario.schema import Scenario
from mpcc.simulation.config import SimulationError
from mpcc.types import Matrix, Vector


def _perp(v: np.ndarray) -> np.ndarray:
    return np.array([-v[..., 1], v[..., 0]]).T


class PlanarChain:
    """Positions, angles and their Jacobians for a planar scenario, ``z = [θ; x, y, ψ]``."""

    def __init__(self, scenario: Scenario, q0: Vector) -> None:
        self.sc = scenario
        self.m = len(q0)
        self.z0 = np.concatenate([q0, scenario.object.pose])
        self._first = np.cumsum([0] + [len(a.links) for a in scenario.arms])

    def arm_points(self, z: Vector, arm: int) -> tuple[np.ndarray, np.ndarray]:
        """Joint and tip positions ``(n + 1, 2)`` and link angles ``(n,)`` of an arm."""
        a = self.sc.arms[arm]
        q = z[self._first[arm] : self._first[arm + 1]]
        phi = a.base[2] + np.cumsum(q)
        steps = np.array(
            [
                [L.length * np.cos(p), L.length * np.sin(p)]
                for L, p in zip(a.links, phi, strict=True)
            ]
        )
        pts = np.vstack([np.array(a.base[:2]), np.array(a.base[:2]) + np.cumsum(steps, axis=0)])
        return pts, phi

    def link_point(
        self, z: Vector, arm: int, link: int, offset: float
    ) -> tuple[Vector, float, Matrix]:
        """Position, angle and Jacobian ``(3, m + 3)`` of a point on link ``link`` (1-based)."""
        pts, phi = self.arm_points(z, arm)
        p = pts[link - 1] + offset * np.array([np.cos(phi[link - 1]), np.sin(phi[link - 1])])
        J = np.zeros((3, self.m + 3))
        cols = np.arange(self._first[arm], self._first[arm] + link)
        J[:2, cols] = _perp(p - pts[:link]).T
        J[2, cols] = 1.0
        return p, float(phi[link - 1]), J

    def object_point(self, z: Vector, r: Vector) -> tuple[Vector, Matrix]:
        """World position and Jacobian ``(2, m + 3)`` of object-frame point ``r``."""
        psi = z[-1]
        R = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
        p = z[self.m : self.m + 2] + R @ r
        J = np.zeros((2, self.m + 3))
        J[:, self.m : self.m + 2] = np.eye(2)
        J[:, -1] = _perp(R @ r)
        return p, J

    def constraints(self, z: Vector) -> tuple[Vector, Matrix]:
        """c(z) and A = ∂c/∂z for every grasp."""
        names = self.sc.arm_names
        rows: list[Vector] = []
        jac: list[Matrix] = []
        for g in self.sc.grasps:
            k = names.index(g.arm)
            n = len(self.sc.arms[k].links)
            tip, tip_angle, Jt = self.link_point(z, k, n, self.sc.arms[k].links[-1].length)
            c, Jc = self.object_point(z, np.array(g.point))
            gap, Jg = tip - c, Jt[:2] - Jc
            if g.contact == "frictionless":
                psi = z[-1]
                R = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
                nrm = R @ np.array(g.normal)
                dn = np.zeros(self.m + 3)
                dn[-1] = 1.0
                rows.append(np.array([nrm @ gap]))
                jac.append((nrm @ Jg + (_perp(nrm) @ gap) * dn)[None, :])
                continue
            rows.append(gap)
            jac.append(Jg)
            if g.contact == "rigid":
                z0_tip = self.link_point(self.z0, k, n, self.sc.arms[k].links[-1].length)[1]
                rel0 = z0_tip - self.z0[-1]
                dpsi = np.zeros(self.m + 3)
                dpsi[-1] = 1.0
                rows.append(np.array([tip_angle - z[-1] - rel0]))
                jac.append((Jt[2] - dpsi)[None, :])
        return np.concatenate(rows), np.vstack(jac)


def _newton(f: Callable[[Vector], Vector], x: Vector, iters: int = 50) -> Vector | None:
    """Newton's method with a central-difference Jacobian and step halving."""
    r = f(x)
    for _ in range(iters):
        if np.abs(r).max() < 1e-12 * max(1.0, float(np.abs(x).max())):
            return x
        h = 1e-7
        J = np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(x.size)])
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        t = 1.0
        while t > 1e-4:
            r_new = f(x + t * step)
            if np.linalg.norm(r_new) < np.linalg.norm(r):
                break
            t *= 0.5
        x, r = x + t * step, r_new
    return x if np.abs(r).max() < 1e-9 * max(1.0, float(np.abs(x).max())) else None


class _Loaded:
    """The Lagrange conditions of the loaded chain, x = [z; λ], at load factor s."""

    def __init__(
        self,
        scenario: Scenario,
        q0: Vector,
        K_j: Matrix,
        loads: dict[str, tuple[float, float, float]],
    ) -> None:
        self.chain = PlanarChain(scenario, q0)
        self.K = np.asarray(K_j, dtype=float)
        self.loads = loads
        self.vos = {v.name: v for v in scenario.virtual_objects}
        self.arm_index = {a.name: i for i, a in enumerate(scenario.arms)}
        self.nz = self.chain.m + 3

    def generalized_load(self, z: Vector) -> Vector:
        """Σ_p J_pᵀ F_p, ``(m + 3,)``."""
        m = self.chain.m
        f = np.zeros(m + 3)
        for name, w in self.loads.items():
            if name == "object":
                f[m:] += np.asarray(w)
            else:
                v = self.vos[name]
                J = self.chain.link_point(z, self.arm_index[v.arm], v.link, v.offset)[2]
                f += J.T @ np.asarray(w)
        return f

    def kkt(self, x: Vector, s: float) -> Vector:
        m, z, lam = self.chain.m, x[: self.nz], x[self.nz :]
        c, A = self.chain.constraints(z)
        grad = np.zeros(self.nz)
        grad[:m] = self.K @ (z[:m] - self.chain.z0[:m])
        return np.concatenate([grad - s * self.generalized_load(z) + A.T @ lam, c])

    def min_tangent_stiffness(self, x: Vector, s: float) -> float:
        """Smallest eigenvalue of the tangent stiffness on the allowed motions, relative to
        the largest (< 0: unstable; ≈ 0: a free mode)."""
        h = 1e-7
        H = np.column_stack(
            [
                (self.kkt(x + h * e, s) - self.kkt(x - h * e, s))[: self.nz] / (2 * h)
                for e in np.eye(x.size)[: self.nz]
            ]
        )
        N = null_space(self.chain.constraints(x[: self.nz])[1])
        w = np.linalg.eigvalsh(sym(N.T @ H @ N))
        return float(w.min()) / max(float(np.abs(w).max()), 1e-300)


def static_equilibrium(
    scenario: Scenario,
    q0: Vector,
    K_j: Matrix,
    loads: dict[str, tuple[float, float, float]],
    steps: int = 20,
) -> Vector:
    """The equilibrium z = [θ; x, y, ψ] under ``loads`` (world wrenches), loaded in ``steps``.

    Raises:
        SimulationError: Newton's method fails to converge at some load step (beyond a
            limit point, see :func:`limit_load_factor`).
    """
    p = _Loaded(scenario, q0, K_j, loads)
    x = np.concatenate([p.chain.z0, np.zeros(p.chain.constraints(p.chain.z0)[0].size)])
    for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
        nxt = _newton(partial(p.kkt, s=float(s)), x)
        if nxt is None:
            raise SimulationError(
                f"no static equilibrium found at {s:.0%} of the load", field="statics"
            )
        x = nxt
    return x[: p.nz]


def limit_load_factor(
    scenario: Scenario,
    q0: Vector,
    K_j: Matrix,
    loads: dict[str, tuple[float, float, float]],
    s_max: float = 1.0,
    steps: int = 40,
) -> float | None:
    """The load factor at which slow loading loses a stable equilibrium (a limit point).

    The loads are scaled by s from 0 to ``s_max``; at each step the equilibrium is followed
    and its tangent stiffness checked. Past the first s where Newton's method fails or the
    tangent stiffness gets a negative eigenvalue (below −1e-7 of the largest; zero, a free
    mode of a singular K_j, counts as neutral), the limit is bisected to 0.1 % of
    ``s_max``.

    Returns:
        The critical factor s (the critical load is s × loads), or None if the equilibrium
        stays stable up to ``s_max``.
    """
    p = _Loaded(scenario, q0, K_j, loads)
    x = np.concatenate([p.chain.z0, np.zeros(p.chain.constraints(p.chain.z0)[0].size)])

    def stable_at(s: float, start: Vector) -> Vector | None:
        nxt = _newton(lambda x: p.kkt(x, s), start)
        if nxt is None or p.min_tangent_stiffness(nxt, s) < -1e-7:
            return None
        return nxt

    good = 0.0
    for s in np.linspace(0.0, s_max, steps + 1)[1:]:
        nxt = stable_at(float(s), x)
        if nxt is None:
            lo, hi = good, float(s)
            while hi - lo > 1e-3 * s_max:
                mid = 0.5 * (lo + hi)
                trial = stable_at(mid, x)
                if trial is None:
                    hi = mid
                else:
                    lo, x = mid, trial
            return lo
        x, good = nxt, float(s)
    return None
