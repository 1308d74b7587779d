"""Plot of the controlled points' step responses: measured, predicted, desired (SI)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from mpcc.simulation.step_response import PointStep


def plot_step_responses(steps: list[PointStep], path: str | Path, title: str) -> Path:
    """One panel per point: displacement along its body x axis (mm) against time (s),
    MuJoCo's measured trace, the linearised closed chain's prediction and the desired
    per-point model; saved as ``path`` (PNG)."""
    fig, axes = plt.subplots(1, len(steps), figsize=(5.5 * len(steps), 3.8), squeeze=False)
    for ax, s in zip(axes[0], steps, strict=True):
        ax.plot(s.t, 1e3 * s.y_measured, lw=2.2, color="0.6", label="measured (MuJoCo)")
        ax.plot(s.t, 1e3 * s.y_predicted, "--", color="C0", label="predicted (closed chain)")
        if s.y_desired is not None:
            ax.plot(s.t, 1e3 * s.y_desired, ":", color="C3", lw=1.8, label="desired (per point)")
        m = s.measured
        ax.set_title(
            f"{s.point}: {s.force:.3g} N step — ω = {m.omega:.3g} rad/s, ζ = {m.zeta:.2f}, "
            f"overshoot {100 * m.overshoot:.1f} %",
            fontsize=9,
        )
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{s.point} displacement along its x axis (mm)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
