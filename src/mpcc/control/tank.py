r"""The energy that stiffness changes inject, and an energy tank that keeps them passive.

Both servos (:class:`~mpcc.control.Controller`, :class:`~mpcc.control.SpatialController`)
change the stiffness τ uses at every tick: K_j is recomputed at the measured posture, C*
may be changed between ticks, the K_j filter moves. With e = q_ref − q, the servo's spring
stores :math:`V = \tfrac12 e^TKe`; while K is constant the spring is conservative, and a
change :math:`K_k \to K_{k+1}` at the tick's e injects

.. math:: \Delta E_k = \tfrac12\,e_k^T(K_{k+1} - K_k)\,e_k

(positive or negative). Over a run, the closed chain's kinetic energy plus V obeys
:math:`E(t) - E(0) = W_{load} - \int \dot q^TB_j\dot q\,dt + \sum_k \Delta E_k` (up to
the sampling of the ticks): a stiffness that changes can pump energy in, as a swing is
pumped. Changes of a positive semidefinite B_j need no account: damping only dissipates,
whatever its value.

**The tank** (Ferraguti, Secchi, Fantuzzi, "A tank-based approach to impedance control
with variable stiffness", ICRA 2013; its energy form, with the tank's level T in J in
place of the state x_t, :math:`T = \tfrac12 x_t^2`). Per tick, in this order:

1. **fill**: the tank gains what the servo's damping removed over the last period, as the
   sampled servo delivered it. With :math:`\Delta q = q_k - q_{k-1}` and
   :math:`u = K_ae - \tau_{servo}` of the last tick (τ_servo the delivered torque, after
   the effort limits, without g(q) + τ_o; u = B_j dq when nothing was clipped):

   .. math:: L_k = u^T\Delta q - \tfrac12\,\Delta q^TK_a\Delta q .

   Under a zero-order hold this is exactly the energy the spring-damper took out of the
   chain over the period (the kinetic energy gains τ_servoᵀΔq, the spring's changes by
   :math:`-e^TK_a\Delta q + \tfrac12\Delta q^TK_a\Delta q`); its first order is
   :math:`\dot q^TB_j\dot q\,\Delta t`, the rest charges the hold (a held spring torque
   injects ½ΔqᵀK_aΔq) and the clipping. A positive L_k is scaled by
   ``dissipation_fraction`` (Ferraguti's σ, as a fraction), a negative one is taken
   whole; T never exceeds ``max_energy`` (the excess is dropped, which only dissipates);
2. **draw**: the change the servo asks for, :math:`\Delta K = K_{target} - K_a` (K_a: the
   stiffness the previous τ used), costs :math:`\Delta E = \tfrac12 e^T\Delta K e`. It is
   applied whole while the tank holds that energy; otherwise the largest passive part of
   it, :math:`K_a \leftarrow K_a + s\,\Delta K` with :math:`s = T/\Delta E`, which empties
   the tank (s = 0 keeps the previous K_a). A change that releases energy (ΔE < 0) is
   applied whole and the energy goes to the tank.

So :math:`H = E_{kin} + \tfrac12 e^TK_ae + T` never exceeds its start plus the loads'
work, for the sampled servo: the tank pays every injection, and it only ever holds T(0)
and energy already dissipated.

*Why the scaled change.* Ferraguti's controller routes the variable part of the stiffness
through the tank's port and drops it when the tank runs dry. Per tick the same budget
admits any fraction s of the change; the largest, s = T/ΔE, is the passive part closest to
what the method asks, it contains "keep the previous K" (s = 0) as the empty-tank case, and
a convex combination of two positive semidefinite stiffnesses stays positive semidefinite.
The part refused is asked for again at the next tick (ΔK is measured from K_a).

Modes: ``off`` (default: nothing is computed, τ is the servo's); ``account`` (τ
unchanged, the injected and dissipated energy summed, no tank); ``on`` (the tank gates the
changes, τ uses K_a).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from mpcc.errors import MethodError
from mpcc.types import Matrix, Vector

TANK_MODES = ("off", "account", "on")
"""What the energy account does: nothing, measure, or measure and gate."""
MAX_ENERGY = 1.0
"""Default T_max, J."""


class EnergyReport(NamedTuple):
    """A servo's energy account (:attr:`mpcc.Controller.energy`), J."""

    mode: str
    """``off``, ``account`` or ``on``."""
    tank: float
    """The tank's level T, J (NaN unless ``on``)."""
    injected: float
    r"""Net energy the applied stiffness changes put into the spring,
    :math:`\sum_k \tfrac12 e_k^T(K_{k+1} - K_k)e_k`, J."""
    dissipated: float
    r"""Energy the servo's damping removed, as delivered by the sampled servo,
    :math:`\sum_k L_k` (module docstring; ≈ :math:`\int\dot q^TB_j\dot q\,dt`), J."""
    spring: float
    r"""The spring's energy at the last tick, :math:`\tfrac12 e^TK_ae`, J."""
    limited_ticks: int
    """Ticks at which the tank applied only part of the change (s < 1)."""
    ticks: int
    """Ticks accounted."""


@dataclass
class EnergyTank:
    """The account of one servo (module docstring).

    Args:
        mode: One of :data:`TANK_MODES`.
        K: The stiffness τ uses when the account starts ``(m, m)``, N·m/rad.
        initial_energy: T(0), J.
        max_energy: T_max, J.
        dissipation_fraction: The fraction of the dissipation fed to the tank, in [0, 1].
    """

    mode: str
    K: Matrix
    initial_energy: float
    max_energy: float
    dissipation_fraction: float
    level: float = field(init=False)
    injected: float = 0.0
    dissipated: float = 0.0
    spring: float = 0.0
    limited_ticks: int = 0
    ticks: int = 0
    _q: Vector | None = None
    """The last accounted tick's q, rad (None: no period to account)."""
    _u: Vector = field(default_factory=lambda: np.zeros(0))
    """K_a e − τ_servo of the last tick, N·m: the torque the spring did not deliver."""
    _Ke: Vector = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        self.K = np.array(self.K, dtype=float)
        self.level = self.initial_energy

    @property
    def gating(self) -> bool:
        """The tank decides the stiffness τ uses (mode ``on``)."""
        return self.mode == "on"

    def step(self, K_target: Matrix, q: Vector, e: Vector) -> Matrix:
        """One tick: the last period's dissipation, then this tick's change; returns the
        stiffness τ uses ``(m, m)`` (the account's own array).

        Args:
            K_target: The stiffness the servo asks for ``(m, m)``, N·m/rad.
            q: The measured posture ``(m,)``, rad.
            e: q_ref − q ``(m,)``, rad.
        """
        if self._q is not None:
            self._fill(self._period_loss(q))
        dK = K_target - self.K
        dE = 0.5 * float(e @ dK @ e)
        s = 1.0
        if self.gating and dE > 0.0 and dE > self.level:
            s = max(self.level, 0.0) / dE
            self.limited_ticks += 1
        if s == 1.0:
            self.K[:] = K_target
        else:
            self.K += s * dK
        self.injected += s * dE
        if self.gating:
            self.level = min(self.level - s * dE, self.max_energy)
        self._Ke = self.K @ e
        self.spring = 0.5 * float(e @ self._Ke)
        self._q = np.array(q, dtype=float)
        self.ticks += 1
        return self.K

    def delivered(self, tau_servo: Vector) -> None:
        """The servo torque this tick delivers ``(m,)``, N·m, after the effort limits and
        without the feed-forward (g(q) + τ_o)."""
        self._u = self._Ke - tau_servo

    def skip(self) -> None:
        """A tick outside the account (the hold torque): the period before the next tick
        is not accounted."""
        self._q = None

    def _period_loss(self, q: Vector) -> float:
        r"""What the servo's damping removed over the last period, J:
        :math:`u^T\Delta q - \tfrac12\Delta q^TK_a\Delta q` (module docstring)."""
        assert self._q is not None
        dq = q - self._q
        return float(self._u @ dq) - 0.5 * float(dq @ self.K @ dq)

    def _fill(self, loss: float) -> None:
        self.dissipated += loss
        if self.gating:
            gain = self.dissipation_fraction * loss if loss > 0 else loss
            self.level = min(self.level + gain, self.max_energy)

    def report(self) -> EnergyReport:
        """The account so far."""
        return EnergyReport(
            mode=self.mode,
            tank=self.level if self.gating else math.nan,
            injected=self.injected,
            dissipated=self.dissipated,
            spring=self.spring,
            limited_ticks=self.limited_ticks,
            ticks=self.ticks,
        )


def make_tank(
    K: Matrix,
    mode: str,
    initial_energy: float | None,
    max_energy: float,
    dissipation_fraction: float,
) -> EnergyTank | None:
    """A new account (None for ``off``), its settings checked.

    Args:
        K: The stiffness τ uses now ``(m, m)``, N·m/rad.
        mode: One of :data:`TANK_MODES`.
        initial_energy: T(0), J, in [0, max_energy]; None: max_energy.
        max_energy: T_max, J, > 0 (``inf``: no bound).
        dissipation_fraction: In [0, 1].

    Raises:
        MethodError: An unknown mode, or a setting out of its range (naming it).
    """
    if mode not in TANK_MODES:
        raise MethodError(f"must be one of {', '.join(TANK_MODES)}, got {mode!r}", field="mode")
    top = float(max_energy)
    if not top > 0:
        raise MethodError(f"must be > 0 J (inf: no bound), got {max_energy!r}", field="max_energy")
    if initial_energy is None and math.isinf(top):
        raise MethodError("give T(0), J, when max_energy is inf", field="initial_energy")
    T0 = top if initial_energy is None else float(initial_energy)
    if not (0.0 <= T0 <= top and math.isfinite(T0)):
        raise MethodError(
            f"must be finite, in [0, max_energy = {top:g}] J, got {initial_energy!r}",
            field="initial_energy",
        )
    f = float(dissipation_fraction)
    if not 0.0 <= f <= 1.0:
        raise MethodError(
            f"must be in [0, 1], got {dissipation_fraction!r}", field="dissipation_fraction"
        )
    if mode == "off":
        return None
    return EnergyTank(mode, K, T0, top, f)


__all__ = ["MAX_ENERGY", "TANK_MODES", "EnergyReport", "EnergyTank", "make_tank"]
