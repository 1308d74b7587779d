"""Time histories (the paper's Fig. 6b/7b), clearances and the load sweep."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from mpcc.simulation.result import SimulationResult

_LABELS = (("dx", "m"), ("dy", "m"), ("dphi", "rad"))


def plot_displacement_histories(
    runs: Sequence[tuple[str, SimulationResult]],
    point: str,
    path: str | Path,
    title: str,
) -> Path:
    """dx, dy, dphi of ``point`` (``"object"``: world axes; a virtual object: its frame at
    t = 0) against time, one line per run, with the linear prediction dashed."""
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.6), sharex=True)
    frame = "world axes" if point == "object" else f"{point} frame at t = 0"
    for k, (name, r) in enumerate(runs):
        t = r.history.array("t")
        series = r.history.array("object") if point == "object" else r.history.vo(point)
        color = f"C{k}"
        pred = r.prediction
        lin = None
        if pred is not None:
            lin = pred.object if point == "object" else pred.virtual_objects[point]
        for i, ax in enumerate(axes):
            note = " (no linear prediction: C_true unbounded)" if pred is None else ""
            ax.plot(t, series[:, i], color=color, lw=1.6, label=name + note)
            if lin is not None:
                ax.axhline(lin[i], color=color, ls="--", lw=1.0, label=f"{name}: linear C_true·F")
    suffix = "" if point == "object" else "_vo"
    for i, (c, unit) in enumerate(_LABELS):
        axes[i].set_ylabel(f"{c}{suffix} ({unit})")
        axes[i].grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t (s)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=8, framealpha=0.9)
    fig.suptitle(f"{title} ({frame})", fontsize=11)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_clearance_histories(
    runs: Sequence[tuple[str, SimulationResult]],
    link: str,
    link_names: list[str],
    path: str | Path,
    title: str,
    zoom: tuple[float, float] = (-0.08, 0.1),
) -> Path:
    """Clearance of ``link`` to the nearest obstacle against time, one line per run.

    Runs named ``"<method>: MPCC"`` and ``"<method>: object only"`` share a colour (solid and
    dashed). The y axis shows ``zoom`` (m), the range where contact is decided.
    """
    fig, ax = plt.subplots(figsize=(8.6, 4.2))
    j = link_names.index(link)
    colors: dict[str, str] = {}
    for name, r in runs:
        method = name.split(":")[0]
        color = colors.setdefault(method, f"C{len(colors)}")
        c = np.array(r.history.clearance)
        style = "--" if "object only" in name else "-"
        ax.plot(r.history.array("t"), c[:, j], style, color=color, lw=1.6, label=name)
    ax.axhline(0.0, color="k", lw=1.0, ls=":", label="contact (0 m)")
    ax.set_ylim(*zoom)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(f"clearance of {link} (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, framealpha=0.9, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.set_title(
        f"{title}\n(curves above the frame: the link is far from the obstacles)", fontsize=10
    )
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_load_sweep(
    sweep: Sequence[dict[str, object]],
    limits: dict[str, float | None],
    full_load: float,
    path: str | Path,
) -> Path:
    """Simulated over linearly predicted object displacement against the load magnitude.

    Args:
        sweep: Entries ``{"label", "load" (N, |F|), "ratio" (|dX_sim| / |dX_lin| of the
            object's translation), "diverged"}``.
        limits: Per label, the limit (buckling) load in N from the static analysis, or None.
        full_load: The paper's |f_ext|, N (marked).
        path: Output PNG path.
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.4))
    labels = list(dict.fromkeys(str(s["label"]) for s in sweep))
    for k, label in enumerate(labels):
        pts = [s for s in sweep if s["label"] == label and s.get("ratio") is not None]
        x = [float(s["load"]) for s in pts]  # type: ignore[arg-type]
        y = [float(s["ratio"]) for s in pts]  # type: ignore[arg-type]
        ax.plot(x, y, "-", color=f"C{k}", label=label)
        steady = [bool(s.get("steady")) for s in pts]
        ax.plot(
            [a for a, st in zip(x, steady, strict=True) if st],
            [b for b, st in zip(y, steady, strict=True) if st],
            "o",
            color=f"C{k}",
        )
        ax.plot(
            [a for a, st in zip(x, steady, strict=True) if not st],
            [b for b, st in zip(y, steady, strict=True) if not st],
            "o",
            mfc="none",
            color=f"C{k}",
        )
        lim = limits.get(label)
        if lim is not None:
            ax.axvline(
                lim, color=f"C{k}", ls="--", lw=1.0, label=f"{label}: limit load {lim:.3g} N"
            )
    ax.axhline(1.0, color="k", lw=1.0, ls=":", label="linear (ratio 1)")
    ax.axvline(full_load, color="0.4", lw=1.0, ls="-.", label=f"the paper's load {full_load:.3g} N")
    ax.plot([], [], "o", color="0.3", label="steady at the end")
    ax.plot([], [], "o", mfc="none", color="0.3", label="still moving at the end")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("load magnitude |f_ext| (N), direction of the paper's f_ext")
    ax.set_ylabel("|object dx, dy| simulated / linear (–)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, framealpha=0.9)
    ax.set_title("How far the response is from linear", fontsize=11)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
