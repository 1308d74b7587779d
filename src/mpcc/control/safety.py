r"""What keeps both servos (:class:`~mpcc.control.Controller`,
:class:`~mpcc.control.SpatialController`) safe on a real robot.

* **The measurement.** q (rad) and dq (rad/s) must be finite. A NaN or an infinity either
  raises :class:`~mpcc.errors.MeasurementError` naming the input and the joint
  (``on_bad_measurement="raise"``, the default) or, with ``"hold"``, the tick returns the
  *hold torque* and the controller reports :attr:`SafetyStatus.holding`:

  .. math:: \tau_{hold} = g(\tilde q) + \tau_o - B_j\,\tilde{\dot q},

  joint damping and gravity compensation, no stiffness: :math:`\tilde{\dot q}` is dq with
  its non-finite entries set to 0 (no damping from a velocity that is not known),
  :math:`\tilde q` is q with its non-finite entries taken from the last finite
  measurement (the reference posture before any). Planar scenarios have no gravity, so
  their hold torque is the damping alone. Nothing of an earlier tick's torque is
  replayed.
* **Effort limits.** τ is clipped to ± the joint's limit, joint by joint
  (``effort_limits``: by default the robot model's, Pinocchio's ``model.effortLimit``;
  ``inf`` where the URDF gives none, or 0). A joint within its limit is untouched; at a
  clipped joint whose feed-forward :math:`\tau_{ff}` (g(q) + τ_o; 0 planar) fits, the cut
  is the servo part's alone (gravity compensation and the object's feed-forward kept
  whole); where :math:`|\tau_{ff}|` alone exceeds the limit, τ is the limit and the tick
  is counted (:attr:`SafetyStatus.feedforward_cuts`). :attr:`SafetyStatus.saturated`
  counts, per joint, the ticks at which τ was clipped; :attr:`SafetyStatus.saturated_last`
  is the last tick's mask.
* **K_j jumps.** The relative change :math:`\|K_j(t) - K_j(t-1)\|_F / \|K_j(t-1)\|_F` of
  every tick; a tick above ``jump_threshold`` (default 0.25) is counted
  (:attr:`SafetyStatus.stiffness_jumps`), e.g. when a rank switch turns a soft direction
  into the posture stiffness.
* **Rank drops.** A tick whose stiffness rank falls below its value at the reference
  posture (``exact``: C* not realisable there, or a non-finite stiffness; ``paper``: the
  rank of β lower) is counted (:attr:`SafetyStatus.rank_drops`); its K_j is the last
  finite one (planar) or the method's least-squares answer (spatial), never a division
  by ~0: a tick whose τ comes out non-finite returns the hold torque instead.

* **A K_j filter** (optional, off by default): with a time constant T > 0 s and the tick
  period Δt (``set_safety(filter_time_constant=T, tick_period=Δt)``), τ uses
  :math:`K_f \leftarrow K_f + \alpha\,(K_j - K_f)`, :math:`\alpha = 1 - e^{-\Delta t/T}`,
  per tick (a first-order low pass, as franka's example controllers filter their gains);
  K_f starts from the K_j of the tick before the filter is set. ``K_j`` stays the
  method's, ``K_servo`` is the one τ used; the jump report is on K_j.

The order within a tick: measurement check → K_j → jump and rank reports → filter →
energy tank (when set, :mod:`mpcc.control.tank`) → τ → effort limits.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from mpcc.errors import MeasurementError, MethodError
from mpcc.types import Matrix, Vector

ON_BAD_MEASUREMENT = ("raise", "hold")
"""What a tick does with a non-finite measurement."""
JUMP_THRESHOLD = 0.25
"""Default relative K_j change (Frobenius) that counts as a jump."""
_NO_LIMIT = 1e300
"""Pinocchio's 'no limit' is the largest double; anything above this counts as none."""


class BadEntry(NamedTuple):
    """The first non-finite entry of a measurement."""

    input: str
    """``"q"`` or ``"dq"``."""
    entry: int
    joint: str
    value: float


class Saturation(NamedTuple):
    """τ after the effort limits."""

    tau: Vector
    """``(m,)`` N·m, within ± the limits."""
    mask: np.ndarray
    """``(m,)`` bool: the joints clipped."""
    feedforward_cut: bool
    """The feed-forward alone exceeded a limit (τ there is the limit, no servo)."""


class SafetyStatus(NamedTuple):
    """A controller's safety report (:attr:`mpcc.Controller.status`)."""

    holding: bool
    """The last tick returned the hold torque (a non-finite measurement, hold mode)."""
    hold_ticks: int
    saturated: np.ndarray
    """``(m,)`` int: per joint, the ticks at which τ was clipped at its effort limit."""
    saturated_last: np.ndarray
    """``(m,)`` bool: the joints clipped at the last tick."""
    feedforward_cuts: int
    """Ticks at which the feed-forward alone exceeded a limit."""
    stiffness_jump: float
    """The last tick's relative K_j change (Frobenius)."""
    stiffness_jumps: int
    """Ticks whose relative K_j change exceeded the jump threshold."""
    rank: float
    """The last tick's rank (of the point map for ``exact``, of β for ``paper``)."""
    reference_rank: float
    """The rank at the reference posture."""
    rank_drops: int
    """Ticks whose rank fell below the reference rank."""


def first_bad(q: Vector, dq: Vector) -> BadEntry | None:
    """The first non-finite entry of q, then of dq; None when both are finite."""
    for name, v in (("q", q), ("dq", dq)):
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            i = int(bad[0])
            return BadEntry(name, i, "", float(v[i]))
    return None


def measurement_error(bad: BadEntry, joints: list[str]) -> MeasurementError:
    """The one-line error for a non-finite measurement entry."""
    joint = joints[bad.entry] if bad.entry < len(joints) else str(bad.entry)
    return MeasurementError(
        f"entry {bad.entry} (joint {joint}) is {bad.value}: a measurement must be finite "
        "(set_safety(on_bad_measurement='hold') returns the hold torque instead)",
        field=bad.input,
    )


def hold_torque(B_j: Matrix, dq: Vector, feedforward: Vector | None = None) -> Vector:
    r"""The hold torque ``(m,)`` N·m: :math:`\tau_{ff} - B_j\tilde{\dot q}` (module
    docstring), dq's non-finite entries set to 0."""
    v = np.where(np.isfinite(dq), dq, 0.0)
    tau = -(B_j @ v)
    return tau if feedforward is None else tau + feedforward


def saturate(tau: Vector, limits: Vector, feedforward: Vector | None = None) -> Saturation:
    r"""τ clipped to ±``limits``, joint by joint: where the feed-forward fits
    (:math:`|\tau_{ff}| \le \tau_{max}`) the cut is the servo part's alone (τ lies between
    :math:`\tau_{ff}` and the unclipped τ); where it does not, τ is the limit.

    Args:
        tau: The servo's torque ``(m,)`` N·m, feed-forward included.
        limits: ``(m,)`` N·m, positive (``inf``: none).
        feedforward: The feed-forward within ``tau`` ``(m,)`` (g(q) + τ_o), to report a
            clipped joint where it alone exceeds the limit; None: 0.
    """
    mask = np.abs(tau) > limits
    if not mask.any():
        return Saturation(tau, mask, False)
    cut = feedforward is not None and bool(np.any(mask & (np.abs(feedforward) > limits)))
    return Saturation(np.clip(tau, -limits, limits), mask, cut)


def relative_jump(K_old: Matrix, K_new: Matrix) -> float:
    r""":math:`\|K_{new} - K_{old}\|_F / \|K_{old}\|_F` (0 when K_old is 0)."""
    n = float(np.linalg.norm(K_old))
    return float(np.linalg.norm(K_new - K_old)) / n if n > 0 else 0.0


def model_effort_limits(effort: Vector, m: int) -> Vector:
    """Effort limits ``(m,)`` N·m from Pinocchio's ``model.effortLimit``: ``inf`` where it
    gives none (its largest double, a non-finite or a non-positive value) or has not m
    entries."""
    e = np.asarray(effort, dtype=float).ravel()
    if e.shape != (m,):
        return np.full(m, np.inf)
    return np.where(np.isfinite(e) & (e > 0) & (e < _NO_LIMIT), e, np.inf)


def check_limits(limits: Vector | float, m: int) -> Vector:
    """Effort limits ``(m,)`` from a number or m numbers, N·m, positive (``inf``: none).

    Raises:
        MethodError: Not one or m positive numbers (field ``effort_limits``).
    """
    a = np.array(limits, dtype=float)
    if a.ndim == 0:
        a = np.full(m, float(a))
    if a.shape != (m,):
        raise MethodError(f"must be one or {m} numbers, got shape {a.shape}", field="effort_limits")
    if np.isnan(a).any() or (a <= 0).any():
        raise MethodError("must be positive N·m (inf: no limit)", field="effort_limits")
    return a


@dataclass
class Guard:
    """The safety state of one controller: its settings and its counters.

    Args:
        joints: Joint names (the messages name them).
        limits: Effort limits ``(m,)`` N·m.
    """

    joints: list[str]
    limits: Vector
    on_bad_measurement: str = "raise"
    jump_threshold: float = JUMP_THRESHOLD
    filter_time_constant: float = 0.0
    """The K_j filter's time constant, s (0: no filter)."""
    tick_period: float = 1e-3
    """The period of the ticks, s (for the filter's gain)."""
    hold_ticks: int = 0
    holding: bool = False
    saturated: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    saturated_last: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    feedforward_cuts: int = 0
    stiffness_jump: float = 0.0
    stiffness_jumps: int = 0
    rank: float = float("nan")
    reference_rank: float = float("nan")
    rank_drops: int = 0

    def __post_init__(self) -> None:
        m = len(self.joints)
        self.saturated = np.zeros(m, dtype=np.int64)
        self.saturated_last = np.zeros(m, dtype=bool)

    @property
    def filter_gain(self) -> float:
        r"""The filter's gain per tick :math:`\alpha = 1 - e^{-\Delta t / T}` (1: no filter)."""
        T = self.filter_time_constant
        return 1.0 if T == 0 else -math.expm1(-self.tick_period / T)

    def configure(
        self,
        on_bad_measurement: str | None,
        effort_limits: Vector | float | None,
        jump_threshold: float | None,
        filter_time_constant: float | None = None,
        tick_period: float | None = None,
    ) -> None:
        """Change the settings given (None: keep).

        Raises:
            MethodError: An unknown mode, bad limits or a negative threshold.
        """
        if on_bad_measurement is not None:
            if on_bad_measurement not in ON_BAD_MEASUREMENT:
                raise MethodError(
                    f"must be one of {', '.join(ON_BAD_MEASUREMENT)}, got {on_bad_measurement!r}",
                    field="on_bad_measurement",
                )
            self.on_bad_measurement = on_bad_measurement
        if effort_limits is not None:
            self.limits = check_limits(effort_limits, len(self.joints))
        if jump_threshold is not None:
            if not float(jump_threshold) >= 0:
                raise MethodError("must be a number ≥ 0", field="jump_threshold")
            self.jump_threshold = float(jump_threshold)
        if filter_time_constant is not None:
            T = float(filter_time_constant)
            if not (math.isfinite(T) and T >= 0):
                raise MethodError(
                    "must be a finite number of seconds ≥ 0 (0: no filter)",
                    field="filter_time_constant",
                )
            self.filter_time_constant = T
        if tick_period is not None:
            dt = float(tick_period)
            if not (math.isfinite(dt) and dt > 0):
                raise MethodError("must be a finite number of seconds > 0", field="tick_period")
            self.tick_period = dt

    def bad_measurement(
        self,
        q: Vector,
        dq: Vector,
        B_j: Matrix,
        feedforward: Callable[[Vector], Vector] | None,
        q_last: Vector,
    ) -> Vector:
        """A non-finite q or dq: raise, or the hold torque (clipped to the limits) in hold
        mode. ``feedforward(q̃)`` gives g + τ_o at q̃ (q's non-finite entries from
        ``q_last``).

        Raises:
            MeasurementError: In ``raise`` mode, naming the input and the joint.
        """
        bad = first_bad(q, dq)
        if bad is None:  # pragma: no cover - called only on a non-finite measurement
            raise MethodError("the measurement is finite", field="q")
        if self.on_bad_measurement == "raise":
            raise measurement_error(bad, self.joints)
        ff = None
        if feedforward is not None:
            ff = feedforward(np.where(np.isfinite(q), q, q_last))
        tau = hold_torque(B_j, dq, ff)
        self.hold_ticks += 1
        self.holding = True
        return self.limit(tau, ff)

    def limit(self, tau: Vector, feedforward: Vector | None = None) -> Vector:
        """τ within the limits (:func:`saturate`), counted."""
        s = saturate(tau, self.limits, feedforward)
        self.record_saturation(s.mask, s.feedforward_cut)
        return s.tau

    def record_saturation(self, mask: np.ndarray, feedforward_cut: bool = False) -> None:
        """Count one tick's clipped joints (``mask`` ``(m,)``, nonzero = clipped)."""
        self.saturated_last = np.asarray(mask) != 0
        self.saturated += self.saturated_last
        self.feedforward_cuts += bool(feedforward_cut)

    def record_jump(self, jump: float) -> None:
        """Record one tick's relative K_j change."""
        self.stiffness_jump = jump
        if jump > self.jump_threshold:
            self.stiffness_jumps += 1

    def record_rank(self, rank: float, dropped: bool | None = None) -> None:
        """Record one tick's rank; a drop below the reference rank (or ``dropped``)."""
        self.rank = rank
        if dropped if dropped is not None else rank < self.reference_rank:
            self.rank_drops += 1

    def status(
        self,
        holding: bool,
        saturated_last: bool,
        stiffness_jump: float | None = None,
        rank: float | None = None,
    ) -> SafetyStatus:
        """The report (copies), with the last tick's holding and saturation flags (and its
        jump and rank where the caller keeps them; None: the recorded ones)."""
        m = len(self.joints)
        return SafetyStatus(
            holding=holding,
            hold_ticks=self.hold_ticks,
            saturated=self.saturated.copy(),
            saturated_last=self.saturated_last.copy() if saturated_last else np.zeros(m, bool),
            feedforward_cuts=self.feedforward_cuts,
            stiffness_jump=self.stiffness_jump if stiffness_jump is None else stiffness_jump,
            stiffness_jumps=self.stiffness_jumps,
            rank=self.rank if rank is None else rank,
            reference_rank=self.reference_rank,
            rank_drops=self.rank_drops,
        )

    def reset(self) -> None:
        """Zero the counters (the settings stay)."""
        m = len(self.joints)
        self.hold_ticks = self.feedforward_cuts = self.stiffness_jumps = self.rank_drops = 0
        self.holding = False
        self.saturated = np.zeros(m, dtype=np.int64)
        self.saturated_last = np.zeros(m, dtype=bool)
        self.stiffness_jump = 0.0


__all__ = [
    "JUMP_THRESHOLD",
    "ON_BAD_MEASUREMENT",
    "BadEntry",
    "Guard",
    "SafetyStatus",
    "Saturation",
    "check_limits",
    "first_bad",
    "hold_torque",
    "measurement_error",
    "model_effort_limits",
    "relative_jump",
    "saturate",
]
