"""Time histories of spatial runs: the box, the virtual object across its hole, clearances.

Runs are drawn one colour per method, MPCC solid and object-only dashed. A run whose
motion leaves the range of the others by far (e.g. ``paper``, whose K_j has free modes
that let the arms drift) is drawn but does not set the axis limits; the legend says how
far it went. Millimetres and milliradians on the axes, seconds on the time axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from mpcc.simulation.result import SimulationResult
from mpcc.types import Vector


@dataclass(frozen=True)
class Run:
    """A run to draw: its label, result, colour and whether it sets the axis limits."""

    label: str
    result: SimulationResult
    color: str
    object_only: bool
    sets_limits: bool = True


def _series(r: SimulationResult, point: str) -> np.ndarray:
    h = r.history
    return h.array("object") if point == "object" else h.vo(point)


def _limits(ax: Axes, values: list[np.ndarray]) -> None:
    if not values:
        return
    lo = min(float(v.min()) for v in values)
    hi = max(float(v.max()) for v in values)
    pad = 0.08 * max(hi - lo, 1e-9)
    ax.set_ylim(lo - pad, hi + pad)


def _panel(
    ax: Axes,
    runs: Sequence[Run],
    values: Sequence[np.ndarray],
    ylabel: str,
    target: float | None = None,
    unit: str = "",
) -> None:
    limits = []
    for run, v in zip(runs, values, strict=True):
        t = run.result.history.array("t")
        label = run.label
        if not run.sets_limits:
            label += f" (reaches {np.abs(v).max():.3g} {unit})".replace(" )", ")")
        ax.plot(t, v, color=run.color, ls="--" if run.object_only else "-", lw=1.5, label=label)
        if run.sets_limits:
            limits.append(v)
    if target is not None:
        ax.axhline(target, color="k", ls=":", lw=1.0, label="C*·F")
        limits.append(np.array([target]))
    _limits(ax, limits)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)


def plot_spatial_displacements(
    runs: Sequence[Run],
    vos: Sequence[str],
    target: Vector | None,
    path: str | Path,
    title: str,
) -> Path:
    """Box translation (dx, dy, dz, mm) and, for each virtual object, its motion across
    its own z axis (√(dx² + dy²), mm), along it (dz, mm) and its tilt (√(rx² + ry²), mrad),
    against time; one row each.

    Args:
        runs: The runs.
        vos: The virtual objects to show (none: only the box).
        target: C*·F for the box ``(6,)`` (m, rad), drawn dotted; None to omit.
        path: Output PNG.
        title: Figure title.
    """
    rows = 1 + len(vos)
    fig, axes = plt.subplots(rows, 3, figsize=(13, 3.6 * rows), sharex=True, squeeze=False)
    for i, c in enumerate(("dx", "dy", "dz")):
        vals = [1e3 * _series(r.result, "object")[:, i] for r in runs]
        _panel(
            axes[0, i],
            runs,
            vals,
            f"box {c} (mm)",
            None if target is None else 1e3 * float(target[i]),
            "mm",
        )
    axes[0, 0].set_title("box, its frame at t = 0", loc="left", fontsize=9)
    for k, vo in enumerate(vos, start=1):
        s = [_series(r.result, vo) for r in runs]
        lateral = [1e3 * np.hypot(x[:, 0], x[:, 1]) for x in s]
        along = [1e3 * x[:, 2] for x in s]
        tilt = [1e3 * np.hypot(x[:, 3], x[:, 4]) for x in s]
        _panel(axes[k, 0], runs, lateral, f"{vo} across its axis (mm)", unit="mm")
        _panel(axes[k, 1], runs, along, f"{vo} along its axis dz (mm)", unit="mm")
        _panel(axes[k, 2], runs, tilt, f"{vo} tilt √(rx²+ry²) (mrad)", unit="mrad")
        axes[k, 0].set_title(f"{vo}, its frame at t = 0 (z along the link)", loc="left", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, framealpha=0.9)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0.14 / rows, 1, 1))
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_arm_clearances(
    runs: Sequence[Run], arms: Sequence[str], path: str | Path, title: str
) -> Path:
    """Each arm's clearance to the rim of its wall hole (m, :mod:`mpcc.simulation.spatial.wall`)
    against time, as its change from t = 0 in mm, one panel per arm; the clearance at t = 0
    is in the panel's title."""
    fig, axes = plt.subplots(1, len(arms), figsize=(6.2 * len(arms), 3.8), squeeze=False)
    for k, arm in enumerate(arms):
        ax = axes[0, k]
        vals = []
        c0 = None
        for r in runs:
            c = r.result.history.array("clearance")[:, k]
            c0 = float(c[0])
            vals.append(1e3 * (c - c[0]))
        _panel(ax, runs, vals, "clearance change from t = 0 (mm)", unit="mm")
        ax.axhline(0.0, color="0.5", lw=0.8)
        start = "" if c0 is None else f", {1e3 * c0:.1f} mm at t = 0"
        ax.set_title(f"arm {arm}: clearance to its hole's rim{start}", fontsize=9)
        ax.set_xlabel("time t (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, framealpha=0.9)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
