"""Steady state and divergence, decided while the simulation runs.

*Divergence* is a failure, never a result. A run has diverged when

* a state is not finite, or MuJoCo flagged a bad position, velocity or acceleration (it
  then silently resets the state, which would otherwise look like a result);
* the mechanical energy grows: a damped, passive system obeys
  E(t) − W(t) ≤ E(0), with E the kinetic energy plus the servo's spring energy
  ½ dθᵀ K_j dθ and W the work of the loads; the test allows a margin of 10 % of the
  largest energy seen (skipped when the stiffness is recomputed, which is not passive);
* a displacement exceeds :data:`RUNAWAY` (metres or radians).

*Steady state* at time t: over the window [t − T_w, t], each group of displacements (the
object, each virtual object, the joints) stays within ``tolerance`` × its size of its value
at t; a group's size is at least 1 % of the largest group's (and :data:`STEADY_ATOL`), so
that a point the load barely moves is judged on the run's scale.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

RUNAWAY = 1e3
"""A displacement larger than this (m or rad) is a divergence."""
STEADY_ATOL = 1e-10
"""Smallest displacement scale of the steady-state test (m or rad)."""
ENERGY_MARGIN = 0.1
"""Allowed energy excess, as a fraction of the largest energy seen."""
BAD_STATE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)


def mujoco_failure(data: mujoco.MjData) -> str | None:
    """A message if MuJoCo reported a bad state (and reset the simulation), else None."""
    counts = data.warning.number
    for w in BAD_STATE_WARNINGS:
        if counts[w] > 0:
            return f"MuJoCo reported {mujoco.mjtWarning(w).name} at t = {data.time:.4g} s"
    return None


class FailureWatch:
    """:func:`mujoco_failure` for one run, cheap when nothing is wrong: the warning
    counters are a view fetched once (``data.warning`` builds its wrapper anew on every
    access, ~1.3 µs a call; the three counters read directly: ~0.1 µs)."""

    def __init__(self, data: mujoco.MjData) -> None:
        self.data = data
        self._counts = data.warning.number  # a view of MuJoCo's counters
        self._qpos, self._qvel, self._qacc = (int(w) for w in BAD_STATE_WARNINGS)

    def __call__(self) -> str | None:
        """A message if MuJoCo reported a bad state, else None."""
        counts = self._counts
        if counts[self._qpos] or counts[self._qvel] or counts[self._qacc]:
            return mujoco_failure(self.data)
        return None


class Monitor:
    """Watches one run.

    Args:
        window: Length T_w of the steady-state window, s.
        tolerance: Relative spread allowed over the window.
        groups: Sizes of the displacement groups, in the order of :meth:`update`'s ``x``.
        capacity: Most samples the run records.
        check_energy: Apply the energy test (the system is passive).
    """

    def __init__(
        self,
        window: float,
        tolerance: float,
        groups: list[int],
        capacity: int,
        check_energy: bool = True,
    ) -> None:
        self.window, self.tolerance, self.check_energy = window, tolerance, check_energy
        self.failure: str | None = None
        self._starts = np.cumsum([0, *groups[:-1]]).astype(int)
        self._t = np.zeros(capacity)
        self._x = np.zeros((capacity, int(sum(groups))))
        self._n = 0  # samples kept
        self._first = 0  # first sample of the window
        self._e0: float | None = None
        self._peak = 0.0

    def update(self, t: float, x: np.ndarray, energy: float, spring: float, work: float) -> None:
        """Record a sample.

        Args:
            t: Time, s.
            x: The displacement groups, concatenated (m or rad).
            energy: Kinetic plus spring energy, J.
            spring: The spring energy alone, J.
            work: Work done by the loads since t = 0, J.
        """
        if self.failure:
            return
        top = float(np.abs(x).max()) if x.size else 0.0  # NaN if any is (max propagates it)
        if not (math.isfinite(top) and math.isfinite(energy) and math.isfinite(work)):
            self.failure = f"non-finite state at t = {t:.4g} s"
            return
        if top > RUNAWAY:
            self.failure = f"displacement beyond {RUNAWAY:g} (m or rad) at t = {t:.4g} s"
            return
        if self._e0 is None:
            self._e0 = energy - work
        self._peak = max(self._peak, abs(energy), abs(work), spring)
        excess = energy - work - self._e0
        if self.check_energy and excess > ENERGY_MARGIN * self._peak + 1e-12:
            self.failure = (
                f"energy grows: {excess:.3g} J above the passive bound at t = {t:.4g} s "
                "(numerical instability)"
            )
            return
        k = self._n
        self._t[k], self._x[k] = t, x
        self._n = k + 1
        while self._t[self._first] < t - self.window:
            self._first += 1

    @property
    def diverged(self) -> bool:
        return self.failure is not None

    @property
    def steady(self) -> bool:
        """Whether the last window satisfies the steady-state test."""
        first, n = self._first, self._n
        if self.failure or n - first < 3:
            return False
        spacing = self._t[n - 1] - self._t[n - 2]  # the window is covered up to one sample
        if self._t[n - 1] - self._t[first] + spacing < self.window * (1.0 - 1e-9):
            return False
        win = self._x[first:n]
        last = win[-1]
        if last.size == 0:
            return True
        size = np.maximum.reduceat(np.abs(last), self._starts)
        scale = np.maximum(np.maximum(size, 0.01 * size.max()), STEADY_ATOL)
        spread = np.maximum.reduceat(np.abs(win - last).max(axis=0), self._starts)
        return bool(np.all(spread <= self.tolerance * scale))
