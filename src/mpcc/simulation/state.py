"""Reading the scenario's quantities off a MuJoCo state (planar, SI units)."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from mpcc.simulation.clearance import Clearance
from mpcc.simulation.dynamics import constraint_jacobian
from mpcc.simulation.loop_kernels import JOINTS, OBJECT, record_sample
from mpcc.simulation.mjcf import MjLayout
from mpcc.simulation.result import History
from mpcc.types import Matrix


class Sampler:
    """The recorded samples of a run, read off the MuJoCo state by one compiled call a
    sample (:func:`~mpcc.simulation.loop_kernels.record_sample`) into a preallocated
    buffer (a run records up to ``capacity`` samples).

    Per sample: time (s), joint displacements θ − θ(0) (rad), the object's displacement
    (world axes, m, m, rad), each virtual object's in its frame at t = 0 (continuous
    angle), the arms' joint and tip positions (m) and the kinetic plus spring energy (J);
    the attributes :attr:`t`, :attr:`joints`, :attr:`object`, :attr:`vos`,
    :attr:`points`, :attr:`energy` are views of the buffer's columns.
    The links' clearances (m) follow from the positions, for all samples in one
    vectorised call (:attr:`clear`), since nothing reads them while the run goes on.
    :meth:`flat` returns the displacement groups (object, joints, virtual objects) of the
    last sample as one vector (a view) for the :class:`Monitor`.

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
        # the chain points in arm order (each arm: its links' joints, then its tip site)
        kind: list[int] = []
        ids: list[int] = []
        for links, tip in zip(layout.link_bodies, layout.tip_sites, strict=True):
            kind += [0] * len(links) + [1]
            ids += [int(b) for b in links] + [int(tip)]
        vo = np.array(list(layout.vo_bodies.values()), dtype=np.int64)
        m, n_vo, n_pts = len(self.q0), len(vo), len(ids)
        self._ix = np.concatenate(
            [
                [m, n_vo, n_pts],
                np.asarray(layout.arm_qpos, dtype=np.int64),
                np.asarray(layout.object_qpos, dtype=np.int64),
                vo,
                kind,
                ids,
            ]
        ).astype(np.int64)
        vo_p0 = np.asarray(data.xpos[vo, :2], dtype=float).reshape(-1)
        self._cf = np.concatenate([self.q0, vo_p0, _angles(data.xmat[vo])])
        self._clear: tuple[int, np.ndarray] | None = None
        # the state's arrays, fetched once (each fetch from MjData costs ~1 µs)
        self._args = (data.qpos, data.xpos, data.site_xpos, data.xmat, data.energy)
        v0 = JOINTS + m
        p0 = v0 + 3 * n_vo
        self._rows = np.zeros((capacity, p0 + 2 * n_pts))
        rows = self._rows
        self.t, self.energy = rows[:, 0], rows[:, 1]
        self.object, self.joints = rows[:, OBJECT:JOINTS], rows[:, JOINTS:v0]
        self.vos = rows[:, v0:p0].reshape(capacity, n_vo, 3)
        self.points = rows[:, p0:].reshape(capacity, n_pts, 2)
        self._groups = slice(OBJECT, p0)
        self.n = 0

    def record(self, K_j: Matrix) -> tuple[float, float]:
        """Record the current state; returns (energy, spring energy), J, with K_j (N·m/rad)
        the servo's current stiffness."""
        k = self.n
        if k >= len(self._rows):  # the compiled call does not check bounds
            raise IndexError(f"the sampler holds {len(self._rows)} samples")
        qpos, xpos, site_xpos, xmat, energy = self._args
        spring = record_sample(
            self._rows, k, self.data.time, qpos, xpos, site_xpos, xmat, energy, K_j,
            self._ix, self._cf,
        )  # fmt: skip
        self.n = k + 1
        return float(self._rows[k, 1]), spring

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
        """The last sample's displacement groups (object, joints, virtual objects), 1-D
        (a view of the buffer)."""
        return self._rows[self.n - 1, self._groups]

    def group_sizes(self) -> list[int]:
        """Sizes of the groups in :meth:`flat`."""
        return [3, self.joints.shape[1]] + [3] * self.vos.shape[1]

    def history(self, vo_names: list[str]) -> History:
        """The samples recorded so far as a :class:`History` (rows are views)."""
        n = self.n
        ends = np.cumsum(self.arm_points).tolist()
        spans = list(zip([0, *ends[:-1]], ends, strict=True))  # each arm's rows
        return History(
            t=self.t[:n].tolist(),
            joints=list(self.joints[:n]),
            object=list(self.object[:n]),
            virtual_objects={v: list(self.vos[:n, i]) for i, v in enumerate(vo_names)},
            clearance=list(self.clear),
            energy=self.energy[:n].tolist(),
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
        self._ids = [bodies[n] for n in loads]
        self._w = [tuple(float(x) for x in loads[n]) for n in loads]
        # the state's arrays, fetched once (each fetch from MjData costs ~1 µs)
        self._xpos, self._xmat, self._xfrc = data.xpos, data.xmat, data.xfrc_applied
        self._s: float | None = None  # the profile value last applied
        self._last = self._poses()
        self.work = 0.0
        """Work done by the loads since t = 0, J."""

    def _poses(self) -> list[tuple[float, float, float]]:
        xpos, xmat = self._xpos, self._xmat
        return [
            (float(xpos[b, 0]), float(xpos[b, 1]), math.atan2(xmat[b, 3], xmat[b, 0]))
            for b in self._ids
        ]

    def apply(self, s: float) -> None:
        """Apply the loads scaled by the profile value ``s`` (nothing to write when ``s`` is
        the value last applied: ``xfrc_applied`` keeps it)."""
        if s == self._s:
            return
        for b, w in zip(self._ids, self._w, strict=True):
            self._xfrc[b] = [s * w[0], s * w[1], 0.0, 0.0, 0.0, s * w[2]]
        self._s = s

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
