"""The ``load`` setting, for either task space: wrenches of l = 3 (planar) or 6 numbers.

``{frame: world, object: w, virtual_objects: {<vo>: w}, squeeze: f}`` with w ``[fx, fy, m]``
(N, N, N·m) in a planar scenario and ``[fx, fy, fz, mx, my, mz]`` (N, N·m) in a spatial
one, at the object's origin or the virtual object's point, in world axes, or with
``frame: body`` in each body's axes at t = 0 (a dead load: :func:`to_world_axes` turns it
into world axes once, :mod:`mpcc.analysis.load_frames`); ``squeeze`` (N ≥ 0) is not
simulated.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from mpcc.analysis.load_frames import FRAMES, loads_to_world
from mpcc.scenario.ranges import WRENCH as LOAD_RANGE
from mpcc.simulation.errors import SimulationError
from mpcc.types import Matrix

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
    top = max(abs(float(x)) for x in v)
    if top > LOAD_RANGE.hi:
        raise SimulationError(
            f"{top:g} is not physically plausible; {LOAD_RANGE.what} must be within "
            f"±{LOAD_RANGE.hi:g} {LOAD_RANGE.unit}",
            field=key,
        )
    return tuple(float(x) for x in v)


def to_world_axes(spec: Any, rotations: Mapping[str, Matrix], dim: int, key: str) -> Any:
    """A ``load`` mapping with its wrenches in world axes (``frame`` dropped).

    Wrenches that are not ``dim`` numbers and targets that are not controlled bodies are
    left as they are, for :func:`parse_loads` to refuse with its messages.

    Args:
        spec: The mapping (anything else is returned unchanged).
        rotations: Point → its world rotation at t = 0 ``(3, 3)``.
        dim: Numbers per wrench (3 planar, 6 spatial).
        key: The setting's name, for the messages (``simulation.load``, ``load``).

    Raises:
        SimulationError: ``frame`` is neither ``world`` nor ``body``.
    """
    if not isinstance(spec, dict) or "frame" not in spec:
        return spec
    frame = spec["frame"]
    if frame not in FRAMES:
        raise SimulationError(f"must be {' or '.join(FRAMES)}, got {frame!r}", field=f"{key}.frame")
    out = {k: v for k, v in spec.items() if k != "frame"}

    def turned(point: str, w: Any) -> Any:
        try:
            wrench = parse_wrench(w, key, dim)
        except SimulationError:
            return w
        if point not in rotations:
            return w
        return [float(x) for x in loads_to_world({point: wrench}, frame, rotations)[point]]

    if out.get("object") is not None:
        out["object"] = turned("object", out["object"])
    if isinstance(out.get("virtual_objects"), dict):
        out["virtual_objects"] = {n: turned(n, w) for n, w in out["virtual_objects"].items()}
    return out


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
        if k not in ("frame", "object", "virtual_objects", "squeeze"):
            raise SimulationError(
                f"unknown key {k!r}; keys are frame, object, virtual_objects, squeeze", field=key
            )
    if spec.get("frame", "world") != "world":
        raise SimulationError(
            "a body-frame load needs the bodies' rotations (to_world_axes)", field=f"{key}.frame"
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
