r"""Method ``load-aware``: K_j whose *tangent* compliance under the declared load is C*.

A load changes the stiffness the chain shows: at the loaded equilibrium the tangent
stiffness on the allowed motions is :math:`N^T(\mathrm{blkdiag}(K_j, 0) + K_{geo})N`, with
:math:`K_{geo}` the geometric stiffness of the loads and the contact forces
(:mod:`mpcc.analysis.statics`).

At a candidate equilibrium (z, λ) the wanted stiffness is explicit: build the ``exact``
target :math:`K_s^*` there (C* at the controlled points, posture and internal stiffness
as in ``exact``) in the allowed joint motions Q and subtract the geometric part,
:math:`Q^T K_j Q = K_s^* - T^T K_{geo}(z, \lambda) T` (computed in closed form without
the bases, :class:`_ClosedForm`). The equilibrium conditions with that K_j(z, λ) are a
square nonlinear system in (z, λ) alone, solved by Newton's method with Broyden's updates
of a structured Jacobian (the KKT matrix plus ∂K/∂z · (θ − θ_r), by forward differences in
one stacked evaluation, and ∂K/∂λ · (θ − θ_r), exact), Powell's hybrid method (scipy
``root``) where that diverges, first for the full load from the unloaded reference and the
contact forces that hold the load there, and, if that fails, along a ramp of the load
from zero, each step starting from the previous equilibrium (a plain fixed-point
iteration on K_j converged too slowly past a few newtons). The tangent compliance at the
final equilibrium then equals C*. If the geometric part exceeds the target along some
motion, K_j is not positive definite (the servo would have to push back with negative
stiffness) and a warning says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack
from scipy.optimize import root

from mpcc.analysis.motions import motions_from_null_space
from mpcc.analysis.spatial_statics import SpatialLoad, load_acts, statics_for
from mpcc.analysis.statics_base import Equilibrium, StaticsBase
from mpcc.errors import MethodError
from mpcc.linalg import RANK_RTOL, null_space, sym
from mpcc.methods.base import Method, Problem, Synthesis
from mpcc.methods.exact import ExactMethod
from mpcc.types import Matrix, Tensor3

ACCEPT_RESIDUAL = 1e-9
"""A load step's solution is accepted when its largest (scaled) residual is at most this."""
ROUND_OFF_RESIDUAL = 1e-12
"""... also when MINPACK reports no progress, if the residual is at most this."""
NEWTON_RESIDUAL = 1e-13
"""A load step's Newton iteration stops when its largest (scaled) residual is at most this
(or at most ``ROUND_OFF_RESIDUAL`` when it stops decreasing) ..."""
NEWTON_REFRESH = 1e-4
"""... takes K's derivatives anew once, at the first iterate after its residual is below
this (Broyden's updates of the first ones converge only superlinearly), where the statics
evaluates a stack of points at once (``StaticsBase.stacked``) ..."""
NEWTON_ITERATIONS = 40
"""... and gives up (for Powell's hybrid method) after this many iterations ..."""
NEWTON_DIVERGENCE = 10.0
"""... or when its residual exceeds this many times the smallest so far."""
FD_STEP = 1e-7
"""Relative step of the forward differences of K(z, λ) in the step Jacobian."""
TANGENT_WARNING = 1e-6
"""Warn when the tangent compliance misses C* by more than this (relative Frobenius)."""


class LoadAwareMethod(Method):
    """Realise C* as the tangent compliance at the equilibrium under the declared load.

    Args:
        posture_stiffness: As in ``exact``, N·m/rad.
        internal_stiffness: As in ``exact``, N·m/rad.
    """

    name: ClassVar[str] = "load-aware"
    summary: ClassVar[str] = "exact at the loaded equilibrium, geometric stiffness included"

    def __init__(
        self,
        posture_stiffness: float | None = None,
        internal_stiffness: float | None = None,
        rtol: float = RANK_RTOL,
    ) -> None:
        self.exact = ExactMethod(posture_stiffness, internal_stiffness, rtol)
        self.rtol = rtol

    def synthesize(self, problem: Problem) -> Synthesis:
        if problem.system is None or problem.q is None or problem.load is None:
            raise MethodError("needs the system, its posture and a declared load", field="method")
        if not load_acts(problem.load):
            what = (
                "a declared load or gravity (scenario keys 'load', 'gravity')"
                if isinstance(problem.load, SpatialLoad)
                else "a declared load (scenario key 'load')"
            )
            raise MethodError(f"load-aware synthesis needs {what}", field="load")
        system, q, load = problem.system, problem.q, problem.load
        closed = self._closed_form(problem)
        unloaded = statics_for(system, q, np.zeros((q.size, q.size)), load)
        z, lam = unloaded.z_ref.copy(), None
        K: Matrix | None = None  # exact's K_j: the closed form without load at the reference,
        if closed is not None:  # else exact's way
            n = z.size
            C, P = unloaded.constraint_jacobians(z[None]), unloaded.point_maps(z[None])
            out = closed.stiffness(C, P, np.zeros((1, n, n)))
            K = None if out is None else out[0][0]
        K = self.exact.synthesize(problem).K_j if K is None else K
        unloaded = unloaded.with_stiffness(K)
        done, step, total = 0.0, 1.0, 0
        info: dict[str, Any] = {}
        while done < 1.0:
            target = min(1.0, done + step)
            result = self._solve_step(problem, unloaded.with_stiffness(K), target, z, lam, closed)
            if result is None:
                step /= 2
                if step < 1e-3:
                    raise MethodError(
                        f"no stiffness found that holds the declared load with the tangent "
                        f"compliance C* (the load ramp stops at {100 * done:.3g} % of it)",
                        field="load",
                    )
                continue
            K, eq, info, n, C_tan = result
            total += n
            z, lam, done = eq.z, eq.contact_forces, target
            step = min(2 * step, 1.0)
        # the last step's (z, λ) is the equilibrium of K under the full load (its residual is
        # at round-off, and the step checked its stability): no statics solve again
        statics = unloaded.with_stiffness(K)
        err = float(np.linalg.norm(C_tan - problem.C_star) / np.linalg.norm(problem.C_star))
        warnings = statics.contact_warnings(eq)
        if err > TANGENT_WARNING:
            warnings.append(
                f"the tangent compliance at the loaded equilibrium misses C* by {100 * err:.3g} % "
                "(relative Frobenius error): declared moments are not conservative in 3-D, and "
                "a symmetric K_j cancels only the symmetric part of their geometric stiffness"
            )
        if np.linalg.eigvalsh(K).min() <= 0:
            warnings.append(
                "the load's geometric stiffness exceeds what C* asks along some motion: "
                "K_j is not positive definite (unstable without the load)"
            )
        info.update(
            residual_evaluations=total,
            contacts=statics.contact_report(eq),
            tangent_relative_error=err,
            equilibrium_q=eq.q.tolist(),
            equilibrium_object_pose=_pose_vector(eq, system.task.dim),
            max_joint_deflection_rad=float(np.abs(eq.q - q).max()),
        )
        return Synthesis(self.name, K, None, info, warnings)

    def _solve_step(
        self,
        problem: Problem,
        statics: StaticsBase,
        factor: float,
        z: Matrix,
        lam: Matrix | None,
        closed: _ClosedForm | None,
    ) -> tuple[Matrix, Equilibrium, dict[str, Any], int, Matrix] | None:
        """K_j whose tangent compliance is C* under ``factor`` times the load, from the
        statics of the previous step's K_j under the full load.

        The unknowns are the loaded equilibrium (z, λ) alone: at a candidate (z, λ) the
        stiffness is explicit, K(z, λ) = lift(K_s*(z) − Tᵀ K_geo(z, λ) T), and the
        equilibrium conditions with that K form a square nonlinear system, solved from the
        previous load step (from the reference and
        :meth:`~StaticsBase.reference_contact_forces` when ``lam`` is None) by Newton's
        method with Broyden's updates (:func:`_broyden`), and where that diverges by
        Powell's hybrid method (scipy ``root``) from the same start, both with the Jacobian
        :meth:`_StepSystem.jacobian`; None when both fail or the equilibrium is unstable.
        Returns K, the equilibrium, the facts of the last update, the number of evaluations
        of K(z, λ) and the tangent compliance there. ``closed``: K in closed form, where it
        applies (:class:`_ClosedForm`).
        """
        part = statics.scaled(factor)
        m3 = len(z)
        if lam is None:  # from the unloaded reference: the forces that hold the load there
            lam = part.reference_contact_forces()
        system_ = _StepSystem(self, problem, part, self._scale(statics.K_j), closed)
        x0 = np.concatenate([z, lam])
        x, iterations = _broyden(system_, x0)
        if x is None:  # Powell's hybrid method from the start, differencing afresh
            system_._dK = system_._dKl = None
            sol = root(
                system_.residual, x0, jac=system_.jacobian, method="hybr", options={"xtol": 1e-11}
            )
            res = float(np.abs(system_.residual(sol.x)).max())
            # MINPACK reports "no progress" when it starts at the root (an unloaded posture
            # under gravity compensation): accept a residual at round-off level too
            if not (sol.success or res <= ROUND_OFF_RESIDUAL) or res > ACCEPT_RESIDUAL:
                return None
            x, iterations = sol.x, iterations + int(sol.nfev)
        system_.residual(x)
        K_new = system_.K
        eq = part.equilibrium(x[:m3], x[m3:], iterations)
        try:  # raises where the equilibrium is unstable (as is_stable)
            C_tan = part.with_stiffness(K_new).tangent_compliance(eq)
        except MethodError:
            return None
        return K_new, eq, system_.info(), system_.evaluations, C_tan

    def _closed_form(self, problem: Problem) -> _ClosedForm | None:
        """K(z, λ) in closed form for ``problem``, None unless C* is positive definite
        (``exact`` then says why it cannot)."""
        exact = self.exact
        if np.linalg.eigvalsh(problem.C_star).min() <= 0:
            return None
        return _ClosedForm(
            problem.C_star,
            problem.mats.n_joints,
            exact.posture_stiffness,
            exact.internal_stiffness,
            self.rtol,
        )

    @staticmethod
    def _scale(K: Matrix) -> float:
        return max(1.0, float(np.abs(K).max()))


@dataclass
class _Frame:
    """The z-dependent part of the closed form at a stack of b points.

    Attributes:
        N: A basis of null(C_z) ``(b, n, d)``.
        E: N N_θ⁺ ``(b, n, m)``.
        B: P E ``(b, nl, m)``.
        R: B⁺B ``(b, m, m)``.
        log_det: log det BBᵀ ``(b,)``.
        pinv: C_z⁺ ``(b, n, L)`` (where decomposed).
    """

    N: Tensor3
    E: Tensor3
    B: Tensor3
    R: Tensor3 = field(default_factory=lambda: np.zeros((0, 0, 0)))
    log_det: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pinv: Tensor3 = field(default_factory=lambda: np.zeros((0, 0, 0)))

    def join(self, other: _Frame) -> _Frame:
        """These points followed by ``other``'s."""
        return _Frame(
            *(
                np.concatenate([a, b])
                for a, b in (
                    (self.N, other.N),
                    (self.E, other.E),
                    (self.B, other.B),
                    (self.R, other.R),
                    (self.log_det, other.log_det),
                )
            )
        )


class _ClosedForm:
    r"""K(z, λ) of :meth:`_StepSystem._stiffness` without the bases of ``exact``, for the
    realisable case, on stacks of points.

    With E = N N_θ⁺ ``(n, m)`` (the z-motion of each allowed joint motion, zero on the
    internal directions), Π = N_θ N_θ⁺ (the allowed joint motions' projector), B = P E
    ``(nl, m)`` (= M Qᵀ) and R = B⁺B, ``exact``'s target and the lift are

    .. math:: K = B^T C^{*-1} B - E^T K_{geo} E + k_p(\Pi - R) + k_{int}(I - \Pi),

    since :math:`Q V_1 X^{-1} V_1^T Q^T = B^T C^{*-1} B`, :math:`Q V_2 V_2^T Q^T = \Pi - R`,
    :math:`Q T^T K_{geo} T Q^T = E^T K_{geo} E` and the task scale
    :math:`(\prod_i\kappa_i)^{1/nl} = (\prod_i s_i(B)^2/\det C^*)^{1/nl}`. Two SVDs and
    one solve instead of ``exact``'s three SVDs, two eigenvalue problems and bases (the
    same K to round-off: tested). The same rank decisions as ``null_space`` and ``exact``
    (relative tolerance ``rtol``); :meth:`stiffness` returns None where they differ from
    the realisable case with a full-rank constraint, and the caller takes ``exact``'s way.

    Args:
        C_star: C* ``(nl, nl)``, positive definite.
        m: Number of joints.
        posture_stiffness: k_p (N·m/rad), None for the task scale.
        internal_stiffness: k_int (N·m/rad), None for the task scale.
        rtol: The rank tolerance.
    """

    def __init__(
        self,
        C_star: Matrix,
        m: int,
        posture_stiffness: float | None,
        internal_stiffness: float | None,
        rtol: float,
    ) -> None:
        self.W = sym(np.asarray(np.linalg.inv(C_star), dtype=float))
        self.log_det = float(np.linalg.slogdet(C_star)[1])
        self.nl, self.m = C_star.shape[0], m
        self.k_p, self.k_int, self.rtol = posture_stiffness, internal_stiffness, rtol
        self.I = np.eye(m)

    def _frame(self, C: Tensor3, P: Tensor3, with_pinv: bool = False) -> _Frame | None:
        """E, B, R and log det BBᵀ at each point (with the rank decisions; ``with_pinv``:
        C_z⁺ too), or None where the closed form does not apply."""
        L, rtol = C.shape[1], self.rtol
        svd = _svds(C, full=True)
        if svd is None or not (svd[1][:, -1] > rtol * svd[1][:, 0]).all():  # rank C_z < L
            return None
        u, s, vt = svd
        N = vt[:, L:].swapaxes(1, 2)  # null(C_z) (b, n, d)
        frame = self._lift(N, P)
        if frame is None:
            return None
        B = frame.B
        svd = _svds(B, full=False)
        if svd is None or svd[1].shape[1] < self.nl:
            return None
        _, sb, vbt = svd
        if not (sb[:, -1] > rtol * sb[:, 0]).all():  # rank P N < nl
            return None
        frame.R = vbt.swapaxes(1, 2) @ vbt
        frame.log_det = 2.0 * np.log(sb).sum(axis=1)
        if with_pinv:  # C_z⁺ = V_L Σ⁻¹ Uᵀ, for points near these (:meth:`_frame_near`)
            frame.pinv = (vt[:, :L].swapaxes(1, 2) / s[:, None]) @ u.swapaxes(1, 2)
        return frame

    def _frame_near(self, base: _Frame, dC: Tensor3, P: Tensor3) -> _Frame | None:
        """The same at points C_z = C_z,0 + ΔC_z near one point ``base`` (forward differences):
        the null space follows the base's to first order, N = N_0 − C_z,0⁺ ΔC_z N_0 (exact
        to O(ΔC²), no decomposition), and R and det BBᵀ come from BBᵀ; the ranks are the
        base's."""
        N0 = base.N[0]
        frame = self._lift(N0 - base.pinv[0] @ dC @ N0, P)
        if frame is None:
            return None
        B = frame.B
        BBt = B @ B.swapaxes(1, 2)
        try:
            frame.R = B.swapaxes(1, 2) @ np.linalg.solve(BBt, B)
        except np.linalg.LinAlgError:
            return None
        frame.log_det = np.linalg.slogdet(BBt)[1]
        return frame

    def _lift(self, N: Tensor3, P: Tensor3) -> _Frame | None:
        """E = N N_θ⁺ and B = P E from a basis N ``(b, n, d)`` of null(C_z)."""
        NtT = N[:, : self.m].swapaxes(1, 2)
        X = _spd_solves(NtT @ N[:, : self.m], NtT)  # N_θ⁺
        if X is None:
            return None
        E = N @ X
        return _Frame(N=N, E=E, B=P @ E)

    def stiffness(
        self, C: Tensor3, P: Tensor3, G: Tensor3, near: bool = False
    ) -> tuple[Tensor3, _Frame] | None:
        """K ``(b, m, m)`` from stacked C_z ``(b, L, n)``, P ``(b, nl, n)`` and K_geo
        ``(b, n, n)``; None if a point is not realisable or the constraint rank-deficient.
        ``near``: rows 1, 2, ... are forward differences of row 0 (:meth:`_frame_near`)."""
        frame = self._frame(C[:1], P[:1], with_pinv=True) if near else self._frame(C, P)
        if frame is None:
            return None
        if near and len(C) > 1:
            rest = self._frame_near(frame, C[1:] - C[:1], P[1:])
            if rest is None:
                return None
            frame = frame.join(rest)
        scale = np.exp((frame.log_det - self.log_det) / self.nl)[:, None, None]  # task scale
        E, B = frame.E, frame.B
        K = B.swapaxes(1, 2) @ self.W @ B - E.swapaxes(1, 2) @ G @ E
        if self.k_p is None and self.k_int is None:  # k_p = k_int: k (Π − R) + k (I − Π)
            K += scale * (self.I - frame.R)
        else:
            k_p = scale if self.k_p is None else self.k_p
            k_int = scale if self.k_int is None else self.k_int
            K += k_p * (E[:, : self.m] - frame.R) + k_int * (self.I - E[:, : self.m])
        return np.asarray(0.5 * (K + K.swapaxes(1, 2))), frame

    def details(self, frame: _Frame, G: Matrix) -> dict[str, Any]:
        """What ``exact`` reports of its construction at the first point of ``frame`` (with
        K_geo ``(n, n)`` there), the stiffnesses used and the geometric-to-target ratio
        max|eig G_s| / min eig K_s*."""
        E, B, R = frame.E[0], frame.B[0], frame.R[0]
        scale = float(np.exp((frame.log_det[0] - self.log_det) / self.nl))
        k_p = scale if self.k_p is None else self.k_p
        k_int = scale if self.k_int is None else self.k_int
        Pi = E[: self.m]
        target = B.T @ self.W @ B + k_p * (Pi - R)  # Q K_s* Qᵀ: eig K_s* and zeros
        shift = float(np.abs(target).sum()) + 1.0  # above eig K_s*, on the internal directions
        lowest = np.linalg.eigvalsh(target + shift * (self.I - Pi)).min()
        geometric = np.abs(np.linalg.eigvalsh(sym(E.T @ G @ E))).max()  # eig G_s and zeros
        return {
            "free_motions": frame.N.shape[2],
            "controlled_coordinates": self.nl,
            "rank_PN": self.nl,
            "realisable": True,
            "rank_rtol": self.rtol,
            "solver": "closed form",
            "posture_stiffness": float(k_p),
            "internal_stiffness": float(k_int),
            "geometric_to_target_ratio": float(geometric / lowest),
        }


def _svds(a: Tensor3, full: bool) -> tuple[Tensor3, Matrix, Tensor3] | None:
    """U, the singular values ``(b, k)`` and Vᵀ of each matrix of a stack ``(b, r, c)``,
    None if LAPACK fails. One matrix goes to LAPACK's gesdd directly (a third of NumPy's
    per-call cost at these sizes), a stack to NumPy's stacked call."""
    if len(a) == 1:
        u, s, vt, info = lapack.dgesdd(a[0], full_matrices=int(full))
        return (u[None], s[None], vt[None]) if info == 0 else None
    try:
        u, s, vt = np.linalg.svd(a, full_matrices=full)
    except np.linalg.LinAlgError:
        return None
    return u, s, vt


def _spd_solves(A: Tensor3, B: Tensor3) -> Tensor3 | None:
    """A⁻¹B for a stack of symmetric positive-definite A ``(b, d, d)``, None if one is not
    (as :func:`_svds`: one system to LAPACK's posv directly, a stack to NumPy)."""
    if len(A) == 1:
        _, x, info = lapack.dposv(A[0], B[0])
        return x[None] if info == 0 else None
    try:
        return np.asarray(np.linalg.solve(A, B))
    except np.linalg.LinAlgError:
        return None


class _StepSystem:
    """The square system of one load step, F(z, λ) = [∇L(z, λ; K(z, λ)) / s; c(z)], and an
    approximate Jacobian; every quantity of one point x = [z; λ] is computed once."""

    def __init__(
        self,
        method: LoadAwareMethod,
        problem: Problem,
        statics: StaticsBase,
        scale: float,
        closed: _ClosedForm | None,
    ) -> None:
        self.method, self.problem, self.statics, self.scale = method, problem, statics, scale
        self.closed = closed
        self.m, self.n = statics.m, statics.z_ref.size
        self._x: np.ndarray | None = None
        self._key = b""
        self._dK: np.ndarray | None = None
        self._dKl: np.ndarray | None = None
        self._frame: _Frame | None = None
        self.evaluations = 0
        """Evaluations of K(z, λ) (residuals and Jacobian differences)."""

    def _stiffnesses(
        self, Z: np.ndarray, lam: np.ndarray, near: bool = False
    ) -> tuple[Tensor3, Tensor3, Tensor3, _Frame | None]:
        """K(z, λ) ``(b, m, m)``, C_z ``(b, L, n)``, K_geo ``(b, n, n)`` and the closed
        form's :class:`_Frame` (else None) at each row of ``Z`` ``(b, n)``: one stacked
        evaluation (the statics' and the closed form's vectorised paths; ``near``: rows 1,
        2, ... are forward differences of row 0), ``exact``'s construction point by point
        where the closed form does not apply."""
        st = self.statics
        C, G = st.constraint_jacobians(Z), st.geometric_hessians(Z, lam)
        out = None if self.closed is None else self.closed.stiffness(C, st.point_maps(Z), G, near)
        self.evaluations += len(Z)
        if out is None:
            K = [self._exact_stiffness(z, c, g)[0] for z, c, g in zip(Z, C, G, strict=True)]
            return np.array(K), C, G, None
        return out[0], C, G, out[1]

    def _exact_stiffness(
        self, z: np.ndarray, C: Matrix, G: Matrix
    ) -> tuple[Matrix, dict[str, Any]]:
        """K(z, λ) built with ``exact``'s bases at z, and the parts of the update."""
        m, exact = self.m, self.method.exact
        N = null_space(C, self.method.rtol)
        motions, T = motions_from_null_space(N, self.statics.point_map(z), m)
        X, V1, V2, info = exact.task_compliance(self.problem, motions)
        K_target, k_p, k_int = exact.generalized_stiffness(X, V1, V2)
        G_s = sym(T.T @ G @ T)
        K = motions.lift(K_target - G_s, k_int)
        return K, dict(K_target=K_target, G_s=G_s, k_p=k_p, k_int=k_int, info=info)

    def _evaluate(self, x: np.ndarray, differences: bool = False, refresh: bool = False) -> None:
        """Everything at x = [z; λ], and (``differences``, when not yet taken or to
        ``refresh`` them, and θ ≠ θ_r) ∂K/∂z by forward differences in the same stacked
        evaluation and ∂K/∂λ (exact: K is affine in λ)."""
        key = x.tobytes()
        if key == self._key and (not differences or (self._dK is not None and not refresh)):
            return
        st, m, n = self.statics, self.m, self.n
        z, lam = x[:n], x[n:]
        d = z[:m] - st.q_ref
        take = differences and (self._dK is None or refresh) and bool(np.any(d))
        if key == self._key and not take:
            return
        Z, h = z[None], FD_STEP * np.maximum(1.0, np.abs(z))
        if take:
            Z = np.concatenate([Z, z + np.diag(h)])
        Ks, Cs, Gs, frame = self._stiffnesses(Z, lam, near=take)
        c = st.constraints(Z[:1]) if len(Z) == 1 else st.constraints(Z)[:1]  # Z's geometry
        K, C, G = Ks[0], Cs[0], Gs[0]
        if take:
            self._dK = (Ks[1:] - K) / h[:, None, None]
            self._dKl = None
            if frame is not None:  # ∂K/∂λ_k = −sym(Eᵀ ∂K_geo/∂λ_k E), K_geo affine in λ
                E = frame.E
                L = lam.size
                Gl = st.geometric_hessians(z[None], np.concatenate([np.zeros((1, L)), np.eye(L)]))
                Gl = Gl[1:] - Gl[0]
                Gl = E[0].T @ (Gl + Gl.swapaxes(1, 2)) @ E[0]
                self._dKl = -0.5 * Gl
        g = st.energy_gradient(z) + C.T @ lam  # with the statics' own K_j ...
        g[:m] += (K - st.K_j) @ d  # ... corrected to K (linear in K_j)
        self._key, self._x = key, x.copy()
        self.K, self._C, self._G, self._frame = K, C, G, frame
        self._F = np.concatenate([g / self.scale, c[0]])

    def residual(
        self, x: np.ndarray, differences: bool = False, refresh: bool = False
    ) -> np.ndarray:
        """F(x) ``(n + L,)``; ``differences``: take K's derivatives at x now unless taken
        (``refresh``: anew), see :meth:`jacobian`."""
        self._evaluate(x, differences, refresh)
        return self._F

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """∂F/∂x: the KKT matrix of the equilibrium at K(x) plus ∂K/∂z · (θ − θ_r).

        ∂K/∂z comes from forward differences in z (one stacked evaluation of K at n
        points) at the first point with θ ≠ θ_r where a Jacobian is asked for (or where
        :meth:`residual` is told to take them) and is kept for the step's later requests,
        which refresh the KKT part and θ − θ_r only: K varies slowly with z, and the
        solvers' rank-one updates correct the rest (measured on the seed's load with
        Powell's method: 34 instead of 53 evaluations of K, the same K_j to 1e-14). K's
        dependence on λ, small, is left to those updates too.
        """
        self._evaluate(x, differences=True)
        m, n, s = self.m, self.n, self.scale
        J = np.zeros((n + self._C.shape[0],) * 2)
        J[:n, :n] = self._G / s
        J[:m, :m] += self.K / s
        J[:n, n:] = self._C.T / s
        J[n:, :n] = self._C
        d = x[:m] - self.statics.q_ref
        if self._dK is not None:
            J[:m, :n] += (self._dK @ d).T / s
        if self._dKl is not None:
            J[:m, n:] += (self._dKl @ d).T / s
        return J

    def info(self) -> dict[str, Any]:
        """What the last evaluated update decided (``exact``'s facts of its construction
        there), with the geometric-to-target ratio."""
        assert self._x is not None
        z = self._x[: self.n]
        if self.closed is not None and self._frame is not None:
            return self.closed.details(self._frame, self._G)
        p = self._exact_stiffness(z, self._C, self._G)[1]
        lam = np.linalg.eigvalsh(p["K_target"])
        ratio = float(np.abs(np.linalg.eigvalsh(p["G_s"])).max() / lam.min())
        return dict(
            p["info"],
            posture_stiffness=p["k_p"],
            internal_stiffness=p["k_int"],
            geometric_to_target_ratio=ratio,
        )


def _broyden(system: _StepSystem, x0: np.ndarray) -> tuple[np.ndarray | None, int]:
    """Newton's method on the step's square system with :meth:`_StepSystem.jacobian`
    corrected by Broyden's rank-one updates: J_k = A(x_k) + E_k, A the KKT matrix at x_k plus
    the (once differenced) ∂K/∂z · (θ − θ_r), E_k the secant correction of what A misses
    (∂K/∂λ, the change of ∂K/∂z), full steps.

    Returns the root (largest residual at most :data:`NEWTON_RESIDUAL`, or at most
    :data:`ROUND_OFF_RESIDUAL` when it stops decreasing) and the number of iterations, or
    None when the residual exceeds :data:`NEWTON_DIVERGENCE` times the smallest so far or
    :data:`NEWTON_ITERATIONS` iterations do not reach it.
    """
    x, E = x0.copy(), np.zeros((x0.size, x0.size))
    smallest = np.inf
    previous: tuple[np.ndarray, np.ndarray, float] | None = None
    refreshed = not system.statics.stacked  # (a refresh costs n point evaluations there)
    for it in range(NEWTON_ITERATIONS):
        refresh = not refreshed and previous is not None and previous[2] < NEWTON_REFRESH
        F = system.residual(x, differences=it > 0, refresh=refresh)
        if refresh:  # derivatives anew near the root: Newton's quadratic convergence
            refreshed, E = True, np.zeros_like(E)
        r = float(np.abs(F).max())
        if not np.isfinite(r) or r > NEWTON_DIVERGENCE * smallest:
            return None, it
        smallest = min(smallest, r)
        if r <= NEWTON_RESIDUAL or (
            previous is not None and r <= ROUND_OFF_RESIDUAL and r > 0.5 * previous[2]
        ):
            return x, it
        J = system.jacobian(x)
        if previous is not None:
            step, F_old, _ = previous
            E += ((F - F_old - (J + E) @ step) / (step @ step))[:, None] * step
        J += E
        _, _, step, info = lapack.dgesv(J, -F)
        if info != 0:
            return None, it
        previous = (step, F.copy(), r)
        x = x + step
    return None, NEWTON_ITERATIONS


def _pose_vector(eq: Equilibrium, l: int) -> list[float]:
    """The object's pose at ``eq``: planar [x, y, angle]; spatial [x, y, z] (m, world) and
    the rotation vector of its world rotation (rad)."""
    if l == 3:
        return [float(x) for x in eq.z[-3:]]
    T = eq.object_pose
    return [float(x) for x in np.r_[T.translation, pin.log3(T.rotation)]]
