"""The ``solve`` pipeline: scenario → closed chain → method → analysis.

This is the one place that strings the layers together; each layer below it knows
nothing of the ones above.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from mpcc.analysis.compliance import (
    TrueCompliance,
    joint_compliance,
    model_compliance,
    true_compliance,
)
from mpcc.analysis.contact_forces import ContactReport, equilibrium_contacts
from mpcc.analysis.errors import BlockError, block_errors
from mpcc.analysis.joint_torques import JointTorques, joint_torques
from mpcc.analysis.load_diagnostics import load_warnings
from mpcc.analysis.load_frames import loads_to_world, rotations_at
from mpcc.analysis.spatial_statics import SpatialLoad, load_acts, statics_for
from mpcc.analysis.statics_base import PlanarLoad
from mpcc.errors import MethodError, NumericalError, computing
from mpcc.linalg import block_diag, sym
from mpcc.methods import Problem, Synthesis, get_method
from mpcc.methods.impedance import PointImpedance, point_impedance
from mpcc.models.build import build_system
from mpcc.models.closure import Closure
from mpcc.models.posture import close_system, found_postures_note
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.models.task_space import TaskSpace
from mpcc.models.urdf import posture_limit_warnings
from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.ranges import check_stiffness_magnitude
from mpcc.scenario.schema import block_matrix
from mpcc.scenario.spatial import AnyScenario, SpatialScenario
from mpcc.types import Matrix, Vector


@dataclass(frozen=True)
class Solution:
    """Everything ``mpcc solve`` reports.

    Attributes:
        scenario: Name of the scenario.
        method: Name of the method used.
        object_only: True when the virtual objects were dropped.
        task: The task space (labels and units of each coordinate).
        closure: How the chain was closed (``closure.q`` are the angles used).
        points: Block names: virtual objects, then ``"object"``.
        C_star: Desired compliance ``(nl, nl)``.
        synthesis: The method's answer (K_j and details).
        C_model: The paper's realised compliance (eq. 50) for K_j, ``(nl, nl)``.
        true: The true compliance of the closed chain for K_j.
        model_errors: Per block, C_model against C*.
        true_errors: Per block, the points' true compliance (:attr:`C_points`) against C*
            (empty when it is unbounded).
        joints: Joint names, ``arm.qi``, in joint-vector order.
        warnings: Plain-language warnings for the user.
        locked: Spatial: the URDF joints locked out of the chains and their values (rad
            or m).
        joint_torques: Spatial: each joint's torque under the declared load and gravity
            against its effort limit (:mod:`mpcc.analysis.joint_torques`).
        impedance: Each point's impedance (stiffness, damping) for the servo.
        system: The system K_j was synthesised for (for :attr:`contacts`).
        load: The declared load (for :attr:`contacts`).
    """

    scenario: str
    method: str
    object_only: bool
    task: TaskSpace
    closure: Closure
    points: list[str]
    C_star: Matrix
    synthesis: Synthesis
    C_model: Matrix
    true: TrueCompliance
    model_errors: list[BlockError]
    true_errors: list[BlockError]
    joints: list[str]
    warnings: list[str] = field(default_factory=list)
    locked: dict[str, float] = field(default_factory=dict)
    joint_torques: JointTorques | None = None
    impedance: PointImpedance | None = None
    system: DualArmSystem | None = None
    load: PlanarLoad | None = None

    @cached_property
    def contacts(self) -> ContactReport:
        """Per grasp, the contact forces at the equilibrium of K_j under the declared load
        (gravity included) with the friction they use
        (:func:`mpcc.analysis.contact_forces.equilibrium_contacts`); computed on first
        use (a nonlinear statics solve). A numerical failure there leaves no entries and
        a warning."""
        if self.system is None or self.load is None:
            return ContactReport(None, None)
        try:
            with computing("finding the contact forces at the loaded equilibrium"):
                statics = statics_for(self.system, self.q, self.K_j, self.load)
                return equilibrium_contacts(statics, load_acts(self.load))
        except NumericalError as e:  # the contacts are a report: the solve stands
            return ContactReport(None, f"no contact forces: {e.message}")

    @property
    def q(self) -> np.ndarray:
        return self.closure.q

    @property
    def K_j(self) -> Matrix:
        return self.synthesis.K_j

    @property
    def C_points(self) -> Matrix | None:
        """The controlled points' true compliance: C_true, or, when the only free motions
        leave the points still, the compliance over the resisted motions; else None."""
        return self.true.C_points


def desired_compliance(scenario: AnyScenario, points: list[str]) -> Matrix:
    """C* ``(nl, nl)``: the scenario's blocks in ``points`` order (block diagonal)."""
    l = scenario.task_dim
    blocks = [
        block_matrix(
            scenario.compliance.object if p == "object" else scenario.compliance.virtual_objects[p],
            l,
        )
        for p in points
    ]
    return block_diag(*blocks)


def prepare(
    scenario: AnyScenario, object_only: bool = False
) -> tuple[DualArmSystem, Closure, ChainMatrices]:
    """Build the system, close the chain, check the grasp and evaluate its matrices."""
    with computing("building the arms' models"):
        system = build_system(scenario)
    with computing("closing the chain (inverse kinematics)"):
        closure = close_system(  # with the virtual objects: the same posture either way
            system,
            [a.q for a in scenario.arms],
            [getattr(a, "q_init", None) for a in scenario.arms],
        )
    if object_only:
        system = system.without_virtual_objects()
    with computing("checking the grasp and evaluating the chain's matrices (J, G, P, N)"):
        system.check_grasp(closure.q)
        return system, closure, system.matrices(closure.q)


def scenario_method_options(scenario: AnyScenario, method: str) -> dict[str, Any]:
    """The options a scenario's ``stiffness`` section sets for ``method``."""
    spec = scenario.stiffness
    if method in ("exact", "load-aware"):
        opts = {"posture_stiffness": spec.posture, "internal_stiffness": spec.internal}
        return {k: v for k, v in opts.items() if v is not None}
    if method == "diagonal" and spec.bounds is not None:
        return {"bounds": spec.bounds_for(scenario.n_joints)}
    return {}


def priority_weights(scenario: AnyScenario, points: list[str]) -> tuple[float, ...]:
    """The paper's block weights W (scenario ``weights``, default 1) in ``points`` order."""
    return tuple(float(scenario.weights.get(p, 1.0)) for p in points)


def joint_names(scenario: AnyScenario) -> list[str]:
    """Joint labels in joint order: the URDF's names for a spatial scenario, ``arm.qi``
    for a planar one."""
    if isinstance(scenario, SpatialScenario):
        return [j for a in scenario.arms for j in a.joints]
    return [f"{a.name}.q{i + 1}" for a in scenario.arms for i in range(len(a.links))]


def declared_load(
    scenario: AnyScenario, system: DualArmSystem | None = None, q: Vector | None = None
) -> PlanarLoad:
    """The scenario's declared load (``load``, else ``simulation.load``) as world-axis
    arrays; for a spatial scenario a :class:`SpatialLoad` that also carries the object's
    weight (its ``mass`` and the scenario's ``gravity``).

    A load written with ``frame: body`` is turned into world axes with each body's
    rotation at the closed posture ``q`` of ``system`` (the full system, every virtual
    object; both built and closed here when not given).
    """
    spec = scenario.declared_load
    l = scenario.task_dim
    obj = np.zeros(l) if spec.object is None else np.asarray(spec.object, dtype=float)
    vos = {k: np.asarray(w, dtype=float) for k, w in spec.virtual_objects.items()}
    if spec.frame != "world":
        if system is None or q is None or any(v not in system.points for v in vos):
            system, closure, _ = prepare(scenario)
            q = closure.q
        rot = rotations_at(system, q)
        world = loads_to_world({"object": obj, **vos}, spec.frame, rot)
        obj = world.pop("object")
        vos = world
    if isinstance(scenario, SpatialScenario):
        return SpatialLoad(
            object=obj,
            virtual_objects=vos,
            squeeze=float(spec.squeeze),
            object_mass=float(scenario.object.mass),
            gravity=np.asarray(scenario.gravity, dtype=float),
        )
    return PlanarLoad(object=obj, virtual_objects=vos, squeeze=float(spec.squeeze))


def _load(scenario: AnyScenario | str | Path) -> AnyScenario:
    if isinstance(scenario, str | Path):
        return load_any_scenario(scenario)
    return scenario


def solve(
    scenario: AnyScenario | str | Path,
    method: str = "exact",
    *,
    object_only: bool = False,
    **options: Any,
) -> Solution:
    """Synthesise a joint stiffness for a scenario and analyse it.

    Args:
        scenario: A :class:`Scenario`, a file path, or a built-in scenario's name.
        method: A registered method's name (see :data:`mpcc.methods.METHODS`).
        object_only: Drop the virtual objects (the paper's object-only baseline).
        **options: Passed to the method's constructor.
    """
    scenario = _load(scenario)
    options = {**scenario_method_options(scenario, method), **options}
    solver = get_method(method, **options)  # an unknown name fails before any work
    system, closure, mats = prepare(scenario, object_only)
    weights = priority_weights(scenario, mats.points)
    C_star = desired_compliance(scenario, mats.points)
    load = declared_load(scenario, system, closure.q)
    with computing(f"synthesising K_j with method {method}"):
        synthesis = solver.synthesize(Problem(mats, C_star, weights, system, closure.q, load))
    if not np.all(np.isfinite(synthesis.K_j)):
        raise NumericalError(
            f"method {method} gave a K_j with non-finite entries; check the scenario's magnitudes"
        )
    with computing("analysing the compliance of K_j"):
        return _report(scenario, system, closure, mats, C_star, synthesis, object_only, load)


def analyze(
    scenario: AnyScenario | str | Path, K_j: Matrix, *, object_only: bool = False
) -> Solution:
    """Analyse a given joint stiffness on a scenario.

    Args:
        K_j: ``(m, m)`` matrix, N·m/rad; a list of m numbers is the diagonal, one number
            k means k times the identity.

    Raises:
        MpccError: K_j has the wrong shape, is not finite or not symmetric.
    """
    scenario = _load(scenario)
    system, closure, mats = prepare(scenario, object_only)
    m = mats.n_joints
    K = np.asarray(K_j, dtype=float)
    if K.ndim == 0:
        K = float(K) * np.eye(m)
    elif K.ndim == 1 and K.size == m:
        K = np.diag(K)
    if K.shape != (m, m):
        raise MethodError(
            f"must be {m}×{m} for this scenario, got shape {K.shape}", field="stiffness"
        )
    if not np.all(np.isfinite(K)):
        raise MethodError("must hold finite numbers only", field="stiffness")
    check_stiffness_magnitude(K)
    if not np.allclose(K, K.T, rtol=1e-9, atol=1e-12 * max(float(np.abs(K).max()), 1.0)):
        raise MethodError("must be symmetric", field="stiffness")
    C_star = desired_compliance(scenario, mats.points)
    synthesis = Synthesis("given", sym(K), None, {})
    load = declared_load(scenario, system, closure.q)
    with computing("analysing the compliance of K_j"):
        return _report(scenario, system, closure, mats, C_star, synthesis, object_only, load)


def _report(
    scenario: AnyScenario,
    system: DualArmSystem,
    closure: Closure,
    mats: ChainMatrices,
    C_star: Matrix,
    synthesis: Synthesis,
    object_only: bool,
    load: PlanarLoad | None = None,
) -> Solution:
    C_j = synthesis.C_j if synthesis.C_j is not None else joint_compliance(synthesis.K_j)
    C_model = model_compliance(mats, C_j)
    true = true_compliance(mats, synthesis.K_j)
    C_points = true.C_points
    l = system.task.dim
    warnings = list(synthesis.warnings)
    if closure.found:
        warnings.append(found_postures_note(closure.found))
    if closure.max_joint_change > 0:
        warnings.append(
            f"the tips were {closure.gap_before:.3g} m from the grasp points: the chain was "
            "closed by inverse kinematics "
            f"(largest joint change {closure.max_joint_change:.3g} rad)"
        )
    if true.C is None and true.free_modes_move_points:
        warnings.append(
            f"K_j leaves {true.zero_stiffness_modes} motion(s) of the closed chain without "
            "stiffness, and they move the controlled points: the true compliance is unbounded"
        )
    elif true.C is None:
        warnings.append(
            f"K_j leaves {true.zero_stiffness_modes} motion(s) of the closed chain without "
            "stiffness: they leave the controlled points still, so the points' compliance is "
            "finite (compliance_on_stiff_modes) but the posture drifts freely along them"
        )
    if true.negative_stiffness_modes:
        warnings.append(
            f"K_j gives {true.negative_stiffness_modes} motion(s) of the closed chain negative "
            "stiffness: the equilibrium is unstable"
        )
    true_errors = [] if C_points is None else block_errors(C_points, C_star, mats.points, l)
    if load is not None and load_acts(load) and synthesis.method != "load-aware":
        warnings += load_warnings(statics_for(system, closure.q, synthesis.K_j, load))
    torques = None
    if isinstance(scenario, SpatialScenario) and isinstance(load, SpatialLoad):
        warnings += posture_limit_warnings(system.robot, joint_names(scenario), closure.q)
        torques = joint_torques(system, closure.q, synthesis.K_j, load, joint_names(scenario))
        warnings += torques.warnings()
    if synthesis.details.get("realisable") is False:
        unmet = [
            f"{e.name} ({100 * e.relative_error:.3g} %)"
            for e in true_errors
            if e.relative_error > 1e-6
        ]
        if unmet:
            warnings.append("blocks not met (relative error of C_true): " + ", ".join(unmet))
    weights = priority_weights(scenario, mats.points)
    impedance = point_impedance(scenario, system, closure.q, mats, C_star, weights)
    warnings += impedance.damping.warnings if impedance.damping is not None else []
    return Solution(
        scenario=scenario.name,
        method=synthesis.method,
        object_only=object_only,
        task=system.task,
        closure=closure,
        points=mats.points,
        C_star=C_star,
        synthesis=synthesis,
        C_model=C_model,
        true=true,
        model_errors=block_errors(C_model, C_star, mats.points, l),
        true_errors=true_errors,
        joints=joint_names(scenario),
        warnings=warnings,
        locked=dict(system.robot.locked),
        joint_torques=torques,
        impedance=impedance,
        system=system,
        load=load,
    )
