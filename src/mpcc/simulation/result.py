"""The result of a simulation run, and its JSON form (``mpcc simulate --json``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mpcc.simulation.prediction import Prediction
from mpcc.types import Matrix, Vector

TRANSLATIONS = {3: 2, 6: 3}
"""Task dimension l → how many of a displacement's components are translations (m); the
rest are rotations (rad)."""


@dataclass
class History:
    """Samples of a run, one row per recorded time.

    Attributes:
        t: Times, s, ``(k,)``.
        joints: Joint displacements θ − θ(0), rad, ``(k, m)``.
        object: Object displacement as the recorder reads it: [dx, dy, dphi] in world axes
            (planar), [dx, dy, dz, rx, ry, rz] in its frame at t = 0 (spatial), ``(k, l)``.
        virtual_objects: Name → [dx, dy, dphi] in its frame at t = 0, ``(k, 3)``.
        clearance: Per link (``link_names`` order), distance to the nearest obstacle, m,
            ``(k, n_links)``.
        energy: Kinetic plus spring energy, J, ``(k,)``.
        positions: Per sample, per arm, the joint and tip positions, ``(n + 1, 2)`` m.
    """

    t: list[float] = field(default_factory=list)
    joints: list[Vector] = field(default_factory=list)
    object: list[Vector] = field(default_factory=list)
    virtual_objects: dict[str, list[Vector]] = field(default_factory=dict)
    clearance: list[Vector] = field(default_factory=list)
    energy: list[float] = field(default_factory=list)
    positions: list[list[Matrix]] = field(default_factory=list)

    def array(self, name: str) -> np.ndarray:
        """A recorded series as an array (``"t"``, ``"joints"``, ``"object"``, ...)."""
        return np.asarray(getattr(self, name), dtype=float)

    def vo(self, name: str) -> np.ndarray:
        """A virtual object's displacement series, ``(k, 3)``."""
        return np.asarray(self.virtual_objects[name], dtype=float)


@dataclass
class SimulationResult:
    """Everything a run measured.

    Attributes:
        scenario: Scenario name.
        method: Method that gave K_j (``"given"`` for a caller's K_j).
        object_only: Whether K_j was synthesised for the object alone.
        K_j: Joint stiffness at t = 0, N·m/rad, ``(m, m)``.
        B_j: Joint damping at t = 0, N·m·s/rad, ``(m, m)``.
        loads: Point → world wrench (N, N·m) at full profile: [fx, fy, m] planar,
            [fx, fy, fz, mx, my, mz] spatial.
        timestep: s. duration: simulated time, s.
        steady: Steady at the end. diverged: The run failed (see ``failure``).
        failure: Why the run diverged, or None.
        object_displacement: The object's displacement at the end in its frame at t = 0
            (translation R0ᵀΔp, m; rotation, rad: dphi planar, the rotation vector
            log3(R0ᵀR) spatial), None if diverged.
        virtual_object_displacements: Name → displacement in its frame at t = 0.
        prediction: The linear prediction (same frames), or None when C_true is unbounded.
        min_clearance: Smallest link–obstacle clearance over the run, m (None: no obstacles).
        history: The recorded samples.
        info: Further facts (frequencies, constraint softness, timing...), JSON-ready.
        warnings: Plain-language warnings.
        object_displacement_world: ``object_displacement`` in world axes (R0 applied to
            the translation and, spatial, to the rotation vector).
        prediction_object_world: The predicted object displacement in world axes.
    """

    scenario: str
    method: str
    object_only: bool
    K_j: Matrix
    B_j: Matrix
    loads: dict[str, tuple[float, ...]]
    timestep: float
    duration: float
    steady: bool
    diverged: bool
    failure: str | None
    object_displacement: Vector | None
    virtual_object_displacements: dict[str, Vector] | None
    prediction: Prediction | None
    min_clearance: float | None
    history: History
    info: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    object_displacement_world: Vector | None = None
    prediction_object_world: Vector | None = None

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: the keys of the issue's contract first, then extras."""
        pred = self.prediction
        return {
            "object_displacement": _vec(self.object_displacement),
            "object_displacement_world": _vec(self.object_displacement_world),
            "virtual_object_displacements": _vecs(self.virtual_object_displacements),
            "linear_prediction": None
            if pred is None
            else {
                "object_displacement": _vec(pred.object),
                "object_displacement_world": _vec(self.prediction_object_world),
                "virtual_object_displacements": _vecs(pred.virtual_objects),
                "basis": pred.basis,
            },
            "min_clearance": _num(self.min_clearance),
            "steady": bool(self.steady),
            "diverged": bool(self.diverged),
            "duration": _num(self.duration),
            "timestep": _num(self.timestep),
            # -- beyond the contract ---------------------------------------------------------
            "scenario": self.scenario,
            "method": self.method,
            "object_only": self.object_only,
            "failure": self.failure,
            "loads": {k: [float(x) for x in v] for k, v in self.loads.items()},
            "relative_error": self.relative_error(),
            "units": {
                "displacement": ["m", "m", "rad"],
                "load": ["N", "N", "N·m"],
                "clearance": "m",
                "time": "s",
            },
            **self.info,
            "warnings": list(self.warnings),
        }

    def relative_error(self) -> dict[str, float] | None:
        """Per point, the largest difference to the linear prediction, relative to the run's
        scale; None without a prediction.

        Translations (m: the first 2 components of a planar, 3 of a spatial displacement)
        are divided by the largest predicted translation of any point of the run, rotations
        (rad: the rest) by the largest predicted rotation (at least the largest translation
        over a 1 m lever), and the larger of the two is reported: a point the load barely
        moves is judged on the run's scale.
        """
        pred = self.prediction
        if pred is None or self.object_displacement is None or self.diverged:
            return None
        pairs = {"object": (np.asarray(self.object_displacement), pred.object)}
        for name, v in (self.virtual_object_displacements or {}).items():
            pairs[name] = (np.asarray(v), pred.virtual_objects[name])
        n = TRANSLATIONS[len(pred.object)]  # translations first, then rotations
        top_t = max(float(np.abs(lin[:n]).max()) for _, lin in pairs.values())
        top_r = max(max(float(np.abs(lin[n:]).max()) for _, lin in pairs.values()), top_t)
        out = {}
        for name, (sim, lin) in pairs.items():
            parts = []
            if top_t > 0:
                parts.append(float(np.abs(sim[:n] - lin[:n]).max()) / top_t)
            if top_r > 0:
                parts.append(float(np.abs(sim[n:] - lin[n:]).max()) / top_r)
            if parts:
                out[name] = max(parts)
        return out or None


def _num(x: float | None) -> float | None:
    if x is None:
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def _vec(v: Vector | None) -> list[float] | None:
    if v is None:
        return None
    return [float(x) for x in v]


def _vecs(d: dict[str, Vector] | None) -> dict[str, list[float]] | None:
    if d is None:
        return None
    return {k: [float(x) for x in v] for k, v in d.items()}
