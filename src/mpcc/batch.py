r"""Batched analysis: the true compliance and the ``exact`` / ``paper`` stiffness at N
postures at once, for design studies over the workspace.

:class:`BatchAnalysis` prepares a planar scenario once (its constants packed for the
compiled kernels of :mod:`mpcc.control.kernels`) and then evaluates each posture with
the closed-form kinematics and the SVD-free algebra of :mod:`mpcc.control.algebra`; the
object's pose at each posture follows from the joint angles as in the controller
(:meth:`mpcc.control.PlanarChain.object_pose`). Postures must be closed chains
(:func:`closed_postures` makes some); the results equal :func:`mpcc.true_compliance`,
:class:`mpcc.ExactMethod` and :class:`mpcc.PaperMethod` at each posture (tested).

Differences from the reference, both at the edge of numerical rank:

* ``true_compliance`` reports a posture as unbounded (NaN, ``bounded`` False) when the
  Cholesky factorisation of NᵀKN fails or a pivot is at most rtol (1e-9) times its largest
  diagonal entry; the reference decides on the eigenvalues (same tolerance) and also
  reports the compliance over the resisted motions, which the batch does not;
* ``exact_stiffness`` refuses a posture (NaN, ``realisable`` False) as the controller does
  (:mod:`mpcc.control.algebra`); the reference would fall back to least squares there.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mpcc.control import kernels as kn
from mpcc.control.engines import FAST_OPTIONS
from mpcc.control.pack import PackedChain
from mpcc.control.planar import PlanarChain, compose, inverse
from mpcc.errors import ClosureError, MethodError, ModelError
from mpcc.linalg import RANK_RTOL
from mpcc.scenario.load import load_planar_scenario
from mpcc.scenario.schema import Scenario
from mpcc.solve import desired_compliance, prepare, priority_weights, scenario_method_options
from mpcc.types import Matrix, Tensor3


@dataclass(frozen=True)
class BatchCompliance:
    """True compliance at N postures.

    Attributes:
        C: ``(N, nl, nl)``: m/N, rad/(N·m); NaN where unbounded.
        bounded: ``(N,)`` False where a motion of the closed chain meets no stiffness.
        points: Block names: the virtual objects, then ``"object"``.
    """

    C: Tensor3
    bounded: np.ndarray
    points: list[str]


@dataclass(frozen=True)
class BatchStiffness:
    """A method's joint stiffness at N postures.

    Attributes:
        K: ``(N, m, m)`` N·m/rad; NaN where C* cannot be realised (``exact``).
        ok: ``(N,)`` False where it cannot.
    """

    K: Tensor3
    ok: np.ndarray


class BatchAnalysis:
    """A planar scenario prepared for evaluation at many postures.

    Args:
        scenario: A :class:`Scenario`, a file or a built-in name.
        object_only: Drop the virtual objects.
        C_star: The desired compliance ``(nl, nl)`` (default: the scenario's).
        **options: ``exact`` options (``posture_stiffness``, ``internal_stiffness``,
            ``rtol``); the scenario's ``stiffness`` section gives the defaults.
    """

    def __init__(
        self,
        scenario: Scenario | str | Path,
        *,
        object_only: bool = False,
        C_star: Matrix | None = None,
        **options: Any,
    ) -> None:
        sc = (
            load_planar_scenario(scenario, user="BatchAnalysis")
            if isinstance(scenario, str | Path)
            else scenario
        )
        if not isinstance(sc, Scenario) or sc.kind != "planar":
            raise ModelError("batched analysis supports planar scenarios", field="kind")
        options = {**scenario_method_options(sc, "exact"), **options}
        extra = set(options) - FAST_OPTIONS["exact"]
        if extra:
            raise MethodError(f"unknown options {', '.join(sorted(extra))}", field="options")
        system, closure, _mats = prepare(sc, object_only)
        self.scenario = sc
        self.q0 = closure.q
        self.chain = PlanarChain.from_system(sc, system, closure.q)
        ch = self.chain
        C = desired_compliance(sc, ch.points) if C_star is None else np.asarray(C_star, float)
        weights = priority_weights(sc, ch.points)
        m = ch.n_joints
        self.pack = PackedChain(
            ch,
            C,
            weights,
            np.zeros((m, m)),
            closure.q,
            options.get("posture_stiffness"),
            options.get("internal_stiffness"),
            float(options.get("rtol", RANK_RTOL)),
        )
        self.points = list(ch.points)

    @property
    def n_joints(self) -> int:
        return self.chain.n_joints

    def _postures(self, postures: Matrix) -> Matrix:
        Q = np.ascontiguousarray(postures, dtype=np.float64)
        if Q.ndim == 1:
            Q = Q[None]
        if Q.ndim != 2 or Q.shape[1] != self.n_joints:
            raise MethodError(
                f"must be (N, {self.n_joints}) joint angles, got shape {Q.shape}",
                field="postures",
            )
        return Q

    def object_poses(self, postures: Matrix) -> Matrix:
        """The object pose ``[x, y, angle]`` at each posture, ``(N, 3)``."""
        Q = self._postures(postures)
        pk = self.pack
        out = np.empty((Q.shape[0], 3))
        for n in range(Q.shape[0]):
            kn.kinematics(pk.ip, pk.fp, pk.ws, Q[n], False)
            out[n] = pk.pose
        return out

    def stiffness(self, postures: Matrix, method: str = "exact") -> BatchStiffness:
        """``exact`` or ``paper`` K_j at each of the postures ``(N, m)`` (rad)."""
        if method not in ("exact", "paper"):
            raise MethodError(f"must be 'exact' or 'paper', got {method!r}", field="method")
        Q = self._postures(postures)
        pk = self.pack
        ip, fp, ws = pk.ip, pk.fp, pk.ws
        m = self.n_joints
        K = np.empty((Q.shape[0], m, m))
        ok = np.ones(Q.shape[0], dtype=bool)
        paper = method == "paper"
        kin = kn.kinematics
        synth = kn.paper_stiffness if paper else kn.exact_stiffness
        for n in range(Q.shape[0]):
            kin(ip, fp, ws, Q[n], paper)
            if synth(ip, fp, ws, K[n]) != kn.Status.OK:
                ok[n] = False
                K[n] = np.nan
        return BatchStiffness(K, ok)

    def true_compliance(self, postures: Matrix, K_j: Matrix | Tensor3) -> BatchCompliance:
        """The true compliance at each posture ``(N, m)`` for one joint stiffness
        ``(m, m)`` or one per posture ``(N, m, m)`` (N·m/rad)."""
        Q = self._postures(postures)
        m, nl = self.n_joints, self.chain.n_points
        K = np.ascontiguousarray(K_j, dtype=np.float64)
        if K.shape == (m, m):
            K = K[None]
        if K.ndim != 3 or K.shape[1:] != (m, m) or K.shape[0] not in (1, Q.shape[0]):
            raise MethodError(
                f"must be ({m}, {m}) or ({Q.shape[0]}, {m}, {m}), got shape {K.shape}",
                field="K_j",
            )
        K = 0.5 * (K + K.transpose(0, 2, 1))
        pk = self.pack
        ip, fp, ws = pk.ip, pk.fp, pk.ws
        C = np.empty((Q.shape[0], nl, nl))
        ok = np.ones(Q.shape[0], dtype=bool)
        kin, tc = kn.kinematics, kn.true_compliance
        single = K.shape[0] == 1
        for n in range(Q.shape[0]):
            kin(ip, fp, ws, Q[n], False)
            if not tc(ip, fp, ws, K[0] if single else K[n], C[n]):
                ok[n] = False
                C[n] = np.nan
        return BatchCompliance(C, ok, self.points)


def batch_true_compliance(
    scenario: Scenario | str | Path,
    postures: Matrix,
    K_j: Matrix | Tensor3,
    *,
    object_only: bool = False,
) -> BatchCompliance:
    """The true compliance of a scenario's closed chain at N postures ``(N, m)`` for a
    joint stiffness ``(m, m)`` or one per posture ``(N, m, m)`` (see
    :class:`BatchAnalysis`)."""
    return BatchAnalysis(scenario, object_only=object_only).true_compliance(postures, K_j)


def batch_stiffness(
    scenario: Scenario | str | Path,
    postures: Matrix,
    method: str = "exact",
    *,
    object_only: bool = False,
    **options: Any,
) -> BatchStiffness:
    """The ``exact`` or ``paper`` K_j of a scenario at N postures ``(N, m)``."""
    ba = BatchAnalysis(scenario, object_only=object_only, **options)
    return ba.stiffness(postures, method)


def closed_postures(
    analysis: BatchAnalysis,
    object_poses: Matrix,
    *,
    max_iterations: int = 50,
    tol: float = 1e-12,
) -> Matrix:
    """Joint angles ``(N, m)`` that close the chain on each object pose ``(N, 3)``.

    Each arm's tip is brought onto its grasp point (and, for a rigid grasp, to the
    orientation it has relative to the object at the scenario's posture) by damped
    Gauss–Newton on the closed-form kinematics, warm-started from the previous posture
    (the first from the scenario's): order the poses along a path.

    Raises:
        ClosureError: An arm cannot reach its grasp point at some pose.
    """
    ch = analysis.chain
    poses = np.atleast_2d(np.asarray(object_poses, dtype=float))
    q = analysis.q0.copy()
    pose0 = ch.object_pose(q)
    rigid = [r == (0, 1, 2) for r in ch.grasp_rows]
    # per arm: the tip pose in the object frame at the scenario's posture
    tip_in_obj = [compose(inverse(pose0), ch.tip_pose(q, a)) for a in (0, 1)]
    out = np.empty((poses.shape[0], ch.n_joints))
    for n, pose in enumerate(poses):
        for a in (0, 1):
            sl = ch.arm_slice(a)
            rows = 3 if rigid[a] else 2
            target = compose(pose, tip_in_obj[a]) if rigid[a] else None
            point = target[:2] if target is not None else compose(pose, ch.grasp_placements[a])[:2]
            for _ in range(max_iterations):
                p, phi = ch.arm_frames(q, a)
                err = np.empty(rows)
                err[:2] = point - p[-1]
                if target is not None:
                    err[2] = np.angle(np.exp(1j * (target[2] - phi[-1])))
                if np.abs(err).max() <= tol:
                    break
                d = p[-1] - p[:-1]
                J = np.vstack([-d[:, 1], d[:, 0], np.ones(len(d))])[:rows]
                damping = 1e-6 + 1e-2 * min(1.0, float(np.linalg.norm(err)))
                step = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(rows), err)
                q[sl] += min(1.0, 0.3 / max(float(np.abs(step).max()), 1e-300)) * step
            else:
                raise ClosureError(
                    f"arm {a + 1} cannot reach its grasp point at object pose {pose.tolist()}",
                    field="object_poses",
                )
        out[n] = q
    return out
