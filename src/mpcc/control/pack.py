"""Packing a :class:`PlanarChain` and the controller's settings for the compiled kernels.

:class:`PackedChain` owns the three arrays the kernels of :mod:`mpcc.control.kernels`
take (``ip``, ``fp``, ``ws``; see there) and writes the settings in place, so changing C*,
B_j or q_ref between ticks allocates nothing the kernels see.
"""

from __future__ import annotations

import math

import numpy as np

from mpcc.control import kernel_slots as ks
from mpcc.control import kernels as kn
from mpcc.control.kernel_slots import PLANAR, Method
from mpcc.control.layout import Blocks, allocate
from mpcc.control.planar import PlanarChain
from mpcc.errors import MethodError
from mpcc.linalg import RANK_RTOL
from mpcc.methods.exact import residual_scaling
from mpcc.types import Matrix, Vector


class PackedChain:
    """The kernels' arguments for one chain (``ws`` is ``fp``: the workspace follows the
    constants).

    Args:
        chain: The chain's constants.
        C_star: Desired compliance ``(nl, nl)``, symmetric positive definite.
        weights: Per-block priority weights (``chain.points`` order) for ``paper``.
        B_j: Joint damping ``(m, m)``, N·m·s/rad.
        q_ref: Reference posture ``(m,)``, rad.
        posture, internal: k_p, k_int of ``exact`` (N·m/rad), ``None`` for the task scale.
        rtol: Rank tolerance (relative).
    """

    def __init__(
        self,
        chain: PlanarChain,
        C_star: Matrix,
        weights: tuple[float, ...],
        B_j: Matrix,
        q_ref: Vector,
        posture: float | None = None,
        internal: float | None = None,
        rtol: float = RANK_RTOL,
    ) -> None:
        self.chain = chain
        m, nl, nvo, L = chain.n_joints, chain.n_points, chain.n_vo, chain.n_transmitted
        nint = L - 3
        T = 6 * nvo + L
        self.m, self.nl, self.T = m, nl, T
        sizes = ks.sizes(m, nl, nvo, L)
        blocks, ip = allocate(ks.SLOTS, ks.N_SLOTS, PLANAR.lists, PLANAR.consts, PLANAR.work, sizes)
        ip[kn.I_M1], ip[kn.I_M2] = chain.arm_joints
        ip[kn.I_NVO], ip[kn.I_L], ip[kn.I_NINT] = nvo, L, nint
        ip[kn.I_POSE], ip[kn.I_RIGID] = chain.pose_mode, chain.rigid_arm
        ip[kn.I_T], ip[kn.I_NL] = T, nl
        ip[kn.I_ROWS : kn.I_ROWS + 6] = -1
        for a in (0, 1):
            rows = chain.grasp_rows[a]
            ip[kn.I_LC + a] = len(rows)
            ip[kn.I_ROWS + 3 * a : kn.I_ROWS + 3 * a + len(rows)] = rows
        ip[ip[kn.I_VOARM] : ip[kn.I_VOARM] + nvo] = chain.vo_arm
        ip[ip[kn.I_VOLINK] : ip[kn.I_VOLINK] + nvo] = chain.vo_link
        self._use_blocks(blocks, ip)
        self._put(kn.F_BASES, chain.bases)
        self._put(kn.F_LEN, chain.lengths)
        self._put(kn.F_GPL, chain.grasp_placements)
        self._put(kn.F_VOOFF, chain.vo_offset)
        self._put(kn.F_GO, chain.G_o)
        self._put(kn.F_GOPINV, chain.G_o_pinv)
        self._put(kn.F_VINT, chain.V_int)
        self._put(kn.F_TRANSFER, chain.transfer)
        self._put(kn.F_G, chain.G)
        self._put(kn.F_RIGID, chain.rigid_offset)
        self.scal = self.fview(kn.F_SCAL, (kn.N_SCAL,))
        self.scal[kn.S_RTOL] = rtol
        self._weights = weights
        self._C = np.eye(nl)
        self.scal[kn.S_JUMP] = math.inf
        self.scal[kn.S_RANK0] = math.nan
        self.scal[kn.S_ALPHA] = 1.0
        self.set_effort_limits(np.full(m, math.inf))
        self.set_weights(weights)
        self.set_compliance(C_star)
        self.set_stiffness_options(posture, internal)
        self.set_damping(B_j)
        self.set_reference(q_ref)
        self.K = self.wview(kn.W_K, (m, m))
        self.pose = self.wview(kn.W_POSE, (3,))
        self.out = self.wview(kn.W_OUT, (kn.N_OUT,))
        self.K_filtered = self.wview(kn.W_KF, (m, m))
        """The filtered K_j τ uses when the filter is on (:meth:`set_filter`)."""
        self.saturated = self.wview(kn.W_SATMASK, (m,))
        """1.0 where the last tick clipped τ at the joint's effort limit, else 0.0."""

    # -- views ---------------------------------------------------------------------------------
    def _use_blocks(self, blocks: Blocks, ip: np.ndarray) -> None:
        """Own ``ip`` and a zero ``fp`` of the blocks' size (``ws`` is ``fp``)."""
        self.ip, self.fp = ip, np.zeros(blocks.fp_size)
        self.ws = self.fp
        self._offsets = blocks.offsets

    def fview(self, slot: int, shape: tuple[int, ...]) -> np.ndarray:
        off, _n = self._offsets[slot]
        return self.fp[off : off + math.prod(shape)].reshape(shape)

    def wview(self, slot: int, shape: tuple[int, ...]) -> np.ndarray:
        off, _n = self._offsets[slot]
        return self.ws[off : off + math.prod(shape)].reshape(shape)

    def _put(self, slot: int, value: np.ndarray) -> None:
        off, n = self._offsets[slot]
        v = np.asarray(value, dtype=float).ravel()
        assert v.size <= max(n, 1), (slot, v.size, n)
        self.fp[off : off + v.size] = v

    # -- settings ------------------------------------------------------------------------------
    def set_compliance(self, C_star: Matrix) -> None:
        """Write C* ``(nl, nl)`` (and its inverse and log-determinant).

        Raises:
            MethodError: C* is not symmetric positive definite, or has the wrong shape.
        """
        C = np.asarray(C_star, dtype=float)
        if C.shape != (self.nl, self.nl):
            raise MethodError(
                f"must be {self.nl}×{self.nl}, got shape {C.shape}", field="compliance"
            )
        if not np.all(np.isfinite(C)) or not np.allclose(C, C.T, rtol=1e-12, atol=0.0):
            raise MethodError("must be finite and symmetric", field="compliance")
        C = 0.5 * (C + C.T)
        try:
            L = np.linalg.cholesky(C)
        except np.linalg.LinAlgError:
            raise MethodError(
                "must be positive definite: a zero compliance asks for infinite stiffness",
                field="compliance",
            ) from None
        Li = np.linalg.inv(L)
        self._put(kn.F_C, C)
        self._put(kn.F_CINV, Li.T @ Li)
        self._put(kn.F_CL, L)
        self._put(kn.F_CLI, Li)
        self.scal[kn.S_LOGDET] = 2.0 * float(np.log(np.diag(L)).sum())
        self._C = C
        self._put_scaling()

    def set_weights(self, weights: tuple[float, ...]) -> None:
        """Write the diagonal of the paper's W from per-block weights."""
        self._put(kn.F_W, self.chain.transmission_weights(weights))
        self._weights = weights
        self._put_scaling()

    def _put_scaling(self) -> None:
        """Write exact's residual scaling D from the block weights and C*."""
        self._put(kn.F_D, residual_scaling(self._C, self._weights, 3))

    def set_stiffness_options(self, posture: float | None, internal: float | None) -> None:
        """Write k_p, k_int (``None``: the task scale)."""
        self.scal[kn.S_KP] = math.nan if posture is None else float(posture)
        self.scal[kn.S_KI] = math.nan if internal is None else float(internal)

    def set_damping(self, B_j: Matrix) -> None:
        """Write B_j ``(m, m)``."""
        self._put(kn.F_B, np.broadcast_to(np.asarray(B_j, dtype=float), (self.m, self.m)))

    def set_reference(self, q_ref: Vector) -> None:
        """Write q_ref ``(m,)``."""
        self._put(kn.F_QREF, np.asarray(q_ref, dtype=float).reshape(self.m))

    def set_effort_limits(self, limits: Vector) -> None:
        """Write the effort limits ``(m,)``, N·m (``inf``: none); the tick clips τ to them."""
        self._put(kn.F_TMAX, np.asarray(limits, dtype=float).reshape(self.m))

    def set_filter(self, alpha: float) -> None:
        """Write the K_j filter's gain per tick α ∈ (0, 1] (1: off); the filtered K_j
        starts from the current K_j."""
        self.scal[kn.S_ALPHA] = alpha
        self.K_filtered[:] = self.K

    def set_watch(self, jump_threshold: float, rank: float) -> None:
        """Write the tick's watch settings: the relative K_j jump that raises
        :data:`~mpcc.control.kernels.JUMPED` and the reference rank below which it raises
        :data:`~mpcc.control.kernels.RANK_DROP` (NaN: never)."""
        self.scal[kn.S_JUMP] = jump_threshold
        self.scal[kn.S_RANK0] = rank

    # -- calls ---------------------------------------------------------------------------------
    def set_method(self, method: Method | int) -> None:
        """The method :func:`mpcc.control.kernels.tick` computes (:class:`Method`)."""
        self.ip[kn.I_METHOD] = Method(method)

    def tick(self, q: Vector, dq: Vector, tau: Vector, method: Method | int) -> int:
        """:func:`mpcc.control.kernels.tick` on this chain with ``method``."""
        self.set_method(method)
        return int(kn.tick(self.ip, self.fp, q, dq, tau))

    def kinematics(self, q: Vector, with_beta: bool = True) -> None:
        """Evaluate the kinematics at q into the workspace (for tests and inspection)."""
        kn.kinematics(self.ip, self.fp, self.ws, np.ascontiguousarray(q, dtype=float), with_beta)
