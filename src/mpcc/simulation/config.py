"""Simulation settings: the scenario's free-form ``simulation`` mapping, checked.

Keys (all optional, SI units):

==========================  ===========================  ===================================
key                         default                      meaning
==========================  ===========================  ===================================
``duration``                ``auto``                     simulated time, s; ``auto`` = 15/ω_min
                                                         (ω_min: slowest resisted mode),
                                                         clipped to [1, 120] s, plus the end
                                                         of the load profile
``timestep``                ``auto``                     s; ``auto`` = min(1e-3, 0.1/ω_max)
``damping``                 ``modal``                    B_j: ``modal`` (every mode of the
                                                         closed chain damped at
                                                         ``damping_ratio``), a number b
                                                         (b·I), m numbers (diagonal) or an
                                                         m×m matrix, N·m·s/rad
``damping_ratio``           1.0                          for ``modal``
``load``                    ``{}``                       ``{object: [fx, fy, m],
                                                         virtual_objects: {<vo>: [...]}}``:
                                                         wrenches (N, N, N·m) in **world
                                                         axes** (``frame: body``: each
                                                         body's axes at t = 0, a dead
                                                         load), at the object's origin or
                                                         the virtual object's point (the
                                                         scenario's top-level ``load``, the
                                                         declared load, wins if given;
                                                         ``squeeze`` is not simulated)
``profile``                 ``step``                     time profile s(t) of every load:
                                                         ``step`` (s = 1 from t = 0),
                                                         ``{ramp: T}`` (0 → 1 over T s), or
                                                         ``{points: [[t, s], ...]}`` (linear)
``recompute_stiffness``     ``false``                    ``false``: K_j fixed at t = 0 (the
                                                         seed); ``true`` or an interval in
                                                         s (true = 0.05 s): re-solve K_j at
                                                         the current posture (B_j stays the
                                                         t = 0 one, as ``mpcc.Controller``)
``recompute_damping``       ``false``                    with ``recompute_stiffness`` and
                                                         ``modal`` damping: ``true`` re-derives
                                                         the modal B_j of every new K_j at the
                                                         current posture (planar runs; spatial
                                                         ones always re-derive it)
``controller``              ``tendon``                   ``tendon`` (native, exact) or
                                                         ``callback`` (Python, explicit)
``stop_when_steady``        ``true``                     end the run once steady
``steady_tolerance``        1e-3                         relative change over the window
``record_interval``         ``auto``                     s between samples (≈ 250 samples)
``link_radius``             0.0                          half-thickness of links for the
                                                         clearance, m (0: centre lines)
``constraint_timeconst``    ``auto``                     grasp constraints' solref time
                                                         constant, s (auto = 2·timestep)
==========================  ===========================  ===================================
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mpcc.simulation.errors import SimulationDivergedError, SimulationError
from mpcc.simulation.loads import parse_loads, to_world_axes
from mpcc.types import Matrix

__all__ = [
    "KEYS",
    "SimConfig",
    "SimulationDivergedError",
    "SimulationError",
    "check_keys",
    "merge_settings",
    "parse_config",
    "parse_loads",
]

KEYS = (
    "duration",
    "timestep",
    "damping",
    "damping_ratio",
    "load",
    "profile",
    "recompute_stiffness",
    "recompute_damping",
    "controller",
    "stop_when_steady",
    "steady_tolerance",
    "record_interval",
    "link_radius",
    "constraint_timeconst",
)


@dataclass(frozen=True)
class SimConfig:
    """Checked simulation settings (``None`` means automatic).

    Attributes:
        duration: s, or None (automatic).
        timestep: s, or None (automatic).
        damping: ``"modal"`` or an array (scalar, (m,) or (m, m)), N·m·s/rad.
        damping_ratio: For modal damping.
        loads: Point name (``"object"`` or a virtual object) → wrench [fx, fy, m] (N, N,
            N·m), world axes (empty in a spatial run's ``base``: its loads have 6 numbers).
        squeeze: The declared squeeze force, N (not simulated: a warning says so).
        profile: ``("step", ())``, ``("ramp", (T,))`` or ``("points", ((t, s), ...))``.
        recompute_interval: s between stiffness updates, or None (fixed at t = 0).
        recompute_damping: With ``recompute_interval`` and modal damping, re-derive the
            modal B_j of each new K_j; False keeps B_j at its t = 0 value (the
            :class:`mpcc.Controller` default).
        controller: ``"tendon"`` or ``"callback"``.
        stop_when_steady: End the run when steady.
        steady_tolerance: Relative spread allowed over the steady window.
        record_interval: s, or None (automatic).
        link_radius: m.
        constraint_timeconst: s, or None (2·timestep).
    """

    duration: float | None = None
    timestep: float | None = None
    damping: Any = "modal"
    damping_ratio: float = 1.0
    loads: dict[str, tuple[float, ...]] = field(default_factory=dict)
    squeeze: float = 0.0
    profile: tuple[str, tuple[Any, ...]] = ("step", ())
    recompute_interval: float | None = None
    recompute_damping: bool = False
    controller: str = "tendon"
    stop_when_steady: bool = True
    steady_tolerance: float = 1e-3
    record_interval: float | None = None
    link_radius: float = 0.0
    constraint_timeconst: float | None = None

    @property
    def profile_end(self) -> float:
        """Time after which the load profile stays constant, s."""
        kind, args = self.profile
        if kind == "ramp":
            return float(args[0])
        if kind == "points":
            return float(args[-1][0])
        return 0.0

    def profile_value(self, t: float) -> float:
        """s(t), the factor every load is scaled by at time t (s)."""
        kind, args = self.profile
        if kind == "ramp":
            return float(min(max(t / args[0], 0.0), 1.0))
        if kind == "points":
            ts, ss = zip(*args, strict=True)
            return float(np.interp(t, ts, ss))
        return 1.0


def _positive(v: Any, key: str, auto: bool = False) -> float | None:
    if auto and v == "auto":
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
        extra = " or 'auto'" if auto else ""
        raise SimulationError(f"must be a positive number{extra}, got {v!r}", field=key)
    return float(v)


def _profile(v: Any) -> tuple[str, tuple[Any, ...]]:
    key = "simulation.profile"
    if v == "step":
        return ("step", ())
    if isinstance(v, dict) and set(v) == {"ramp"}:
        return ("ramp", (_positive(v["ramp"], f"{key}.ramp"),))
    if isinstance(v, dict) and set(v) == {"points"}:
        pts = v["points"]
        ok = (
            isinstance(pts, list)
            and pts
            and all(isinstance(p, list | tuple) and len(p) == 2 for p in pts)
        )
        if not ok:
            raise SimulationError("must be a list of [t, s] pairs", field=f"{key}.points")
        arr = np.asarray(pts, dtype=float)
        if not np.all(np.isfinite(arr)) or np.any(np.diff(arr[:, 0]) <= 0):
            raise SimulationError("times must be finite and increasing", field=f"{key}.points")
        return ("points", tuple((float(t), float(s)) for t, s in arr))
    raise SimulationError(
        f"must be 'step', {{ramp: T}} or {{points: [[t, s], ...]}}, got {v!r}", field=key
    )


def merge_settings(
    raw: dict[str, Any],
    overrides: dict[str, Any] | None = None,
    declared: dict[str, Any] | None = None,
    rotations: Mapping[str, Matrix] | None = None,
    dim: int = 3,
) -> dict[str, Any]:
    """The scenario's ``simulation`` mapping with the declared load and the caller's
    ``overrides`` applied: ``declared`` replaces ``load``, an override's ``load`` merges
    per point (and per virtual object), every other override key wins.

    With ``rotations`` (point → world rotation at t = 0), each source's ``load`` is first
    turned into world axes (:func:`~mpcc.simulation.loads.to_world_axes`), so sources
    written in different frames merge correctly; ``dim`` is the numbers per wrench."""
    if rotations is not None:
        raw, overrides = dict(raw), dict(overrides or {})
        for source, key in ((raw, "simulation.load"), (overrides, "simulation.load")):
            if "load" in source:
                source["load"] = to_world_axes(source["load"], rotations, dim, key)
        if declared is not None:
            declared = to_world_axes(declared, rotations, dim, "load")
    merged = dict(raw)
    if declared is not None:
        merged["load"] = declared
    for k, v in (overrides or {}).items():
        if k == "load" and isinstance(v, dict) and isinstance(merged.get("load"), dict):
            base = merged["load"]
            merged["load"] = {
                **base,
                **v,
                "virtual_objects": {
                    **(base.get("virtual_objects") or {}),
                    **(v.get("virtual_objects") or {}),
                },
            }
        else:
            merged[k] = v
    return merged


def check_keys(merged: dict[str, Any], valid: tuple[str, ...]) -> None:
    """Refuse a key not in ``valid``, naming the closest valid one."""
    for k in merged:
        if k not in valid:
            close = difflib.get_close_matches(str(k), valid, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise SimulationError(
                f"unknown key{hint}; keys are {', '.join(valid)}", field=f"simulation.{k}"
            )


def _damping(damping: Any) -> Any:
    """``modal``, or the joint damping as an array (a number, m numbers or an m×m matrix;
    its size is checked against the arms later)."""
    if damping == "modal":
        return damping
    arr = np.asarray(damping, dtype=float) if not isinstance(damping, str) else None
    if arr is None or not np.all(np.isfinite(arr)) or arr.ndim > 2:
        raise SimulationError(
            "must be 'modal', a number, a list of m numbers or an m×m matrix",
            field="simulation.damping",
        )
    return arr


def _recompute_interval(recompute: Any) -> float | None:
    """The interval (s) at which K_j is re-solved: none, 0.05 s for ``true``, or a number."""
    if recompute is False:
        return None
    if recompute is True:
        return 0.05
    return _positive(recompute, "simulation.recompute_stiffness")


def _flag(merged: dict[str, Any], key: str, default: bool) -> bool:
    """A true/false setting."""
    value = merged.get(key, default)
    if not isinstance(value, bool):
        raise SimulationError("must be true or false", field=f"simulation.{key}")
    return value


def parse_config(
    raw: dict[str, Any],
    point_names: list[str],
    overrides: dict[str, Any] | None = None,
    declared: dict[str, Any] | None = None,
    rotations: Mapping[str, Matrix] | None = None,
) -> SimConfig:
    """Check a scenario's ``simulation`` mapping (``overrides`` win, key by key).

    Args:
        raw: The scenario's ``simulation`` mapping.
        point_names: Valid load targets: the virtual objects' names and ``"object"``.
        overrides: Settings from the caller (same keys); ``load`` merges per point.
        declared: The scenario's top-level ``load`` section, if any (replaces
            ``simulation.load``).
        rotations: Point → world rotation ``(3, 3)`` at t = 0, for loads written with
            ``frame: body`` (refused without it).

    Raises:
        SimulationError: An unknown key or a bad value; the message names the key.
    """
    merged = merge_settings(raw, overrides, declared, rotations, dim=3)
    check_keys(merged, KEYS)
    loads, squeeze = parse_loads(merged.get("load") or {}, point_names, dim=3)
    damping = _damping(merged.get("damping", "modal"))
    interval = _recompute_interval(merged.get("recompute_stiffness", False))
    recompute_damping = _flag(merged, "recompute_damping", False)
    controller = merged.get("controller", "tendon")
    if controller not in ("tendon", "callback"):
        raise SimulationError(
            f"must be 'tendon' or 'callback', got {controller!r}", field="simulation.controller"
        )
    stop = _flag(merged, "stop_when_steady", True)
    radius = merged.get("link_radius", 0.0)
    if isinstance(radius, bool) or not isinstance(radius, int | float) or radius < 0:
        raise SimulationError("must be a number ≥ 0 (m)", field="simulation.link_radius")
    return SimConfig(
        duration=_positive(merged.get("duration", "auto"), "simulation.duration", auto=True),
        timestep=_positive(merged.get("timestep", "auto"), "simulation.timestep", auto=True),
        damping=damping,
        damping_ratio=float(
            _positive(merged.get("damping_ratio", 1.0), "simulation.damping_ratio") or 1.0
        ),
        loads=loads,
        squeeze=squeeze,
        profile=_profile(merged.get("profile", "step")),
        recompute_interval=interval,
        recompute_damping=recompute_damping,
        controller=str(controller),
        stop_when_steady=stop,
        steady_tolerance=float(
            _positive(merged.get("steady_tolerance", 1e-3), "simulation.steady_tolerance") or 1e-3
        ),
        record_interval=_positive(
            merged.get("record_interval", "auto"), "simulation.record_interval", auto=True
        ),
        link_radius=float(radius),
        constraint_timeconst=_positive(
            merged.get("constraint_timeconst", "auto"), "simulation.constraint_timeconst", auto=True
        ),
    )
