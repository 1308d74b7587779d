r"""Reading a spatial scenario's quantities off a MuJoCo state (SI units).

A controlled body's displacement is that of :attr:`mpcc.models.system.ChainMatrices.P`:
its motion in its own frame at t = 0 (the reference posture θ_r),

.. math:: d = \begin{bmatrix} R_0^T (p - p_0) \\ \log_3(R_0^T R) \end{bmatrix}
          \quad [\mathrm{m};\ \mathrm{rad}],

with (R_0, p_0) its world placement at t = 0 and (R, p) the current one; to first order it
is the integral of the body's twist in its own axes (the Jacobian ``"local"`` of
:mod:`mpcc.models.robot`, and the object's block of P).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from mpcc.simulation.spatial.layout import SpatialLayout
from mpcc.types import Matrix, Vector


def body_pose(data: mujoco.MjData, body: int) -> tuple[Matrix, Vector]:
    """World rotation ``(3, 3)`` and position ``(3,)`` (m) of a body's frame."""
    return np.asarray(data.xmat[body]).reshape(3, 3).copy(), np.asarray(data.xpos[body]).copy()


def displacement(R0: Matrix, p0: Vector, R: Matrix, p: Vector) -> Vector:
    """[R0ᵀ(p − p0); log3(R0ᵀ R)] ``(6,)``, m and rad."""
    return np.r_[R0.T @ (p - p0), np.asarray(pin.log3(R0.T @ R))]


class SpatialProbe:
    """Displacements of the controlled bodies relative to the state at construction.

    Args:
        model, data: The simulation at t = 0 (after a forward pass).
        layout: Its index map.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, layout: SpatialLayout) -> None:
        self.data, self.layout = data, layout
        self.bodies = {"object": layout.object_body, **layout.vo_bodies}
        self.ref = {name: body_pose(data, b) for name, b in self.bodies.items()}
        self._chain = [np.asarray(b, dtype=int) for b in layout.link_bodies]

    def displacement(self, name: str) -> Vector:
        """``name``'s (``"object"`` or a virtual object) displacement ``(6,)`` in its frame at
        t = 0, m and rad."""
        R0, p0 = self.ref[name]
        R, p = body_pose(self.data, self.bodies[name])
        return displacement(R0, p0, R, p)

    def arm_points(self) -> list[Matrix]:
        """Per arm, the world positions of its chain joints' origins and its tip,
        ``(n_a + 1, 3)`` m (the arm's centre line)."""
        d = self.data
        return [
            np.vstack([d.xpos[b], d.site_xpos[s][None, :]])
            for b, s in zip(self._chain, self.layout.tip_sites, strict=True)
        ]

    def poses(self) -> dict[str, tuple[Matrix, Vector]]:
        """Current world (rotation, position) of every controlled body (for the loads' work)."""
        return {n: body_pose(self.data, b) for n, b in self.bodies.items()}


class SpatialLoads:
    """The loads on the controlled bodies (``xfrc_applied``) and their work.

    Args:
        data: The simulation (after a forward pass).
        probe: Its probe (the controlled bodies and their poses).
        loads: Point → world wrench [fx, fy, fz, mx, my, mz] (N, N·m) at full profile.
    """

    def __init__(
        self, data: mujoco.MjData, probe: SpatialProbe, loads: dict[str, tuple[float, ...]]
    ) -> None:
        self.data, self.probe, self.loads = data, probe, loads
        self._last = probe.poses()
        self.work = 0.0
        """Work done by the loads since t = 0, J."""

    def apply(self, s: float) -> None:
        """Apply the loads scaled by the profile value ``s``."""
        for name, w in self.loads.items():
            self.data.xfrc_applied[self.probe.bodies[name]] = s * np.asarray(w)

    def advance(self, s: float) -> None:
        """Add the work of the loads (scaled by ``s``) since the last call (after a forward
        pass): f·dp + m·log3(R1 R0ᵀ) per body (world axes)."""
        now = self.probe.poses()
        for name, w in self.loads.items():
            (R0, p0), (R1, p1) = self._last[name], now[name]
            turn = np.asarray(pin.log3(R1 @ R0.T))  # world axes
            self.work += s * float(np.dot(w[:3], p1 - p0) + np.dot(w[3:], turn))
        self._last = now
