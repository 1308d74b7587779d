"""Packing a spatial chain, its robot and the servo's settings for the compiled tick.

:class:`SpatialPack` owns the two arrays :func:`mpcc.control.spatial_kernels.spatial_tick`
takes (``ip``, ``fp``; the workspace follows the constants in ``fp``), laid out by
:mod:`mpcc.control.spatial_slots`: the planar slots the shared stiffness kernels read, and
the spatial ones (the model's joints, the evaluated frames, the grasps and virtual arms,
the object-pose fit, τ_o). Its settings methods are :class:`~mpcc.control.pack.PackedChain`'s
and write in place.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from mpcc.control import kernel_slots as kn
from mpcc.control import spatial_slots as sl
from mpcc.control.pack import PackedChain, _Blocks
from mpcc.control.spatial_chain import SpatialChain
from mpcc.control.spatial_kernels import spatial_stiffness, spatial_tick
from mpcc.errors import ModelError
from mpcc.linalg import RANK_RTOL, null_space, pinv
from mpcc.methods.exact import residual_scaling
from mpcc.models.robot import Robot
from mpcc.types import Matrix, Vector


class PoseFit(NamedTuple):
    """How the tick estimates the object's pose (``SpatialController``'s rule).

    Attributes:
        rigid: Index of the rigid grasp whose tip carries the object; -1: Kabsch fit.
        tip_to_object: That tip's placement → the object's, at q_0 (identity without).
        ref_points: The tips' points at q_0 ``(8, 3)`` m (Kabsch).
        pose0: The object's world placement at q_0.
        arm_length: a, the points' distance along the tip axes, m.
    """

    rigid: int
    tip_to_object: pin.SE3
    ref_points: Matrix
    pose0: pin.SE3
    arm_length: float


def _flat(T: pin.SE3) -> Vector:
    return np.r_[np.asarray(T.rotation).ravel(), np.asarray(T.translation)]


_AXES = {
    "JointModelRX": (1.0, 0.0, 0.0),
    "JointModelRY": (0.0, 1.0, 0.0),
    "JointModelRZ": (0.0, 0.0, 1.0),
}


def _joint_axis(joint: Any) -> Vector:
    """The unit axis of a revolute joint in its own frame.

    Raises:
        ModelError: Not a revolute joint about a fixed axis (RX, RY, RZ, unaligned).
    """
    kind = joint.shortname()
    if kind in _AXES:
        return np.array(_AXES[kind])
    if kind == "JointModelRevoluteUnaligned":
        a = np.asarray(joint.extract().axis, dtype=float)
        return a / np.linalg.norm(a)
    raise ModelError(f"the compiled tick takes revolute joints, got {kind}", field="robot")


def _joint_tree(robot: Robot) -> tuple[list[int], list[int], Matrix, Matrix, Matrix]:
    """Parents, robot-order columns, placements (n, 12), mass + lever (n, 4), axes (n, 3).

    Raises:
        ModelError: A joint is not revolute about a fixed axis.
    """
    model = robot.model
    inv = list(range(robot.n_joints))
    if robot.order is not None:
        for k, v in enumerate(robot.order):
            inv[int(v)] = k
    par, col, jpl, iner, axes = [], [], [], [], []
    for i in range(1, model.njoints):
        axes.append(_joint_axis(model.joints[i]))
        par.append(int(model.parents[i]) - 1)
        col.append(inv[int(model.joints[i].idx_v)])
        jpl.append(_flat(model.jointPlacements[i]))
        Y = model.inertias[i]
        iner.append(np.r_[float(Y.mass), np.asarray(Y.lever)])
    return par, col, np.array(jpl), np.array(iner), np.array(axes)


class SpatialPack(PackedChain):
    """The compiled tick's arguments for one spatial chain (module docstring).

    Args:
        chain: The chain's constant blocks and frame ids.
        robot: Its robot (all joints revolute about a fixed axis: else
            :class:`ModelError`).
        fit: The object-pose rule.
        C_star, weights, B_j, q_ref, posture, internal, rtol: As
            :class:`~mpcc.control.pack.PackedChain`.
    """

    def __init__(
        self,
        chain: SpatialChain,
        robot: Robot,
        fit: PoseFit,
        C_star: Matrix,
        weights: tuple[float, ...],
        B_j: Matrix,
        q_ref: Vector,
        posture: float | None = None,
        internal: float | None = None,
        rtol: float = RANK_RTOL,
    ) -> None:
        par, col, jpl, iner, axes = _joint_tree(robot)
        frames = [robot.model.frames[f] for f in (*chain.tip_ids, *chain.vo_ids)]
        if any(int(f.parentJoint) == 0 for f in frames):
            raise ModelError("a tip or virtual-object frame is fixed to the world", field="robot")
        m, nvo, L = robot.n_joints, len(chain.vo_ids), int(chain.G_o.shape[0])
        nl, nint, T, nj, nf = 6 * nvo + 6, L - 6, 12 * nvo + L, len(par), 2 + nvo
        self.m, self.nl, self.T, self._nvo = m, nl, T, nvo
        f, w = self._layout(m, nl, nvo, L, nint, T, nj, nf)
        lists = {
            sl.I_JPAR: par,
            sl.I_JCOL: col,
            sl.I_FPAR: [int(fr.parentJoint) - 1 for fr in frames],
            sl.I_GROWS: [int(H.shape[0]) for H in chain.H],
            sl.I_VOSIDE: [
                x
                for k in range(nvo)
                for x in (
                    chain.vo_own[k],
                    chain.vo_other[k],
                    chain.vo_distal[k].start or 0,
                    chain.vo_distal[k].stop,
                )
            ],
            kn.I_PIV: [0] * (2 * max(m, nl, T) + 2),  # the stiffness kernels' pivots
        }
        ip = np.zeros(sl.N_SPATIAL_SLOTS + sum(max(len(v), 1) for v in lists.values()), np.int64)
        ip[kn.I_M1], ip[kn.I_NVO], ip[kn.I_L], ip[kn.I_NINT] = m, nvo, L, nint
        ip[kn.I_T], ip[kn.I_NL], ip[sl.I_NJ], ip[sl.I_NF] = T, nl, nj, nf
        ip[sl.I_SRIGID] = fit.rigid
        at = sl.N_SPATIAL_SLOTS
        for slot, values in lists.items():
            ip[slot] = at
            ip[at : at + len(values)] = values
            at += max(len(values), 1)
        w_off = {slot: (off + f.size, n) for slot, (off, n) in w.offsets.items()}
        for slot, (off, _n) in {**f.offsets, **w_off}.items():
            ip[slot] = off
        self.ip, self.fp = ip, np.zeros(f.size + w.size)
        self.ws = self.fp
        self._f, self._w = f.offsets, w_off
        consts = {
            sl.F_JPL: jpl,
            sl.F_INER: iner,
            sl.F_AXIS: axes,
            sl.F_GRAV: np.asarray(robot.model.gravity.linear),
            sl.F_FPL: np.array([_flat(fr.placement) for fr in frames]),
            sl.F_H: np.vstack(chain.H),
            sl.F_SGPL: np.array([_flat(p) for p in chain.placements]),
            sl.F_STRANS: np.array(chain.vo_transfer) if nvo else np.zeros(1),
            sl.F_T2O: _flat(fit.tip_to_object),
            sl.F_REFP: fit.ref_points,
            sl.F_POSE0: _flat(fit.pose0),
            sl.F_ALEN: np.array([fit.arm_length]),
            kn.F_GOPINV: pinv(chain.G_o),
            kn.F_VINT: null_space(chain.G_o.T),
            kn.F_G: chain.G,
        }
        for slot, value in consts.items():
            self._put(slot, value)
        self.scal = self.fview(kn.F_SCAL, (kn.N_SCAL,))
        self.scal[kn.S_RTOL] = rtol
        self.scal[kn.S_JUMP], self.scal[kn.S_RANK0], self.scal[kn.S_ALPHA] = math.inf, math.nan, 1
        self.set_effort_limits(np.full(m, math.inf))
        self._weights, self._C = tuple(weights), np.eye(nl)
        self.set_weights(weights)
        self.set_compliance(C_star)
        self.set_stiffness_options(posture, internal)
        self.set_damping(B_j)
        self.set_reference(q_ref)
        self.K = self.wview(kn.W_K, (m, m))
        self.pose = self.wview(sl.W_SPOSE, (12,))
        self.out = self.wview(kn.W_OUT, (kn.N_OUT,))
        self.gravity = self.wview(sl.W_GRAVT, (m,))
        self.tau_object = self.fview(sl.F_TAUO, (m,))
        self.K_filtered = self.wview(kn.W_KF, (m, m))
        self.saturated = self.wview(kn.W_SATMASK, (m,))
        self.q_last = self.wview(sl.W_QLAST, (m,))
        self.saturation_counts = self.wview(sl.W_SATCOUNT, (m + 1,))
        """Per joint the ticks whose τ was clipped, then the ticks with a feed-forward cut."""
        self.clear_history()

    def clear_history(self) -> None:
        """Forget the ticks: no previous K_j (the next jump is 0), no last finite q (NaN),
        the last jump 0, the rank NaN, no saturation counted."""
        self.wview(kn.W_KPREV, (self.m, self.m))[:] = 0.0
        self.q_last[:] = math.nan
        self.out[kn.O_JUMP], self.out[kn.O_RANK] = 0.0, math.nan
        self.saturation_counts[:] = 0.0

    @staticmethod
    def _layout(
        m: int, nl: int, nvo: int, L: int, nint: int, T: int, nj: int, nf: int
    ) -> tuple[_Blocks, _Blocks]:
        """The float constants' and the workspace's blocks (sizes in floats)."""
        sz, v1 = max(T, m, nl), max(nvo, 1)
        f, w = _Blocks(), _Blocks()
        for slot, n in (
            (sl.F_JPL, 12 * nj), (sl.F_INER, 4 * nj), (sl.F_AXIS, 3 * nj), (sl.F_GRAV, 3),
            (sl.F_FPL, 12 * nf),
            (sl.F_H, 6 * L), (sl.F_SGPL, 24), (sl.F_STRANS, 36 * v1), (sl.F_T2O, 12),
            (sl.F_REFP, 24), (sl.F_POSE0, 12), (sl.F_ALEN, 1), (kn.F_D, nl), (sl.F_TAUO, m),
            (kn.F_GOPINV, 6 * L), (kn.F_VINT, L * max(nint, 1)), (kn.F_G, T * nl),
            (kn.F_W, T), (kn.F_CINV, nl * nl), (kn.F_C, nl * nl), (kn.F_SCAL, kn.N_SCAL),
            (kn.F_B, m * m), (kn.F_QREF, m), (kn.F_CL, nl * nl), (kn.F_CLI, nl * nl),
            (kn.F_TMAX, m),
        ):  # fmt: skip
            f.add(slot, n)
        for slot, n in (
            (sl.W_OMI, 12 * nj), (sl.W_OMF, 12 * nf), (sl.W_JL, 6 * m * nf), (sl.W_SUB, 4 * nj),
            (sl.W_GRAVT, m), (sl.W_SPOSE, 12), (sl.W_STR, 24), (sl.W_TIPJ, 12 * m),
            (sl.W_KPTS, 24), (sl.W_TMP, 6 * m), (sl.W_T12, 12),
            (kn.W_BO, L * m), (kn.W_M, nl * m), (kn.W_BETA, T * m), (kn.W_K, m * m),
            (kn.W_OUT, kn.N_OUT), (kn.W_E, m), (kn.W_QI, m * max(nint, 1)), (kn.W_A, nl * m),
            (kn.W_AT, m * nl), (kn.W_VH, m * nl), (kn.W_DG, nl), (kn.W_Q, m * nl),
            (kn.W_RI, nl * nl), (kn.W_MID, nl * nl), (kn.W_KPREV, m * m), (kn.W_KF, m * m),
            (kn.W_SATMASK, m), (sl.W_QLAST, m), (sl.W_SATCOUNT, m + 1),
            *((slot, sz * sz) for slot in range(kn.W_BQ, kn.W_F2 + 1)),
            (sl.W_PA, (m + nl) * T), (sl.W_PV, min(m, T) * T), (sl.W_PZ, m * (m + 1)),
            (sl.W_PN, m + nl + T),
        ):  # fmt: skip
            w.add(slot, n)
        return f, w

    # -- settings (PackedChain's, with 6-D blocks, and τ_o) ----------------------------------
    def set_weights(self, weights: tuple[float, ...]) -> None:
        """Write the paper's W from per-block weights (virtual objects, then the object)."""
        sizes = [12] * self._nvo + [self.T - 12 * self._nvo]
        self._put(
            kn.F_W, np.concatenate([np.full(n, x) for n, x in zip(sizes, weights, strict=True)])
        )
        self._weights = tuple(weights)
        self._put_scaling()

    def set_compliance(self, C_star: Matrix) -> None:
        """Write C* ``(nl, nl)`` (:meth:`PackedChain.set_compliance`) and its norm
        :math:`\\|C^*\\|_2` (exact's least squares reads it).

        Raises:
            MethodError: C* is not symmetric positive definite, or has the wrong shape.
        """
        super().set_compliance(C_star)
        self.scal[kn.S_CNORM] = float(np.linalg.norm(self._C, 2))

    def _put_scaling(self) -> None:
        """Write exact's residual scaling D ``(nl,)`` (6-D blocks)."""
        self._put(kn.F_D, residual_scaling(self._C, self._weights, 6))

    def set_tau_object(self, tau_o: Vector) -> None:
        """Write τ_o ``(m,)`` N·m."""
        self._put(sl.F_TAUO, np.asarray(tau_o, dtype=float).reshape(self.m))

    # -- calls -----------------------------------------------------------------------------
    def tick(self, q: Vector, dq: Vector, tau: Vector, method: int) -> int:
        """:func:`~mpcc.control.spatial_kernels.spatial_tick` with ``method`` (0 exact,
        1 paper); τ into ``tau``."""
        self.ip[kn.I_METHOD] = method
        return int(spatial_tick(self.ip, self.fp, q, dq, tau))

    def kinematics(self, q: Vector, with_beta: bool = True) -> None:
        """K_j and everything before it at ``q`` into the workspace (for tests)."""
        spatial_stiffness(self.ip, self.fp, np.ascontiguousarray(q, dtype=float))
