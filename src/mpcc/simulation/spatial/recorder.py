r"""The samples of a spatial run: history, energy, wall clearance, steady state.

Per sample: time (s), joint displacements θ − θ_r (rad), the object's and each virtual
object's displacement in its own frame at t = 0 (:mod:`.probe`; m, rad), each arm's
centre line (m), the clearance of every arm that passes a wall hole (m, :mod:`.wall`) and
the mechanical energy (J)

.. math:: E = T + \tfrac12 d\theta^T K_j\, d\theta - \tau_o^T d\theta
          - m_o\, g^T (p_o - p_{o,0}) - [\text{uncompensated}]\ \sum_b m_b\, g^T (c_b - c_{b,0}),

T the kinetic energy, the other terms the potentials of the servo's spring, its constant
feed-forward, the object's weight and (without compensation) the arms' weight (c_b the
bodies' centres of mass). A damped passive chain obeys E(t) − W(t) ≤ E(0), which the
:class:`~mpcc.simulation.monitor.Monitor` checks together with the steady state.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mpcc.simulation.monitor import Monitor
from mpcc.simulation.result import History
from mpcc.simulation.spatial.layout import SpatialLayout
from mpcc.simulation.spatial.probe import SpatialProbe
from mpcc.simulation.spatial.wall import Hole, Wall, arm_clearance
from mpcc.types import Matrix, Vector


class Recorder:
    """Records a run's samples and watches it.

    Args:
        model, data: The simulation at t = 0 (after a forward pass).
        layout: Its index map.
        K_j: ``(m, m)`` N·m/rad. tau_o: ``(m,)`` N·m, the feed-forward (zeros: none).
        object_mass: kg. gravity: ``(3,)`` m/s².
        compensated: Whether the arms' weight is compensated.
        holes: (arm index, wall, hole) per arm that passes a hole.
        link_radius: m, for the clearance.
        window, tolerance: Of the steady-state test (s; relative).
        capacity: Most samples the run records.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        layout: SpatialLayout,
        *,
        K_j: Matrix,
        tau_o: Vector,
        object_mass: float,
        gravity: Vector,
        compensated: bool,
        holes: list[tuple[int, Wall, Hole]],
        link_radius: float,
        window: float,
        tolerance: float,
        capacity: int,
    ) -> None:
        self.data, self.layout = data, layout
        self.K, self.tau_o, self.g = K_j, tau_o, np.asarray(gravity, dtype=float)
        self.object_mass = object_mass
        self.holes, self.link_radius = holes, link_radius
        self.probe = SpatialProbe(model, data, layout)
        self.q0 = np.asarray(data.qpos[layout.arm_qpos], dtype=float).copy()
        self.p_obj0 = self.probe.ref["object"][1].copy()
        self.arm_mass = (
            np.zeros(0) if compensated else np.asarray(model.body_mass[layout.arm_bodies])
        )
        self.com0 = np.asarray(data.xipos[layout.arm_bodies]).copy()
        self.history = History(virtual_objects={v: [] for v in layout.vo_bodies})
        sizes = [6, len(self.q0)] + [6] * len(layout.vo_bodies)
        self.monitor = Monitor(window, tolerance, sizes, capacity, check_energy=True)

    def energy(self, dq: Vector) -> tuple[float, float]:
        """(E, spring energy) of the current state, J."""
        d = self.data
        spring = 0.5 * float(dq @ self.K @ dq)
        pot = spring - float(self.tau_o @ dq)
        pot -= self.object_mass * float(self.g @ (d.xpos[self.layout.object_body] - self.p_obj0))
        if self.arm_mass.size:
            lift = np.asarray(d.xipos[self.layout.arm_bodies]) - self.com0
            pot -= float(self.arm_mass @ (lift @ self.g))
        return float(d.energy[1]) + pot, spring

    def record(self, K_now: Matrix | None, work: float) -> None:
        """Record the current state (after a forward pass).

        Args:
            K_now: The servo's current stiffness (unused: the spring energy is that of the
                K_j at t = 0, since the energy test is off when K_j is recomputed).
            work: Work of the loads so far, J.
        """
        d, h = self.data, self.history
        dq = np.asarray(d.qpos[self.layout.arm_qpos], dtype=float) - self.q0
        energy, spring = self.energy(dq)
        points = self.probe.arm_points()
        clear = np.array(
            [arm_clearance(points[k], w, hole, self.link_radius) for k, w, hole in self.holes]
        )
        h.t.append(float(d.time))
        h.joints.append(dq)
        h.object.append(self.probe.displacement("object"))
        for v in self.layout.vo_bodies:
            h.virtual_objects[v].append(self.probe.displacement(v))
        h.clearance.append(clear)
        h.energy.append(energy)
        h.positions.append(points)
        groups = [h.object[-1], dq] + [h.virtual_objects[v][-1] for v in self.layout.vo_bodies]
        self.monitor.update(float(d.time), np.concatenate(groups), energy, spring, work)
