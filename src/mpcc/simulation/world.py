"""What a task space (planar, spatial) gives the shared runner (:mod:`.runner`).

A *world* is one scenario set up for simulation in one task space: its checked settings,
its MuJoCo model and index map, how its state is read (a :class:`Recorder`), how its loads
become ``xfrc_applied`` (a :class:`LoadDriver`), the servo's extra terms (the spatial
gravity compensation and feed-forward τ_o) and its linear prediction. The runner does the
rest, once for both: K_j and B_j, the time step, the stepping loop with stiffness
recomputation, the steady-state and divergence watch, and the result. Implemented by
:class:`mpcc.simulation.run.PlanarWorld` and
:class:`mpcc.simulation.spatial.world.SpatialWorld`.
"""

from __future__ import annotations

from typing import Any, Protocol

import mujoco

from mpcc.simulation.config import SimConfig
from mpcc.simulation.mjcf import MjLayout
from mpcc.simulation.monitor import Monitor
from mpcc.simulation.prediction import Prediction
from mpcc.simulation.result import History, SimulationResult
from mpcc.types import Matrix, Vector


class Recorder(Protocol):
    """Records a run's samples and feeds its :class:`~mpcc.simulation.monitor.Monitor`."""

    monitor: Monitor

    def record(self, K_now: Matrix, work: float) -> None:
        """Record the current state (derived quantities up to date).

        Args:
            K_now: The servo's current stiffness ``(m, m)``, N·m/rad.
            work: Work done by the loads since t = 0, J.
        """

    @property
    def history(self) -> History:
        """The samples recorded so far."""


class LoadDriver(Protocol):
    """Applies the loads (``xfrc_applied``) and integrates their work."""

    work: float
    """Work done by the loads since t = 0, J."""

    def apply(self, s: float) -> None:
        """Apply every load scaled by the profile value ``s``."""

    def advance(self, s: float) -> None:
        """Add the loads' work (scaled by ``s``) since the last call (state refreshed)."""


class StiffnessServo(Protocol):
    """Re-solves K_j at a posture (``mpcc.Controller`` or ``mpcc.SpatialController``)."""

    def stiffness(self, theta: Vector) -> Matrix:
        """K_j ``(m, m)``, N·m/rad, at the joint posture ``theta`` ``(m,)``."""


class World(Protocol):
    """One scenario set up in its task space (see the module docstring).

    Attributes:
        sc: The scenario.
        cfg: The checked settings (a spatial run's :attr:`SpatialConfig.base`).
        loads: Point → world wrench ``(l,)`` (N, N·m) at full profile.
        squeeze: The declared squeeze, N (not simulated).
        q0: θ(0), the closed posture and the servo's rest posture ``(m,)``, rad.
        warnings: Plain-language warnings, appended to as the run goes.
        check_step_map: Halve the automatic time step until the linearised step map is
            stable (:func:`~mpcc.simulation.dynamics.step_spectral_radius`).
        recompute_damping: Re-derive the modal B_j of every recomputed K_j.
        object_rotation: The object frame's world rotation at t = 0 ``(3, 3)``.
        history_object_frame: ``"world"`` or ``"body"``: the axes the recorder's
            ``history.object`` is in (the result reports both).
    """

    sc: Any
    cfg: SimConfig
    loads: dict[str, tuple[float, ...]]
    squeeze: float
    q0: Vector
    warnings: list[str]
    check_step_map: bool
    recompute_damping: bool
    object_rotation: Matrix
    history_object_frame: str

    @property
    def tau_o(self) -> Vector | None:
        """Constant feed-forward ``(m,)`` N·m the callback servo adds, or None."""

    @property
    def result_type(self) -> type[SimulationResult]:
        """The result class."""

    def synthesise(self, method: str, object_only: bool) -> tuple[Matrix, str]:
        """K_j ``(m, m)`` (N·m/rad) of a ``solve`` method, and the method's name."""

    def build(self) -> tuple[mujoco.MjModel, MjLayout]:
        """The MuJoCo model at θ(0) and its index map."""

    def prepare(self, model: mujoco.MjModel, layout: MjLayout) -> None:
        """Adjust the model once K_j and B_j are in its tendons (before the state reset)."""

    def reset(self, data: mujoco.MjData) -> None:
        """Set the applied forces of t = 0 after ``mj_resetData`` (before ``mj_forward``)."""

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
    ) -> Recorder:
        """The run's recorder (steady window ``window`` s, at most ``capacity`` samples)."""

    def load_driver(self, data: mujoco.MjData, layout: MjLayout, rec: Recorder) -> LoadDriver:
        """The run's loads on ``data``."""

    def stiffness_servo(self, method: str, method_name: str, object_only: bool) -> StiffnessServo:
        """The controller re-solving K_j (``recompute_stiffness``)."""

    def prediction(self, K_j: Matrix) -> Prediction | None:
        """The linear prediction for K_j (warnings appended), or None."""

    def clearances(
        self, rec: Recorder, history: History
    ) -> tuple[dict[str, float | None] | None, float | None]:
        """Per link or arm, the smallest clearance over the run, m, and the smallest of all
        (Nones without obstacles)."""

    def info(self, common: dict[str, Any]) -> dict[str, Any]:
        """The result's ``info``: the runner's ``common`` entries with the world's own."""
