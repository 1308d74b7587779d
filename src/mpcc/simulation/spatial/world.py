r"""A spatial scenario set up for the shared runner (:func:`mpcc.simulation.runner.run`).

:class:`SpatialWorld` is the spatial :class:`~mpcc.simulation.world.World`: the model from
the reduced Pinocchio model (:mod:`.layout`, :mod:`.mjcf`) under the scenario's gravity,
the servo's extra terms

.. math:: \tau = K_j(\theta_r - \theta) - B_j\dot\theta + g(\theta) + \tau_o

(g(θ) by MuJoCo's gravity compensation, τ_o in ``qfrc_applied``; :mod:`.gravity`), the
read-out in each body's own frame at t = 0 (:mod:`.probe`, :mod:`.recorder`), the wall
holes' clearances (:mod:`.wall`) and the linear prediction (:mod:`.prediction`: the tangent
compliance under the object's weight when gravity is on).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from mpcc.analysis.load_frames import rotations_at
from mpcc.models.gravity import gravity_compensation, set_gravity
from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.prediction import Prediction
from mpcc.simulation.result import History
from mpcc.simulation.runner import insert_after
from mpcc.simulation.spatial.config import parse_spatial_config
from mpcc.simulation.spatial.gravity import gravcomp_error
from mpcc.simulation.spatial.layout import SpatialLayout, build_spatial_model
from mpcc.simulation.spatial.prediction import spatial_prediction
from mpcc.simulation.spatial.probe import SpatialLoads
from mpcc.simulation.spatial.recorder import Recorder
from mpcc.simulation.spatial.result import SpatialSimulationResult
from mpcc.simulation.spatial.wall import parse_walls
from mpcc.solve import prepare, solve
from mpcc.types import Matrix


class SpatialWorld:
    """A spatial scenario set up for the runner (see the module docstring).

    Args:
        sc: The scenario.
        settings: Overrides of its ``simulation`` mapping
            (:func:`~mpcc.simulation.spatial.config.parse_spatial_config`).
    """

    check_step_map = False
    result_type = SpatialSimulationResult
    history_object_frame = "body"  # the probe records each body in its frame at t = 0

    def __init__(self, sc: SpatialScenario, settings: dict[str, Any] | None) -> None:
        self.sc = sc
        self.system, closure, self.mats = prepare(sc)
        self.q0 = closure.q
        rotations = rotations_at(self.system, self.q0)
        self.object_rotation = rotations["object"]
        self.spatial = parse_spatial_config(sc, self.mats.points, settings, rotations)
        self.cfg = self.spatial.base
        self.loads: dict[str, tuple[float, ...]] = {
            k: tuple(v) for k, v in self.spatial.loads.items()
        }
        self.squeeze = self.spatial.squeeze
        self.recompute_damping = isinstance(self.cfg.damping, str)  # always, when modal
        self.compensated = self.spatial.gravity_compensation
        self.tau_o = np.zeros(len(self.q0))
        self.warnings: list[str] = []
        self.holes: list[Any] = []

    def synthesise(self, method: str, object_only: bool) -> tuple[Matrix, str]:
        """K_j of :func:`mpcc.solve`."""
        sol = solve(self.sc, method, object_only=object_only)
        return sol.K_j, sol.method

    def build(self) -> tuple[mujoco.MjModel, SpatialLayout]:
        """The model at θ_r under the gravity setting, with the walls drawn; the
        feed-forward τ_o carrying the object (:func:`mpcc.models.gravity.gravity_compensation`)."""
        sc, gravity = self.sc, self.spatial.gravity
        set_gravity(self.system.robot, gravity)
        self.comp = gravity_compensation(self.system, self.mats, self.q0, sc.object.mass)
        walls, wall_warnings = parse_walls(list(sc.obstacles))
        self.warnings += wall_warnings
        self.holes = [
            (k, w, h) for k, a in enumerate(sc.arms) for w in walls if (h := w.hole_of(a.name))
        ]
        return build_spatial_model(
            sc, self.system, self.q0, gravity=gravity, walls=walls, timestep=1e-3, solref_time=2e-3
        )

    def prepare(self, model: mujoco.MjModel, layout: Any) -> None:
        """Check MuJoCo's gravity compensation against Pinocchio's g(θ) (θ_r and 3 random
        postures), and switch it and τ_o off without ``gravity_compensation``."""
        m = len(self.q0)
        rng = np.random.default_rng(0)
        postures = [self.q0] + [self.q0 + 0.3 * rng.standard_normal(m) for _ in range(3)]
        self.grav_err = gravcomp_error(model, layout, self.system.robot, postures)
        if not self.compensated:
            model.body_gravcomp[layout.arm_bodies] = 0.0
        self.tau_o = self.comp.tau_object if self.compensated else np.zeros(m)
        self._arm_dof = layout.arm_dof

    def reset(self, data: mujoco.MjData) -> None:
        """τ_o into ``qfrc_applied``."""
        data.qfrc_applied[self._arm_dof] = self.tau_o

    def recorder(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        layout: Any,
        *,
        K_j: Matrix,
        window: float,
        capacity: int,
        check_energy: bool,
    ) -> Recorder:
        """A :class:`~mpcc.simulation.spatial.recorder.Recorder` (energy with τ_o's and the
        weights' potentials, the holes' clearances)."""
        rec = Recorder(
            model,
            data,
            layout,
            K_j=K_j,
            tau_o=self.tau_o,
            object_mass=self.sc.object.mass,
            gravity=self.spatial.gravity,
            compensated=self.compensated,
            holes=self.holes,
            link_radius=self.cfg.link_radius,
            window=window,
            tolerance=self.cfg.steady_tolerance,
            capacity=capacity,
        )
        rec.monitor.check_energy = check_energy  # a changing spring is not a passive system
        return rec

    def load_driver(self, data: mujoco.MjData, layout: Any, rec: Any) -> SpatialLoads:
        """:class:`~mpcc.simulation.spatial.probe.SpatialLoads` on the recorder's probe."""
        return SpatialLoads(data, rec.probe, self.loads)

    def stiffness_servo(self, method: str, method_name: str, object_only: bool) -> Any:
        """:class:`mpcc.control.SpatialController` (object pose from the tips; its
        ``stiffness`` only, so no compiled tick)."""
        from mpcc.control.spatial import SpatialController

        return SpatialController.from_scenario(
            self.sc,
            method,
            object_only=object_only,
            damping=None if self.sc.damping is not None else 0.0,  # never both
            compiled=False,
        )

    def prediction(self, K_j: Matrix) -> Prediction | None:
        """C_true·F, or the tangent compliance under the weight with gravity on; None (and a
        warning) when uncompensated or unbounded."""
        gravity, warnings = self.spatial.gravity, self.warnings
        weighs = float(np.linalg.norm(gravity)) > 0
        prediction = spatial_prediction(
            self.system, self.mats, self.q0, K_j, self.loads, weight=(self.sc.object.mass, gravity)
        )
        if weighs and not self.compensated:
            prediction = None
            warnings.append("gravity is not compensated: no linear prediction")
        elif prediction is None:
            warnings.append("K_j leaves free modes: no linear prediction (C_true is unbounded)")
        elif weighs and prediction.basis == "C_true":
            warnings.append(
                "the linear prediction C_true·F leaves out the geometric stiffness of the "
                "object's weight (gravity is on)"
            )
        return prediction

    def clearances(
        self, rec: Any, history: History
    ) -> tuple[dict[str, float | None] | None, float | None]:
        """Per arm through a hole its smallest clearance, m (None: never reached the wall),
        and the smallest of all."""
        if not self.holes:
            return None, None
        clear_all = np.array(history.clearance)
        per_arm = clear_all.min(axis=0)
        arms = [self.sc.arms[k].name for k, _, _ in self.holes]
        least = None if clear_all.size == 0 else _finite(float(clear_all.min()))
        return {a: _finite(float(c)) for a, c in zip(arms, per_arm, strict=True)}, least

    def info(self, common: dict[str, Any]) -> dict[str, Any]:
        """``kind``, the common entries, the gravity and its compensation, the arms whose
        clearance is recorded."""
        common.pop("damping_recomputed")
        comp = {
            "tau_object": [float(x) for x in self.tau_o],
            "contact_forces": [float(x) for x in self.comp.contact_forces],
            "max_error_vs_pinocchio": self.grav_err,
        }
        gravity = {
            "gravity": [float(x) for x in self.spatial.gravity],
            "gravity_compensation": comp if self.compensated else None,
        }
        out = insert_after({"kind": "spatial", **common}, "profile", gravity)
        arms = [self.sc.arms[k].name for k, _, _ in self.holes]
        return insert_after(out, "settling_time", {"clearance_arms": arms})


def _finite(x: float) -> float | None:
    return x if np.isfinite(x) else None
