"""Simulating a planar scenario in MuJoCo: the paper's servo (eq. 51) holding the closed chain.

:func:`simulate` sets the scenario up as a :class:`PlanarWorld` (the model of :mod:`.mjcf`,
the read-out of :mod:`.state`, obstacle clearances, the linear prediction C_true·F) and runs
it with the shared pipeline (:func:`mpcc.simulation.runner.run`: K_j, B_j, time step,
loads, stepping until the duration ends or the state is steady, divergence watch).
Spatial scenarios go to :func:`mpcc.simulation.spatial.simulate_spatial`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from mpcc.analysis.load_frames import rotations_at
from mpcc.control import Controller
from mpcc.errors import computing
from mpcc.methods import Problem, get_method
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.schema import Scenario
from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.clearance import Clearance, parse_obstacles
from mpcc.simulation.config import parse_config
from mpcc.simulation.mjcf import MjLayout, build_model
from mpcc.simulation.monitor import Monitor
from mpcc.simulation.prediction import Prediction, frame_angles, linear_prediction
from mpcc.simulation.result import History, SimulationResult
from mpcc.simulation.runner import Progress, insert_after, one_blas_thread, run
from mpcc.simulation.state import (
    SAMPLE_PERIOD,
    SAMPLES,
    Loads,
    Sampler,
)
from mpcc.solve import (
    declared_load,
    desired_compliance,
    prepare,
    priority_weights,
    scenario_method_options,
)
from mpcc.types import Matrix, Vector

__all__ = ["SAMPLES", "SAMPLE_PERIOD", "PlanarWorld", "Progress", "simulate"]


class PlanarRecorder:
    """The planar :class:`~mpcc.simulation.world.Recorder`: a :class:`Sampler` feeding a
    :class:`Monitor` (the spring energy with the servo's current K_j)."""

    def __init__(self, data: mujoco.MjData, sampler: Sampler, monitor: Monitor) -> None:
        self.data, self.sampler, self.monitor = data, sampler, monitor
        self._vo_names = list(sampler.layout.vo_bodies)

    def record(self, K_now: Matrix, work: float) -> None:
        """Record the current state; ``K_now`` (N·m/rad) the servo's stiffness, ``work``
        (J) the loads' work so far."""
        energy, spring = self.sampler.record(K_now)
        self.monitor.update(float(self.data.time), self.sampler.flat(), energy, spring, work)

    @property
    def history(self) -> History:
        """The samples recorded so far."""
        return self.sampler.history(self._vo_names)


class PlanarWorld:
    """A planar scenario set up for :func:`mpcc.simulation.runner.run` (a
    :class:`~mpcc.simulation.world.World`): zero gravity, loads [fx, fy, m], the object's
    displacement recorded in world axes (reported in its frame at t = 0 and in world
    axes), link–disc clearances, the step-map check of the time step.

    Args:
        sc: The scenario.
        settings: Overrides of its ``simulation`` mapping.
    """

    check_step_map = True
    tau_o: Vector | None = None
    result_type = SimulationResult
    history_object_frame = "world"  # the compiled read-out records world axes

    def __init__(self, sc: Scenario, settings: dict[str, Any] | None) -> None:
        self.sc = sc
        self.system, self.closure, self.mats = prepare(sc)
        self.q0 = self.closure.q
        declared = sc.load.model_dump() if sc.load is not None else None
        rotations = rotations_at(self.system, self.q0)
        self.object_rotation = rotations["object"]
        self.cfg = parse_config(sc.simulation, self.mats.points, settings, declared, rotations)
        self.loads, self.squeeze = self.cfg.loads, self.cfg.squeeze
        self.recompute_damping = self.cfg.recompute_damping and isinstance(self.cfg.damping, str)
        self.warnings: list[str] = []
        self.discs: list[Any] = []
        self._object_only: tuple[DualArmSystem, ChainMatrices] | None = None

    def _chain(self, object_only: bool) -> tuple[DualArmSystem, ChainMatrices]:
        """The system and its matrices at θ(0), without the virtual objects if
        ``object_only`` (the same closed posture and grasp: prepare's object-only path;
        built once, for the synthesis and the recompute servo alike)."""
        if not object_only:
            return self.system, self.mats
        if self._object_only is None:
            system = self.system.without_virtual_objects()
            self._object_only = (system, system.matrices(self.q0))
        return self._object_only

    def synthesise(self, method: str, object_only: bool) -> tuple[Matrix, str]:
        """K_j of ``method`` (as :func:`mpcc.solve` gives it, without its analysis report)."""
        sc = self.sc
        solver = get_method(method, **scenario_method_options(sc, method))
        system, mats = self._chain(object_only)
        weights = priority_weights(sc, mats.points)
        C_star = desired_compliance(sc, mats.points)
        load = declared_load(sc, self.system, self.q0)
        problem = Problem(mats, C_star, weights, system, self.q0, load)
        syn = solver.synthesize(problem)
        return np.asarray(syn.K_j, dtype=float), syn.method

    def build(self) -> tuple[mujoco.MjModel, MjLayout]:
        """The model of :func:`~mpcc.simulation.mjcf.build_model` at θ(0)."""
        return build_model(self.sc, self.q0, timestep=1e-3, solref_time=2e-3)

    def prepare(self, model: mujoco.MjModel, layout: MjLayout) -> None:
        """Nothing: the planar servo has no terms beyond the tendons."""

    def reset(self, data: mujoco.MjData) -> None:
        """Nothing: no applied forces at t = 0."""

    def recorder(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        layout: MjLayout,
        *,
        K_j: Matrix,
        window: float,
        capacity: int,
        check_energy: bool,
    ) -> PlanarRecorder:
        """A :class:`Sampler` (with the obstacles' clearance) and its :class:`Monitor`."""
        self.discs, ob_warnings = parse_obstacles(list(self.sc.obstacles))
        self.warnings += ob_warnings
        arm_points = [len(b) + 1 for b in layout.link_bodies]
        clearance = Clearance(arm_points, self.discs, self.cfg.link_radius) if self.discs else None
        sampler = Sampler(model, data, layout, capacity, clearance)
        tol = self.cfg.steady_tolerance
        monitor = Monitor(window, tol, sampler.group_sizes(), capacity, check_energy=check_energy)
        self._link_names = layout.link_names
        return PlanarRecorder(data, sampler, monitor)

    def load_driver(self, data: mujoco.MjData, layout: MjLayout, rec: Any) -> Loads:
        """:class:`~mpcc.simulation.state.Loads` (world wrenches [fx, fy, m])."""
        return Loads(data, layout, self.cfg.loads)

    def stiffness_servo(self, method: str, method_name: str, object_only: bool) -> Controller:
        """:class:`mpcc.Controller` (its B_j unused: the runner keeps or re-derives B_j), on
        the chain this world closed."""
        system, mats = self._chain(object_only)
        return Controller.from_scenario(
            self.sc,
            method_name,
            object_only=object_only,
            damping=None if self.sc.damping is not None else 0.0,  # never both
            prepared=(system, self.closure, mats),
        )

    def prediction(self, K_j: Matrix) -> Prediction | None:
        """C_true·F (the full scenario, every virtual object), or None with a warning."""
        pred = linear_prediction(
            self.system, self.mats, self.q0, K_j, self.cfg.loads, object_in_world=False
        )
        if pred is None:
            self.warnings.append(
                "K_j leaves free modes: no linear prediction (C_true is unbounded)"
            )
        return pred

    def clearances(
        self, rec: Any, history: History
    ) -> tuple[dict[str, float | None] | None, float | None]:
        """Per link its smallest clearance to the discs, m, and the smallest of all."""
        if not self.discs:
            return None, None
        clear_all = rec.sampler.clear
        per_link = (float(c) for c in clear_all.min(axis=0))
        least = None if clear_all.size == 0 else float(clear_all.min())
        return dict(zip(self._link_names, per_link, strict=True)), least

    def info(self, common: dict[str, Any]) -> dict[str, Any]:
        """The common entries and the frames' angles at t = 0 (rad), for the plots."""
        common.pop("stiffness_updates")
        angles = {"frame_angles_t0": frame_angles(self.system, self.q0)}
        return insert_after(common, "joint_displacement", angles)


def simulate(
    scenario: Scenario | SpatialScenario | str | Path,
    method: str = "exact",
    *,
    object_only: bool = False,
    K_j: Matrix | None = None,
    settings: dict[str, Any] | None = None,
    progress: Progress | None = None,
) -> SimulationResult:
    """Simulate a scenario under the joint servo τ = K_j (θ(0) − θ) − B_j θ̇ (BLAS limited
    to one thread meanwhile).

    With ``recompute_stiffness`` K_j is re-solved at the current posture by
    :class:`mpcc.Controller` and B_j stays the t = 0 one (the Controller's default);
    ``recompute_damping: true`` re-derives the modal B_j of each new K_j instead.

    Spatial scenarios go to :func:`mpcc.simulation.spatial.simulate_spatial` (the same
    servo plus gravity compensation; 6-D loads and displacements).

    Args:
        scenario: A :class:`Scenario` or :class:`SpatialScenario`, a file path or a
            built-in name.
        method: The ``solve`` method giving K_j (ignored when ``K_j`` is given).
        object_only: Synthesise K_j for the object alone (the paper's baseline).
        K_j: A given joint stiffness ``(m, m)``, N·m/rad, instead of a method's.
        settings: Simulation settings overriding the scenario's ``simulation`` mapping
            (keys in :mod:`mpcc.simulation.config`).
        progress: Called with the fraction done after every recorded sample.

    Raises:
        SimulationError: Bad settings. A diverging run is not an error: the result has
            ``diverged`` set and no displacements.
    """
    with one_blas_thread(), computing("simulating in MuJoCo"):  # BLAS on one thread
        sc = (
            scenario
            if isinstance(scenario, Scenario | SpatialScenario)
            else load_any_scenario(scenario)
        )
        if isinstance(sc, SpatialScenario):
            from mpcc.simulation.spatial.run import simulate_spatial

            return simulate_spatial(
                sc, method, object_only=object_only, K_j=K_j, settings=settings, progress=progress
            )
        return run(PlanarWorld(sc, settings), method, object_only, K_j, progress)
