r"""Simulating a spatial scenario in MuJoCo under the gravity-compensated servo.

:func:`simulate_spatial` is the spatial :func:`mpcc.simulation.simulate`: the scenario set
up as a :class:`~mpcc.simulation.spatial.world.SpatialWorld` (model from the reduced
Pinocchio model, gravity compensation, read-out in the bodies' own frames, wall
clearances) run by the shared pipeline (:func:`mpcc.simulation.runner.run`: K_j of a
``solve`` method or a given matrix, the modal B_j, the time step from the closed chain's
highest frequency, the loads, stepping until the duration ends or the state is steady),
under the servo

.. math:: \tau = K_j(\theta_r - \theta) - B_j\dot\theta + g(\theta) + \tau_o

(K_j, B_j as tendons, g(θ) by MuJoCo's gravity compensation, τ_o in ``qfrc_applied``;
:mod:`.gravity`). With ``recompute_stiffness`` K_j is re-solved at the current posture at
every update time (:meth:`mpcc.control.SpatialController.stiffness`) and the ``modal`` B_j
follows it (:class:`~mpcc.simulation.dynamics.ModalDamping`, which keeps it while K_j
changes by less than 1 %); the energy test is then off (the servo is no longer a fixed
spring). It records the displacements of the object and the virtual objects (own frames at
t = 0), the joints, the clearance of each arm to its wall hole and the energy.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.config import SimulationError
from mpcc.simulation.runner import Progress, run
from mpcc.simulation.spatial.result import SpatialSimulationResult
from mpcc.simulation.spatial.world import SpatialWorld
from mpcc.types import Matrix

__all__ = ["Progress", "simulate_spatial"]


def simulate_spatial(
    scenario: SpatialScenario | str | Path,
    method: str = "exact",
    *,
    object_only: bool = False,
    K_j: Matrix | None = None,
    settings: dict[str, Any] | None = None,
    progress: Progress | None = None,
) -> SpatialSimulationResult:
    """Simulate a spatial scenario under τ = K_j(θ_r − θ) − B_j θ̇ + g(θ) + τ_o.

    Args:
        scenario: A :class:`SpatialScenario`, a file path or a built-in name.
        method: The ``solve`` method giving K_j (ignored when ``K_j`` is given).
        object_only: Synthesise K_j for the object alone (the paper's baseline).
        K_j: A given joint stiffness ``(m, m)``, N·m/rad, instead of a method's.
        settings: Overrides of the scenario's ``simulation`` mapping (keys in
            :mod:`mpcc.simulation.spatial.config`).
        progress: Called with the fraction done after every recorded sample.

    Raises:
        SimulationError: Bad settings, or a planar scenario. A diverging run is not an
            error: the result has ``diverged`` set and no displacements.
    """
    sc = load_any_scenario(scenario) if isinstance(scenario, str | Path) else scenario
    if not isinstance(sc, SpatialScenario):
        raise SimulationError("simulate_spatial needs a spatial scenario", field="kind")
    result = run(SpatialWorld(sc, settings), method, object_only, K_j, progress)
    return cast(SpatialSimulationResult, result)
