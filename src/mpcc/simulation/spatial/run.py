r"""Simulating a spatial scenario in MuJoCo under the gravity-compensated servo.

:func:`simulate_spatial` is the spatial :func:`mpcc.simulation.simulate`: it builds the
model from the reduced Pinocchio model (:mod:`.mjcf`), picks K_j (a ``solve`` method or a
given matrix) and B_j (modal, :mod:`mpcc.simulation.dynamics`), sets the time step from the
closed chain's highest frequency, and runs the servo

.. math:: \tau = K_j(\theta_r - \theta) - B_j\dot\theta + g(\theta) + \tau_o

(K_j, B_j as tendons, g(θ) by MuJoCo's gravity compensation, τ_o in ``qfrc_applied``;
:mod:`.gravity`) under the loads. With ``recompute_stiffness`` K_j is re-solved at the
current posture at every update time (:meth:`mpcc.control.SpatialController.stiffness`)
and the ``modal`` B_j follows it (:class:`~mpcc.simulation.dynamics.ModalDamping`, which
keeps it while K_j changes by less than 1 %); the energy test is then off (the servo is
no longer a fixed spring). It runs until the duration ends or the state is
steady, watching for divergence (:class:`mpcc.simulation.monitor.Monitor`). It records the
displacements of the object and the virtual objects (own frames at t = 0), the joints, the
clearance of each arm to its wall hole and the energy.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import mujoco
import numpy as np
import pinocchio as pin

from mpcc.models.gravity import gravity_compensation, set_gravity
from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.config import SimulationError
from mpcc.simulation.dynamics import ModalDamping, modal_damping, modes, stable_timestep
from mpcc.simulation.impedance import clear_servo_tendons, servo_torque, set_servo_tendons
from mpcc.simulation.monitor import mujoco_failure
from mpcc.simulation.result import History
from mpcc.simulation.spatial.config import SpatialConfig, parse_spatial_config
from mpcc.simulation.spatial.gravity import gravcomp_error
from mpcc.simulation.spatial.layout import build_spatial_model
from mpcc.simulation.spatial.prediction import spatial_prediction
from mpcc.simulation.spatial.recorder import Recorder
from mpcc.simulation.spatial.result import SpatialSimulationResult
from mpcc.simulation.spatial.wall import parse_walls
from mpcc.simulation.state import constraint_softness
from mpcc.solve import prepare, solve
from mpcc.types import Matrix

Progress = Callable[[float], None]
"""Called with the fraction of the run done (0..1)."""


def _damping(cfg: SpatialConfig, md: Any, layout: Any, m: int) -> Matrix:
    damping = cfg.base.damping
    if isinstance(damping, str):
        return modal_damping(md, layout, cfg.base.damping_ratio)
    b = np.asarray(damping, dtype=float)
    if b.ndim == 0:
        return float(b) * np.eye(m)
    if b.shape == (m,):
        return np.diag(b)
    if b.shape == (m, m) and np.allclose(b, b.T):
        return 0.5 * (b + b.T)
    raise SimulationError(
        f"must be a number, {m} numbers or a symmetric {m}×{m} matrix, got shape {b.shape}",
        field="simulation.damping",
    )


def simulate_spatial(
    scenario: SpatialScenario | str | Path,
    method: str = "paper",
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
        object_only: Synthesise K_j for the object alone (the seed's baseline).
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
    system, closure, mats = prepare(sc)
    q0 = closure.q
    cfg = parse_spatial_config(sc, mats.points, settings)
    base = cfg.base
    warnings: list[str] = []
    if cfg.squeeze:
        warnings.append(f"the declared squeeze ({cfg.squeeze:g} N) is not simulated")
    if K_j is None:
        sol = solve(sc, method, object_only=object_only)
        K, method_name = sol.K_j, sol.method
    else:
        K, method_name = np.asarray(K_j, dtype=float), "given"
        if base.recompute_interval is not None:
            raise SimulationError(
                "needs a method (a given K_j cannot be recomputed)",
                field="simulation.recompute_stiffness",
            )
    m = len(q0)
    if K.shape != (m, m):
        raise SimulationError(f"K_j must be {m}×{m}, got shape {K.shape}", field="stiffness")
    set_gravity(system.robot, cfg.gravity)
    comp = gravity_compensation(system, mats, q0, sc.object.mass)
    walls, wall_warnings = parse_walls(list(sc.obstacles))
    warnings += wall_warnings
    model, layout = build_spatial_model(
        sc, system, q0, gravity=cfg.gravity, walls=walls, timestep=1e-3, solref_time=2e-3
    )
    data = mujoco.MjData(model)
    md = modes(model, data, layout, K)
    dt_limit = stable_timestep(md)
    dt = base.timestep or dt_limit
    if base.timestep and md.omega_max * dt > 2.0:
        warnings.append(
            f"timestep {dt:g} s exceeds the stability limit 2/ω_max = {2 / md.omega_max:.3g} s"
        )
    model.opt.timestep = dt
    model.eq_solref[:, 0] = base.constraint_timeconst or 2.0 * dt
    model.eq_solref[:, 1] = 1.0
    B = _damping(cfg, md, layout, m)
    if base.controller == "tendon":
        set_servo_tendons(model, layout, K, B, q0)
    else:
        clear_servo_tendons(model)
    rng = np.random.default_rng(0)
    postures = [q0] + [q0 + 0.3 * rng.standard_normal(m) for _ in range(3)]
    grav_err = gravcomp_error(model, layout, system.robot, postures)
    if not cfg.gravity_compensation:
        model.body_gravcomp[layout.arm_bodies] = 0.0
    mujoco.mj_resetData(model, data)
    tau_o = comp.tau_object if cfg.gravity_compensation else np.zeros(m)
    data.qfrc_applied[layout.arm_dof] = tau_o
    mujoco.mj_forward(model, data)
    w_min = md.omega_min
    auto = float(np.clip(15.0 / w_min, 1.0, 120.0)) if w_min > 0 else 10.0
    duration = base.duration or auto + base.profile_end
    n_sub = max(1, round((base.record_interval or duration / 1000.0) / dt))
    n_rec = max(1, int(np.ceil(duration / (n_sub * dt))))
    holes = [(k, w, h) for k, a in enumerate(sc.arms) for w in walls if (h := w.hole_of(a.name))]
    rec = Recorder(
        model,
        data,
        layout,
        K_j=K,
        tau_o=tau_o,
        object_mass=sc.object.mass,
        gravity=cfg.gravity,
        compensated=cfg.gravity_compensation,
        holes=holes,
        link_radius=base.link_radius,
        window=max(2.0 / w_min if w_min > 0 else 1.0, 5 * n_sub * dt),
        tolerance=base.steady_tolerance,
        capacity=n_rec + 1,
    )
    monitor, history, probe = rec.monitor, rec.history, rec.probe
    interval = base.recompute_interval
    K_now, B_now, next_update, updates = K, B, interval, 0
    servo, damping = None, None  # K_j(θ) and B_j(K_j) at the current posture
    if interval is not None:
        from mpcc.control.spatial import SpatialController

        servo = SpatialController.from_scenario(sc, method, object_only=object_only, damping=0.0)
        if isinstance(base.damping, str):
            damping = ModalDamping(model, data, layout, base.damping_ratio)
        monitor.check_energy = False  # a changing spring is not a passive system

    def step(n: int) -> None:
        if base.controller == "tendon":
            mujoco.mj_step(model, data, nstep=n)
            return
        for _ in range(n):
            theta, dtheta = data.qpos[layout.arm_qpos], data.qvel[layout.arm_dof]
            data.qfrc_applied[layout.arm_dof] = tau_o + servo_torque(
                K_now, B_now, q0, theta, dtheta
            )
            mujoco.mj_step(model, data)

    work, last = 0.0, probe.poses()
    rec.record(work)
    wall0 = time.perf_counter()
    for k_rec in range(n_rec):
        s = base.profile_value(float(data.time))
        for name, w in cfg.loads.items():
            data.xfrc_applied[probe.bodies[name]] = s * np.asarray(w)
        left = n_sub
        while left:  # step to the next sample, re-solving K_j at its update times
            n = left
            if servo is not None and next_update is not None and interval is not None:
                if data.time >= next_update - 0.5 * dt:
                    K_now = servo.stiffness(data.qpos[layout.arm_qpos])
                    B_now = B if damping is None else damping(K_now)
                    if base.controller == "tendon":
                        set_servo_tendons(model, layout, K_now, B_now, q0)
                    next_update += interval
                    updates += 1
                n = min(left, max(1, round((next_update - data.time) / dt)))
            step(n)
            left -= n
        mujoco.mj_forward(model, data)
        now = probe.poses()
        for name, w in cfg.loads.items():
            (R0, p0), (R1, p1) = last[name], now[name]
            turn = np.asarray(pin.log3(R1 @ R0.T))  # world axes
            work += s * float(np.dot(w[:3], p1 - p0) + np.dot(w[3:], turn))
        last = now
        failure = mujoco_failure(data)
        if failure:
            monitor.failure = failure
            break
        rec.record(work)
        if progress:
            progress(min(1.0, float(data.time) / duration))
        if monitor.diverged or (base.stop_when_steady and k_rec % 10 == 9 and monitor.steady):
            break
    wall = time.perf_counter() - wall0
    diverged = monitor.diverged
    loads = {k: tuple(v) for k, v in cfg.loads.items()}
    weighs = float(np.linalg.norm(cfg.gravity)) > 0
    prediction = spatial_prediction(
        system, mats, q0, K, loads, weight=(sc.object.mass, cfg.gravity)
    )
    if weighs and not cfg.gravity_compensation:
        prediction = None
        warnings.append("gravity is not compensated: no linear prediction")
    elif prediction is None:
        warnings.append("K_j leaves free modes: no linear prediction (C_true is unbounded)")
    elif weighs and prediction.basis == "C_true":
        warnings.append(
            "the linear prediction C_true·F leaves out the geometric stiffness of the "
            "object's weight (gravity is on)"
        )
    clear_all = np.array(history.clearance) if holes else None
    arms_clear = [sc.arms[k].name for k, _, _ in holes]
    info: dict[str, Any] = {
        "kind": "spatial",
        "wall_time": wall,
        "real_time_factor": float(data.time) / wall if wall > 0 else None,
        "stable_timestep": dt_limit,
        "frequencies": [float(w) for w in md.omega],
        "free_modes": int(md.free.sum()),
        "damping": "modal" if isinstance(base.damping, str) else "given",
        "damping_ratio": base.damping_ratio if isinstance(base.damping, str) else None,
        "controller": base.controller,
        "stiffness_recomputed": interval,
        "stiffness_updates": updates,
        "profile": base.profile[0],
        "gravity": [float(x) for x in cfg.gravity],
        "gravity_compensation": None
        if not cfg.gravity_compensation
        else {
            "tau_object": [float(x) for x in tau_o],
            "contact_forces": [float(x) for x in comp.contact_forces],
            "max_error_vs_pinocchio": grav_err,
        },
        "constraint_softness": constraint_softness(model, data),
        "settling_time": None if diverged else _settling_time(history),
        "clearance_arms": arms_clear,
        "link_clearances": None
        if clear_all is None
        else {a: _finite(float(c)) for a, c in zip(arms_clear, clear_all.min(axis=0), strict=True)},
        "joint_displacement": None if diverged else [float(x) for x in history.joints[-1]],
        "q0": [float(x) for x in q0],
    }
    empty = clear_all is None or clear_all.size == 0
    min_clear = None if empty or clear_all is None else _finite(float(clear_all.min()))
    return SpatialSimulationResult(
        scenario=sc.name,
        method=method_name,
        object_only=object_only,
        K_j=K,
        B_j=B,
        loads=cast(dict[str, tuple[float, float, float]], loads),
        timestep=dt,
        duration=float(data.time),
        steady=bool(monitor.steady) and not diverged,
        diverged=diverged,
        failure=monitor.failure,
        object_displacement=None if diverged else history.object[-1],
        virtual_object_displacements=None
        if diverged
        else {v: s[-1] for v, s in history.virtual_objects.items()},
        prediction=prediction,
        min_clearance=min_clear,
        history=history,
        info=info,
        warnings=warnings,
    )


def _finite(x: float) -> float | None:
    return x if np.isfinite(x) else None


def _settling_time(h: History, band: float = 0.02) -> float:
    """Last time a controlled point's displacement was outside ±band of its final value, s."""
    t = h.array("t")
    last = 0.0
    for s in [h.array("object")] + [h.vo(v) for v in h.virtual_objects]:
        final = s[-1]
        scale = max(float(np.abs(final).max()), 1e-300)
        outside = np.nonzero(np.abs(s - final).max(axis=1) > band * scale)[0]
        if outside.size:
            last = max(last, float(t[min(outside[-1] + 1, len(t) - 1)]))
    return last
