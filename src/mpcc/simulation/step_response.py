r"""Step responses at the controlled points: measured in MuJoCo, predicted, desired.

For each controlled point in turn, a small step force along one translation axis of its
body frame at t = 0 (:func:`step_axis`: x planar; spatial, the axis of largest desired
compliance) is applied there alone, and the point's displacement along that axis is
recorded (spatial: the 6-D body-frame displacement's component). The same measures
(:func:`mpcc.analysis.step_response.trace_metrics`: final value, overshoot, 2 % settling
time, and the natural frequency and damping ratio of a fitted second-order response) are
taken of three traces:

* **measured**: the MuJoCo run (its own inertias, the soft grasp constraints, the servo
  with the run's K_j and B_j);
* **predicted**: the full linearised closed chain with the same K_j and B_j
  (:func:`mpcc.analysis.step_response.closed_chain_step`), multi-modal. A spatial run
  starts at θ_r carrying the object's weight (gravity compensation and the feed-forward
  τ_o), so its stiffness is the tangent stiffness of that weight-loaded equilibrium
  (:func:`mpcc.simulation.spatial.prediction.weight_tangent_stiffness`);
* **desired**: the per-point model Λ_i ẍ + D* ẋ + K* x = F the scenario asks for (only
  with the ``damping`` key).

The predicted and desired dominant modes (|λ| and −Re λ/|λ| of the mode with the largest
step residue) are reported too.
"""

from __future__ import annotations

from typing import Any, NamedTuple, cast

import numpy as np

from mpcc.analysis.apparent_inertia import apparent_inertia, chain_inertia
from mpcc.analysis.impedance import inverse
from mpcc.analysis.prediction import body_rotations, wrench_to_body, wrench_to_world
from mpcc.analysis.step_response import (
    StepMetrics,
    closed_chain_step,
    linear_step,
    trace_metrics,
)
from mpcc.scenario.spatial import AnyScenario, SpatialScenario
from mpcc.simulation.config import SimulationError
from mpcc.simulation.run import simulate
from mpcc.simulation.spatial.prediction import weight_tangent_stiffness
from mpcc.simulation.spatial.world import SpatialWorld
from mpcc.solve import desired_compliance, prepare, solve
from mpcc.types import Matrix, Vector


class PointStep(NamedTuple):
    """One point's step test.

    Attributes:
        point: Its name. force: The step force along its body axis ``axis``, N.
        measured, predicted, desired: The measures of each trace (desired ``None``
            without the ``damping`` key).
        predicted_mode, desired_mode: (ω rad/s, ζ) of the dominant mode.
        t: Sample times ``(k,)``, s. y_measured, y_predicted, y_desired: the traces, m.
        axis: The body-frame translation axis stepped and measured (0, 1, 2: x, y, z).
    """

    point: str
    force: float
    measured: StepMetrics
    predicted: StepMetrics
    desired: StepMetrics | None
    predicted_mode: tuple[float, float]
    desired_mode: tuple[float, float] | None
    t: Vector
    y_measured: Vector
    y_predicted: Vector
    y_desired: Vector | None
    axis: int = 0


class _Chain(NamedTuple):
    """What every point's test shares: the scenario, the solve, the linear model."""

    sc: AnyScenario
    method: str
    object_only: bool
    K_j: Matrix
    inertia: Any
    K_r: Matrix | None


def step_axis(scenario: AnyScenario, C_block: Matrix) -> int:
    """The body-frame axis a point is stepped along: x planar; spatial, the translation
    axis of largest desired compliance C*_kk (the first of equals)."""
    if scenario.task_dim == 3:
        return 0
    return int(np.argmax(np.diag(C_block)[:3]))


def point_step_responses(
    scenario: AnyScenario,
    method: str = "exact",
    displacement: float = 1e-4,
    *,
    object_only: bool = False,
) -> list[PointStep]:
    """Step-test every controlled point of a scenario (see the module docstring).

    Args:
        scenario: A planar or spatial scenario (with or without ``damping``).
        method: The ``solve`` method giving K_j.
        displacement: The desired static displacement of the step, m: each point's
            step force is this over its desired compliance C*_kk along the step axis
            (small, so that the linear prediction holds: the load's geometric stiffness
            stays negligible).
        object_only: K_j (and B_j, from the object's ``damping`` block) for the object
            alone; every point is still step-tested, a virtual object without a desired
            response.

    Raises:
        SimulationError: A spatial scenario without gravity compensation (its step starts
            from no equilibrium the prediction knows).
    """
    sol = solve(scenario, method, object_only=object_only)
    system, closure, mats = prepare(scenario)
    l = mats.task_dim
    C_star = desired_compliance(scenario, mats.points)
    inertia = apparent_inertia(mats, chain_inertia(scenario, system, closure.q))
    rot = body_rotations(system, closure.q)
    K_r = None if l == 3 else _loaded_stiffness(scenario, system, closure.q, sol.K_j, inertia.N)
    chain = _Chain(scenario, method, object_only, sol.K_j, inertia, K_r)
    D_star = {}
    if sol.impedance is not None and sol.impedance.damping is not None:
        D = sol.impedance.damping.D_star
        D_star = {p: D[l * i : l * i + l, l * i : l * i + l] for i, p in enumerate(sol.points)}
    out = []
    for i, p in enumerate(mats.points):
        rows = slice(l * i, l * i + l)
        axis = step_axis(scenario, C_star[rows, rows])
        F = np.zeros(l)
        F[axis] = displacement / C_star[l * i + axis, l * i + axis]
        lam = inertia.Lambda[p]
        des = None
        if p in D_star and lam is not None:
            des = (lam, D_star[p], inverse(C_star[rows, rows]))
        out.append(_one_point(chain, p, mats.P[rows], rot[p], F, axis, des))
    return out


def _loaded_stiffness(
    sc: AnyScenario, system: Any, q: Vector, K_j: Matrix, N: Matrix
) -> Matrix | None:
    """The spatial chain's tangent stiffness under the object's weight (None: no weight),
    the equilibrium the gravity-compensated run starts from."""
    world = SpatialWorld(cast(SpatialScenario, sc), None)
    gravity = world.spatial.gravity
    if not world.compensated and float(np.linalg.norm(gravity)) > 0:
        raise SimulationError(
            "step responses need the gravity compensation on (or gravity off)",
            field="simulation.gravity_compensation",
        )
    if sc.object.mass * float(np.linalg.norm(gravity)) == 0:
        return None
    K_r = weight_tangent_stiffness(system, q, K_j, sc.object.mass, gravity, N)
    if K_r is None:
        raise SimulationError("no stable equilibrium under the object's weight", field="gravity")
    return K_r


def _one_point(
    c: _Chain,
    p: str,
    P_i: Matrix,
    R: Matrix,
    F: Vector,
    axis: int,
    des: tuple[Matrix, Matrix, Matrix] | None,
) -> PointStep:
    world = [float(x) for x in wrench_to_world(F, R)]
    load = {"object": world} if p == "object" else {"virtual_objects": {p: world}}
    N, M_r = c.inertia.N, c.inertia.M_r
    # A first run fixes K_j and B_j; the horizon comes from their prediction.
    probe = np.linspace(0.0, 30.0, 6001)
    B_j = _run(c.sc, c.method, c.object_only, load, 0.01).B_j
    pred = closed_chain_step(P_i, N, M_r, c.K_j, B_j, F, axis, probe, c.K_r)
    m0 = trace_metrics(probe, pred.y, pred.final, pred.omega, pred.zeta)
    T = float(np.clip(2.0 * m0.settling_time + 12.0 / max(pred.omega, 1e-3), 0.5, 30.0))
    res = _run(c.sc, c.method, c.object_only, load, T)
    t = res.history.array("t")
    disp = res.history.array("object") if p == "object" else res.history.vo(p)
    if p == "object" and F.size == 3:  # planar: the object is recorded in world axes
        disp = np.array([wrench_to_body(d, R) for d in disp])
    y = disp[:, axis]
    pred = closed_chain_step(P_i, N, M_r, c.K_j, B_j, F, axis, t, c.K_r)
    predicted = trace_metrics(t, pred.y, pred.final, pred.omega, pred.zeta)
    tail = max(3, len(t) // 20)
    measured = trace_metrics(t, y, float(np.mean(y[-tail:])), predicted.omega, predicted.zeta)
    desired, y_des, mode = None, None, None
    if des is not None:
        d = linear_step(des[0], des[1], des[2], F, np.eye(F.size)[axis], t)
        desired = trace_metrics(t, d.y, d.final, d.omega, d.zeta)
        y_des, mode = d.y, (d.omega, d.zeta)
    modes = (pred.omega, pred.zeta)
    traces = (t, y, pred.y, y_des)
    return PointStep(p, float(F[axis]), measured, predicted, desired, modes, mode, *traces, axis)


def _run(
    sc: AnyScenario, method: str, object_only: bool, load: dict[str, Any], duration: float
) -> Any:
    settings = {
        "load": load,
        "profile": "step",
        "stop_when_steady": False,
        "duration": duration,
        "record_interval": duration / 1500,
    }
    sc = sc.model_copy(update={"load": None})
    return simulate(sc, method, object_only=object_only, settings=settings)


def step_responses_to_dict(steps: list[PointStep]) -> dict[str, Any]:
    """The JSON form: per point the force and the measured, predicted and desired measures."""

    def metrics(m: StepMetrics | None) -> dict[str, float] | None:
        return None if m is None else {k: float(v) for k, v in m._asdict().items()}

    return {
        s.point: {
            "force_N": s.force,
            "axis": f"{'xyz'[s.axis]} (body frame)",
            "measured": metrics(s.measured),
            "predicted": metrics(s.predicted),
            "desired": metrics(s.desired),
            "predicted_dominant_mode": {"omega": s.predicted_mode[0], "zeta": s.predicted_mode[1]},
            "desired_dominant_mode": None
            if s.desired_mode is None
            else {"omega": s.desired_mode[0], "zeta": s.desired_mode[1]},
        }
        for s in steps
    }


def step_report(
    scenario: AnyScenario | str, method: str = "exact", object_only: bool = False
) -> dict[str, Any]:
    """:func:`step_responses_to_dict` of :func:`point_step_responses` for a scenario (or
    a file or built-in name)."""
    from mpcc.scenario.load import load_any_scenario

    sc = load_any_scenario(scenario) if isinstance(scenario, str) else scenario
    return step_responses_to_dict(point_step_responses(sc, method, object_only=object_only))


def step_lines(report: dict[str, Any]) -> list[str]:
    """One plain line per point and trace: ω, ζ, overshoot, settling time."""
    out = []
    for p, r in report.items():
        for which in ("measured", "predicted", "desired"):
            m = r[which]
            if m is not None:
                out.append(
                    f"{p:>8} {which:>9}: ω = {m['omega']:.4g} rad/s, ζ = {m['zeta']:.3g}, "
                    f"overshoot {100 * m['overshoot']:.3g} %, settling {m['settling_time']:.3g} s"
                )
    return out
