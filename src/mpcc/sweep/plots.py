"""Maps of a sweep over its first two varied parameters (matplotlib, Agg).

Each map shows one slice: the other parameters at the stored value nearest the
scenario's (offset 0, scale 1, the first contact set; a virtual object's offset: the
middle stored value).
Files written into the results directory:
``realisable.png`` (per method), ``error_max.png`` (per method, the largest relative
block error of C_true), ``k_max.png`` (per method, log scale, N·m/rad).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

LABELS = {
    "offset_x": "object offset x [m]",
    "offset_y": "object offset y [m]",
    "offset_z": "object offset z [m]",
    "offset_angle": "object offset angle [rad]",
    "offset_rx": "object rotation offset about x [rad]",
    "offset_ry": "object rotation offset about y [rad]",
    "offset_rz": "object rotation offset about z [rad]",
    "compliance_scale": "C* scale [1]",
    "contacts": "contact set [index into vary.contacts]",
}


def _label(name: str) -> str:
    if name.startswith("vo_offset_"):
        return f"{name.removeprefix('vo_offset_')} offset on its link [m]"
    if name.startswith("compliance_scale_"):
        return f"C* scale of block {name.removeprefix('compliance_scale_')} [1]"
    return LABELS[name]


def _parameters(table: pd.DataFrame) -> list[str]:
    return [
        n for n in table.columns if n in LABELS or n.startswith(("vo_offset_", "compliance_scale_"))
    ]


def _slice(table: pd.DataFrame, axes: list[str]) -> pd.DataFrame:
    """The rows with every parameter off ``axes`` at one value: nearest 0 for a pose
    offset, 1 for the C* scale, the middle stored value for a virtual object's offset."""
    keep = np.ones(len(table), dtype=bool)
    for name in _parameters(table):
        if name in axes:
            continue
        values = table[name].to_numpy()
        levels = np.unique(values)
        if name.startswith("vo_offset_"):
            ref = levels[levels.size // 2]
        else:
            ref = 1.0 if name == "compliance_scale" else 0.0
        keep &= values == levels[np.argmin(np.abs(levels - ref))]
    return table[keep]


def _grid(part: pd.DataFrame, axes: list[str], column: str):  # type: ignore[no-untyped-def]
    pivot = part.pivot_table(index=axes[1], columns=axes[0], values=column, aggfunc="mean")
    return pivot.columns.to_numpy(), pivot.index.to_numpy(), pivot.to_numpy(dtype=float)


def write_maps(
    table: pd.DataFrame, varied: list[str], methods: Sequence[str], out: str | Path
) -> list[Path]:
    """Write the maps; returns their paths (none when fewer than two parameters vary)."""
    if len(varied) < 2:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    axes = varied[:2]
    part = _slice(table, axes)
    rest = ", ".join(f"{n} = {part[n].iloc[0]:.3g}" for n in _parameters(part) if n not in axes)
    paths = []
    for field, title, unit in (
        ("realisable", "C* realised (1) or not (0); closure failed: blank", "1"),
        ("error_max", "largest relative block error of C_true", "1"),
        ("k_max", "largest eigenvalue of K_j", "N·m/rad"),
    ):
        fig, axs = plt.subplots(1, len(methods), figsize=(5.2 * len(methods), 4.2), squeeze=False)
        for ax, method in zip(axs[0], methods, strict=True):
            col = part[f"{method}_{field}"].astype(float).where(part["closed"])
            x, y, z = _grid(part.assign(v=col), axes, "v")
            norm = LogNorm() if field == "k_max" and np.nanmin(z) > 0 else None
            flag = field == "realisable"
            mesh = ax.pcolormesh(
                x,
                y,
                z,
                shading="nearest",
                norm=norm,
                cmap="RdYlGn" if flag else "viridis",
                vmin=0.0 if flag else None,
                vmax=1.0 if flag else None,
            )
            fig.colorbar(mesh, ax=ax, label=f"{method} {field} [{unit}]")
            ax.set_xlabel(_label(axes[0]))
            ax.set_ylabel(_label(axes[1]))
            ax.set_title(f"{method}: {title}", fontsize=9)
        fig.suptitle(rest, fontsize=9)
        fig.tight_layout()
        path = Path(out) / f"{field}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
