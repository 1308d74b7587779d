r"""K(z, λ) of ``load-aware`` in closed form, on stacks of points: :class:`_ClosedForm`
(and :class:`_Frame`, its z-dependent part), with the single-matrix LAPACK shortcuts it
decomposes and solves with (:func:`_svds`, :func:`_spd_solves`).

At a candidate equilibrium (z, λ) the wanted joint stiffness is ``exact``'s target minus
the geometric part of the load, lifted to the joints; with E = N N_θ⁺, Π = N_θ N_θ⁺,
B = P E and R = B⁺B it is

.. math:: K = B^T C^{*-1} B - E^T K_{geo} E + k_p(\Pi - R) + k_{int}(I - \Pi)

(two SVDs and a solve instead of ``exact``'s bases; derivation in :class:`_ClosedForm`
and docs/methods.md §5).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg import lapack

from mpcc.linalg import sym
from mpcc.types import Matrix, Tensor3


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
    r"""K(z, λ) of :meth:`~mpcc.methods.load_aware.step_system._StepSystem._stiffnesses`
    without the bases of ``exact``, for the realisable case, on stacks of points.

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
        scale = self._task_scale(frame.log_det)[:, None, None]
        E, B = frame.E, frame.B
        K = B.swapaxes(1, 2) @ self.W @ B - E.swapaxes(1, 2) @ G @ E
        if self.k_p is None and self.k_int is None:  # k_p = k_int: k (Π − R) + k (I − Π)
            K += scale * (self.I - frame.R)
        else:
            k_p, k_int = self._stiffnesses(scale)
            K += k_p * (E[:, : self.m] - frame.R) + k_int * (self.I - E[:, : self.m])
        return np.asarray(0.5 * (K + K.swapaxes(1, 2))), frame

    def _task_scale(self, log_det_BBt: Any) -> Any:
        """``exact``'s task scale (∏ s_i(B)² / det C*)^(1/nl) from log det BBᵀ (a point's
        or a stack's)."""
        return np.exp((log_det_BBt - self.log_det) / self.nl)

    def _stiffnesses(self, scale: Any) -> tuple[Any, Any]:
        """k_p and k_int: the given ones, else the task ``scale`` (as ``exact``)."""
        k_p = scale if self.k_p is None else self.k_p
        k_int = scale if self.k_int is None else self.k_int
        return k_p, k_int

    def details(self, frame: _Frame, G: Matrix) -> dict[str, Any]:
        """What ``exact`` reports of its construction at the first point of ``frame`` (with
        K_geo ``(n, n)`` there), the stiffnesses used and the geometric-to-target ratio
        max|eig G_s| / min eig K_s*."""
        E, B, R = frame.E[0], frame.B[0], frame.R[0]
        k_p, k_int = self._stiffnesses(float(self._task_scale(frame.log_det[0])))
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
