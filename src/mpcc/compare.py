"""``mpcc compare``: every method, with and without the virtual objects, side by side.

Each row synthesises K_j with one method (on the full problem, or on the object alone as
the paper's baseline) and evaluates it on the *full* scenario: the true compliance at every
controlled point against C*, the conditioning of K_j, the zero-stiffness modes, the linear
prediction of each point's displacement under the declared load, and the nonlinear static
displacement under that load (where an equilibrium exists).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mpcc.analysis.compliance import true_compliance
from mpcc.analysis.errors import block_errors
from mpcc.analysis.prediction import Prediction, linear_prediction
from mpcc.analysis.spatial_statics import SpatialLoad, load_acts, statics_for
from mpcc.analysis.statics_base import PlanarLoad
from mpcc.errors import MpccError, computing
from mpcc.methods import METHODS
from mpcc.models.system import DualArmSystem
from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.spatial import AnyScenario
from mpcc.solve import declared_load, desired_compliance, prepare, solve
from mpcc.types import Matrix, Vector


@dataclass(frozen=True)
class ComparisonRow:
    """One method in one mode, evaluated on the full scenario.

    Attributes:
        method: Method name.
        object_only: True when K_j was synthesised for the object alone.
        errors: Block name → relative Frobenius error of the true compliance against C*
            (every block of the full scenario); None when unbounded.
        errors_basis: ``"C_true"``, or ``"resisted modes"`` when free motions leave the
            points still.
        k_min, k_max: Extreme eigenvalues of K_j, N·m/rad.
        condition: k_max / k_min (``inf`` when K_j is singular).
        zero_stiffness_modes: Free motions of the closed chain.
        prediction: Linear displacement under the declared load (None: unbounded or no
            load).
        static: Nonlinear static displacement under the declared load, same layout
            (None: no equilibrium, or no load).
        tangent_errors: Block name → relative error of the tangent compliance at that
            loaded equilibrium against C* (what the robot shows under the load).
        note: Why something is missing, or the method's failure.
        warnings: The solve's warnings.
    """

    method: str
    object_only: bool
    errors: dict[str, float] | None = None
    errors_basis: str = "C_true"
    k_min: float = float("nan")
    k_max: float = float("nan")
    condition: float = float("nan")
    zero_stiffness_modes: int = 0
    prediction: Prediction | None = None
    static: Prediction | None = None
    tangent_errors: dict[str, float] | None = None
    note: str = ""
    warnings: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Comparison:
    """Every run of :func:`compare`.

    Attributes:
        scenario: Scenario name.
        points: Block names, virtual objects then ``"object"``.
        load: The declared load: point → world wrench (N, N·m), and ``squeeze`` (N) when
            non-zero.
        rows: One per (method, object_only).
        weight: The object's weight m_o·g ``(3,)`` (N, world axes) that the "under load"
            results include (spatial scenarios), or None (planar: no gravity).
    """

    scenario: str
    points: list[str]
    load: dict[str, list[float] | float]
    rows: list[ComparisonRow]
    weight: list[float] | None = None


@dataclass(frozen=True)
class _Setting:
    """What every row of a comparison shares: the scenario, its closed chain and load."""

    sc: AnyScenario
    system: Any
    mats: Any
    q: Vector
    C_star: Matrix
    load: Any
    loads: dict[str, tuple[float, ...]]


def compare(scenario: AnyScenario | str | Path, methods: list[str] | None = None) -> Comparison:
    """Run every method (default: all registered) with and without the virtual objects."""
    sc = load_any_scenario(scenario) if isinstance(scenario, str | Path) else scenario
    system, closure, mats = prepare(sc)
    q = closure.q
    load = declared_load(sc, system, q)
    loads = {"object": tuple(load.object)} | {k: tuple(w) for k, w in load.virtual_objects.items()}
    setting = _Setting(sc, system, mats, q, desired_compliance(sc, mats.points), load, loads)
    rows = [
        _row(setting, name, object_only)
        for name in methods or list(METHODS)
        for object_only in (False, True)
    ]
    load_json: dict[str, list[float] | float] = {"object": [float(x) for x in load.object]}
    load_json |= {k: [float(x) for x in w] for k, w in load.virtual_objects.items()}
    if load.squeeze:
        load_json["squeeze"] = float(load.squeeze)
    weight = [float(x) for x in load.weight] if isinstance(load, SpatialLoad) else None
    return Comparison(sc.name, mats.points, load_json, rows, weight)


def _errors(s: _Setting, C: Matrix | None) -> dict[str, float] | None:
    """Each block's relative error of ``C`` against C* (``None`` without a ``C``)."""
    if C is None:
        return None
    return {
        e.name: e.relative_error for e in block_errors(C, s.C_star, s.mats.points, s.mats.task_dim)
    }


def _row(s: _Setting, name: str, object_only: bool) -> ComparisonRow:
    """One method with or without the virtual objects: errors, K_j's range, prediction
    and statics under the declared load; a method that fails is a row with its note."""
    try:
        sol = solve(s.sc, name, object_only=object_only)
    except MpccError as exc:
        return ComparisonRow(name, object_only, note=str(exc))
    K = sol.K_j
    # sol.true is on the full scenario unless K_j was synthesised for the object only
    tc = true_compliance(s.mats, K) if object_only else sol.true
    eig = np.linalg.eigvalsh(K)
    k_min, k_max = float(eig[0]), float(eig[-1])
    cond = k_max / k_min if k_min > 1e-12 * k_max else float("inf")
    pred = static = tangent = None
    note = ""
    if load_acts(s.load):
        with computing("predicting the displacements under the declared load"):
            pred = linear_prediction(s.system, s.mats, s.q, K, s.loads, allow_free_modes=True)
        static, C_tan, note = _static(s.system, s.q, K, s.load)
        tangent = _errors(s, C_tan)
    return ComparisonRow(
        name,
        object_only,
        _errors(s, tc.C_points),
        "C_true" if tc.C is not None else "resisted modes",
        k_min,
        k_max,
        cond,
        tc.zero_stiffness_modes,
        pred,
        static,
        tangent,
        note,
        list(sol.warnings),
    )


def _static(
    system: DualArmSystem, q: Vector, K: Matrix, load: PlanarLoad
) -> tuple[Prediction | None, Matrix | None, str]:
    """The nonlinear static displacement under ``load`` and the tangent compliance there,
    or None and why."""
    if np.linalg.eigvalsh(K).min() <= 1e-9 * np.abs(K).max():
        return None, None, "K_j is singular: no unique static equilibrium"
    try:
        with computing("solving the statics under the declared load"):
            statics = statics_for(system, q, K, load)
            eq = statics.solve()
            d = statics.displacements(eq.z)
            C_tan = statics.tangent_compliance(eq)
    except MpccError as exc:
        return None, None, exc.message
    obj = d.pop("object")
    return Prediction(obj, d, "nonlinear statics"), C_tan, ""
