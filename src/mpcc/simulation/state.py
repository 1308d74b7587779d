"""Reading the scenario's quantities off a MuJoCo state (planar, SI units)."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from mpcc.simulation.clearance import Clearance
from mpcc.simulation.dynamics import constraint_jacobian
from mpcc.simulation.mjcf import MjLayout
from mpcc.simulation.result import History
from mpcc.types import Matrix


class Sampler:
    """The recorded samples of a run, read off the MuJoCo state with a few NumPy calls into
    preallocated arrays (a run records up to ``capacity`` samples).

    Per sample: time (s), joint displacements θ − θ(0) (rad), the object's displacement
    (world axes, m, m, rad), each virtual object's in its frame at t = 0 (continuous
    angle), the arms' joint and tip positions (m) and the kinetic plus spring energy (J).
    The links' clearances (m) follow from the positions, for all samples in one
    vectorised call (:attr:`clear`), since nothing reads them while the run goes on.
    :meth:`flat` returns the displacement groups (object, joints, virtual objects) of the
    last sample as one vector for the :class:`Monitor`.

    Args:
        model, data: The simulation, at t = 0 (after a forward pass).
        layout: Its index map.
        capacity: Most samples the run records.
        clearance: Computes link clearances from the points, or None (no obstacles).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        layout: MjLayout,
        capacity: int,
        clearance: Clearance | None,
    ) -> None:
        self.data, self.layout, self.clearance = data, layout, clearance
        self.q0 = np.asarray(data.qpos[layout.arm_qpos], dtype=float).copy()
        self.arm_points = [len(b) + 1 for b in layout.link_bodies]
        bodies = np.concatenate([np.asarray(b, dtype=int) for b in layout.link_bodies])
        self._bodies, self._tips = bodies, np.asarray(layout.tip_sites, dtype=int)
        # rows of [bodies' xpos; tips' site_xpos] in arm order (each arm: joints, then tip)
        order, nb = [], 0
        for k, b in enumerate(layout.link_bodies):
            order += [nb + i for i in range(len(b))] + [len(bodies) + k]
            nb += len(b)
        self._order = np.array(order, dtype=int)
        self._vo = np.array(list(layout.vo_bodies.values()), dtype=int)
        self._vo_p0 = np.asarray(data.xpos[self._vo, :2], dtype=float).copy()
        self._vo_a0 = _angles(data.xmat[self._vo])
        self._vo_c, self._vo_s = np.cos(self._vo_a0), np.sin(self._vo_a0)
        m, n_vo, n_pts = len(self.q0), len(self._vo), int(sum(self.arm_points))
        self._clear: tuple[int, np.ndarray] | None = None
        # views of the state's arrays (fetching one from MjData costs ~1 µs) and flat
        # indices, so a sample is a few fancy-indexed reads
        self._qpos, self._energy_d = data.qpos, data.energy
        self._arm_q = np.asarray(layout.arm_qpos, dtype=int)
        self._obj_q = np.asarray(layout.object_qpos, dtype=int)
        nb = len(bodies)
        ib, it = np.argsort(self._order)[:nb], np.argsort(self._order)[nb:]
        # flat (x, y) slots: a sample's points row ← xpos / site_xpos, one take each
        xy = np.arange(2)[None, :]
        self._pt_body = (ib[:, None] * 2 + xy).ravel()
        self._pt_tip = (it[:, None] * 2 + xy).ravel()
        self._src_body = (bodies[:, None] * 3 + xy).ravel()
        self._src_tip = (self._tips[:, None] * 3 + xy).ravel()
        self._xpos_f, self._site_f = data.xpos.reshape(-1), data.site_xpos.reshape(-1)
        self._xmat_f = data.xmat.reshape(-1)
        self._vo_xy = (self._vo[:, None] * 3 + np.arange(2)[None, :]).ravel()
        self._vo_m = np.stack([self._vo * 9, self._vo * 9 + 3], axis=1)  # xmat [0], [3]
        self.t = np.zeros(capacity)
        self.joints = np.zeros((capacity, m))
        self.object = np.zeros((capacity, 3))
        self.vos = np.zeros((capacity, n_vo, 3))
        self.points = np.zeros((capacity, n_pts, 2))
        self.energy = np.zeros(capacity)
        self.n = 0

    def record(self, K_j: Matrix) -> tuple[float, float]:
        """Record the current state; returns (energy, spring energy), J, with K_j (N·m/rad)
        the servo's current stiffness."""
        k = self.n
        qpos = self._qpos
        dq = self.joints[k]
        np.subtract(qpos[self._arm_q], self.q0, out=dq)
        spring = 0.5 * float(dq @ K_j @ dq)
        energy = float(self._energy_d[1]) + spring
        self.t[k], self.energy[k] = self.data.time, energy
        self.object[k] = qpos[self._obj_q]
        pts = self.points[k].reshape(-1)  # a view
        pts[self._pt_body] = self._xpos_f[self._src_body]
        pts[self._pt_tip] = self._site_f[self._src_tip]
        if self._vo.size:
            dp = self._xpos_f[self._vo_xy].reshape(-1, 2) - self._vo_p0
            c, s = self._vo_c, self._vo_s
            last = self.vos[k - 1, :, 2] if k else np.zeros(len(self._vo))
            R = self._xmat_f[self._vo_m]
            raw = np.arctan2(R[:, 1], R[:, 0]) - self._vo_a0 - last
            v = self.vos[k]
            v[:, 0] = c * dp[:, 0] + s * dp[:, 1]
            v[:, 1] = -s * dp[:, 0] + c * dp[:, 1]
            v[:, 2] = last + (raw + np.pi) % (2 * np.pi) - np.pi
        self.n = k + 1
        return energy, spring

    @property
    def clear(self) -> np.ndarray:
        """The links' clearances of the samples recorded so far ``(n, total links)``, m
        (no columns without obstacles)."""
        if self.clearance is None:
            return np.zeros((self.n, 0))
        if self._clear is None or self._clear[0] != self.n:
            self._clear = (self.n, self.clearance(self.points[: self.n]))
        return self._clear[1]

    def flat(self) -> np.ndarray:
        """The last sample's displacement groups (object, joints, virtual objects), 1-D."""
        k = self.n - 1
        return np.concatenate([self.object[k], self.joints[k], self.vos[k].ravel()])

    def group_sizes(self) -> list[int]:
        """Sizes of the groups in :meth:`flat`."""
        return [3, self.joints.shape[1]] + [3] * self.vos.shape[1]

    def history(self, vo_names: list[str]) -> History:
        """The samples recorded so far as a :class:`History` (rows are views)."""
        n = self.n
        ends = np.cumsum(self.arm_points).tolist()
        spans = list(zip([0, *ends[:-1]], ends, strict=True))  # each arm's rows
        return History(
            t=[float(x) for x in self.t[:n]],
            joints=list(self.joints[:n]),
            object=list(self.object[:n]),
            virtual_objects={v: list(self.vos[:n, i]) for i, v in enumerate(vo_names)},
            clearance=list(self.clear),
            energy=[float(x) for x in self.energy[:n]],
            positions=[[p[a:b] for a, b in spans] for p in self.points[:n]],
        )


SAMPLES = 250
"""Samples recorded per run by default (``record_interval: auto``), at most
:data:`SAMPLE_PERIOD` / ω_min apart (planar and spatial runs alike)."""
SAMPLE_PERIOD = 0.5
"""Largest automatic sample interval × ω_min (the slowest resisted mode): ≥ 4 samples per
steady-state window 2/ω_min."""


def default_record_interval(duration: float, omega_min: float) -> float:
    """duration / :data:`SAMPLES`, at most :data:`SAMPLE_PERIOD` / ω_min (rad/s), s."""
    if omega_min <= 0:
        return duration / SAMPLES
    return min(duration / SAMPLES, SAMPLE_PERIOD / omega_min)


def refresh(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Bring what a sample reads up to date after ``mj_step`` (which leaves the derived
    quantities at the state before its last integration): body and site poses, the
    inertia and the kinetic energy ``data.energy[1]`` (``mj_kinematics``, ``mj_comPos``,
    ``mj_crb``, ``mj_energyVel``: ~1.8 µs against ~9 µs for ``mj_forward``, whose
    actuation, acceleration and constraint stages no sample reads). Neither changes the
    next step (tested: the same trajectory bit for bit)."""
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_crb(model, data)
    mujoco.mj_energyVel(model, data)


class Loads:
    """The loads on the controlled bodies and their work.

    Args:
        data: The simulation.
        layout: Its index map.
        loads: Point (``"object"`` or a virtual object) → world wrench [fx, fy, m], N, N,
            N·m, at full profile.
    """

    def __init__(
        self, data: mujoco.MjData, layout: MjLayout, loads: dict[str, tuple[float, ...]]
    ) -> None:
        bodies = {"object": layout.object_body, **layout.vo_bodies}
        self.data = data
        self._ids = [bodies[n] for n in loads]
        self._w = [tuple(float(x) for x in loads[n]) for n in loads]
        self._last = self._poses()
        self.work = 0.0
        """Work done by the loads since t = 0, J."""

    def _poses(self) -> list[tuple[float, float, float]]:
        xpos, xmat = self.data.xpos, self.data.xmat
        return [
            (float(xpos[b, 0]), float(xpos[b, 1]), math.atan2(xmat[b, 3], xmat[b, 0]))
            for b in self._ids
        ]

    def apply(self, s: float) -> None:
        """Apply the loads scaled by the profile value ``s``."""
        for b, w in zip(self._ids, self._w, strict=True):
            self.data.xfrc_applied[b] = [s * w[0], s * w[1], 0.0, 0.0, 0.0, s * w[2]]

    def advance(self, s: float) -> None:
        """Add the work of the loads (scaled by ``s``) since the last call (after a forward
        pass)."""
        pos = self._poses()
        for w, p, q in zip(self._w, pos, self._last, strict=True):
            self.work += s * (w[0] * (p[0] - q[0]) + w[1] * (p[1] - q[1]) + w[2] * (p[2] - q[2]))
        self._last = pos


def _angles(xmat: np.ndarray) -> np.ndarray:
    """Rotation angles about z (rad) of bodies' flattened rotation matrices ``(n, 9)``."""
    R = np.asarray(xmat).reshape(-1, 9)
    return np.asarray(np.arctan2(R[:, 3], R[:, 0]), dtype=float)


def constraint_softness(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, Any]:
    """How soft MuJoCo's grasp constraints are at this state.

    Returns:
        ``max_violation_m``: the largest constraint residual (m; rad for a weld's rotation);
        ``max_force``: the largest constraint force (N or N·m);
        ``compliance``: residual / force of the most loaded row (m/N), the compliance the
        constraints add in series with the servo.
    """
    mujoco.mj_forward(model, data)
    n = int(data.nefc)
    eq = np.asarray(data.efc_type[:n]) == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    live = np.abs(constraint_jacobian(model, data)).sum(axis=1) > 0
    pos = np.asarray(data.efc_pos[:n])[eq][live]
    force = np.asarray(data.efc_force[:n])[eq][live]
    if pos.size == 0:
        return {"max_violation_m": 0.0, "max_force": 0.0, "compliance": None}
    k = int(np.argmax(np.abs(force)))
    return {
        "max_violation_m": float(np.abs(pos).max()),
        "max_force": float(np.abs(force).max()),
        "compliance": float(abs(pos[k]) / abs(force[k])) if force[k] != 0 else None,
    }
