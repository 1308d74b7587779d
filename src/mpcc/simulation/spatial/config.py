"""Simulation settings of a spatial scenario: the planar keys, 6-D loads and ``gravity``.

Every key of :mod:`mpcc.simulation.config` keeps its meaning, except:

* ``load``: ``{object: [fx, fy, fz, mx, my, mz], virtual_objects: {<vo>: [...]}}``, N and
  N·m, **world axes** (``frame: body``: each body's axes at t = 0), at the object's origin
  (its centre of mass) or the virtual object's point. The scenario's top-level ``load``
  (the declared load) replaces ``simulation.load``; the caller's ``load`` merges per point.
  ``squeeze`` is not simulated.
* ``gravity``: ``[gx, gy, gz]`` m/s², world axes; default the scenario's ``gravity``
  (``[0, 0, -9.81]``). ``[0, 0, 0]`` switches gravity (and its compensation) off.
* ``gravity_compensation``: ``true`` (default) or ``false``: drop g(θ) and τ_o from the
  servo (to see what they hold).
* ``recompute_stiffness``: as planar (``true`` = every 0.05 s, or an interval in s): K_j
  is re-solved at the current posture by :class:`mpcc.control.SpatialController` (object
  pose from the tips), the ``modal`` B_j follows it
  (:class:`mpcc.simulation.dynamics.ModalDamping`); g(θ) is MuJoCo's gravity compensation
  at every step anyway, τ_o stays the constant of the reference posture.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.config import (
    KEYS,
    SimConfig,
    SimulationError,
    check_keys,
    merge_settings,
    parse_config,
    parse_loads,
)
from mpcc.types import Matrix, Vector

SPATIAL_KEYS = ("gravity", "gravity_compensation")
"""Keys a spatial ``simulation`` mapping has beyond :data:`mpcc.simulation.config.KEYS`."""

Wrench6 = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class SpatialConfig:
    """Checked settings of a spatial run.

    Attributes:
        base: The planar settings (its ``loads`` empty: see :attr:`loads`).
        loads: Point name → [fx, fy, fz, mx, my, mz] (N, N·m), world axes, at full profile.
        gravity: ``(3,)`` m/s², world axes.
        squeeze: The declared squeeze, N (not simulated).
        gravity_compensation: Whether the servo adds g(θ) + τ_o.
    """

    base: SimConfig
    loads: dict[str, Wrench6] = field(default_factory=dict)
    gravity: Vector = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    squeeze: float = 0.0
    gravity_compensation: bool = True


def _gravity(v: Any) -> Vector:
    g = np.asarray(v, dtype=float) if isinstance(v, list | tuple | np.ndarray) else None
    if g is None or g.shape != (3,) or not np.all(np.isfinite(g)):
        raise SimulationError(f"must be [gx, gy, gz] (m/s²), got {v!r}", field="simulation.gravity")
    return g


def parse_spatial_config(
    sc: SpatialScenario,
    point_names: list[str],
    overrides: dict[str, Any] | None = None,
    rotations: Mapping[str, Matrix] | None = None,
) -> SpatialConfig:
    """Check a spatial scenario's ``simulation`` mapping; ``overrides`` win key by key.

    Args:
        sc: The scenario (its ``simulation``, ``load`` and ``gravity``).
        point_names: Valid load targets: the virtual objects' names and ``"object"``.
        overrides: The caller's settings (same keys); ``load`` merges per point.
        rotations: Point → world rotation ``(3, 3)`` at t = 0, for loads written with
            ``frame: body``.

    Raises:
        SimulationError: An unknown key or a bad value; the message names the key.
    """
    declared = sc.load.model_dump() if sc.load is not None else None
    merged = merge_settings(sc.simulation, overrides, declared, rotations, dim=6)
    check_keys(merged, (*KEYS, *SPATIAL_KEYS))
    loads, squeeze = parse_loads(merged.pop("load", None) or {}, point_names, dim=6)
    gravity = _gravity(merged.pop("gravity", list(sc.gravity)))
    compensate = merged.pop("gravity_compensation", True)
    if not isinstance(compensate, bool):
        raise SimulationError("must be true or false", field="simulation.gravity_compensation")
    cfg = parse_config(merged, point_names)
    return SpatialConfig(cfg, cast(dict[str, Wrench6], loads), gravity, squeeze, compensate)
