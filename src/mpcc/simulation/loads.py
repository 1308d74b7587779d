"""The ``load`` setting, for either task space: wrenches of l = 3 (planar) or 6 numbers.

``{object: w, virtual_objects: {<vo>: w}, squeeze: f}`` with w ``[fx, fy, m]`` (N, N, N·m)
in a planar scenario and ``[fx, fy, fz, mx, my, mz]`` (N, N·m) in a spatial one, world axes,
at the object's origin or the virtual object's point; ``squeeze`` (N ≥ 0) is not simulated.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mpcc.simulation.errors import SimulationError

WRENCH = {3: "[fx, fy, m] (N, N, N·m)", 6: "[fx, fy, fz, mx, my, mz] (N, N·m, world axes)"}
"""How a wrench of each task dimension is written, for the messages."""
_SHORT = {3: ("[fx, fy, m]", "[fx, fy, m]"), 6: ("[...]", "6 numbers")}


def parse_wrench(v: Any, key: str, dim: int) -> tuple[float, ...]:
    """A finite wrench of ``dim`` numbers (3: [fx, fy, m]; 6: [fx, fy, fz, mx, my, mz]).

    Raises:
        SimulationError: Not ``dim`` finite numbers; ``key`` names the setting.
    """
    if (
        not isinstance(v, list | tuple | np.ndarray)
        or len(v) != dim
        or any(isinstance(x, bool) or not isinstance(x, int | float) for x in v)
        or not all(math.isfinite(x) for x in v)
    ):
        raise SimulationError(f"must be {WRENCH[dim]}, got {v!r}", field=key)
    return tuple(float(x) for x in v)


def parse_loads(
    spec: Any, point_names: list[str], dim: int
) -> tuple[dict[str, tuple[float, ...]], float]:
    """The loads of a ``load`` mapping and its squeeze.

    Args:
        spec: The ``load`` mapping.
        point_names: Valid targets: the virtual objects' names and ``"object"``.
        dim: Task dimension l (3 planar, 6 spatial): numbers per wrench.

    Returns:
        Point name → wrench ``(dim,)`` (N, N·m; world axes, at full profile), and the
        squeeze, N.

    Raises:
        SimulationError: A bad key, target or value; the message names it.
    """
    key = "simulation.load"
    short, each = _SHORT[dim]
    if not isinstance(spec, dict):
        raise SimulationError(f"must be {{object: {short}, virtual_objects: {{...}}}}", field=key)
    for k in spec:
        if k not in ("object", "virtual_objects", "squeeze"):
            raise SimulationError(
                f"unknown key {k!r}; keys are object, virtual_objects, squeeze", field=key
            )
    out: dict[str, tuple[float, ...]] = {}
    if spec.get("object") is not None:
        out["object"] = parse_wrench(spec["object"], f"{key}.object", dim)
    vos = spec.get("virtual_objects") or {}
    if not isinstance(vos, dict):
        raise SimulationError(f"must map names to {each}", field=f"{key}.virtual_objects")
    for name, w in vos.items():
        if name not in point_names or name == "object":
            valid = ", ".join(p for p in point_names if p != "object") or "(none)"
            raise SimulationError(
                f"unknown virtual object {name!r}; virtual objects are {valid}",
                field=f"{key}.virtual_objects",
            )
        out[name] = parse_wrench(w, f"{key}.virtual_objects.{name}", dim)
    squeeze = spec.get("squeeze") or 0.0
    if isinstance(squeeze, bool) or not isinstance(squeeze, int | float) or squeeze < 0:
        raise SimulationError("must be a number ≥ 0 (N)", field=f"{key}.squeeze")
    return out, float(squeeze)
