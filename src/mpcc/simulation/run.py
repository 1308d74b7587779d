"""Simulating a scenario in MuJoCo: the seed's servo (eq. 51) holding the closed chain.

:func:`simulate` builds the model (:mod:`.mjcf`), picks K_j (any ``solve`` method, or a
given matrix) and B_j (:mod:`.dynamics`), sets the time step from the closed chain's
highest frequency, applies the loads and runs until the duration ends or the state is
steady, watching for divergence (:mod:`.monitor`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from threadpoolctl import ThreadpoolController

from mpcc.control import Controller
from mpcc.methods import Problem, get_method
from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.schema import Scenario
from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.clearance import Clearance, parse_obstacles
from mpcc.simulation.config import SimConfig, SimulationError, parse_config
from mpcc.simulation.dynamics import (
    STEP_RADIUS_TOL,
    ModalDamping,
    Modes,
    modal_damping,
    modes,
    stable_timestep,
    step_spectral_radius,
)
from mpcc.simulation.impedance import ServoTendons, clear_servo_tendons, servo_torque
from mpcc.simulation.mjcf import MjLayout, build_model
from mpcc.simulation.monitor import Monitor, mujoco_failure
from mpcc.simulation.prediction import frame_angles, linear_prediction
from mpcc.simulation.result import History, SimulationResult
from mpcc.simulation.state import Loads, Sampler, constraint_softness, refresh
from mpcc.solve import (
    declared_load,
    desired_compliance,
    prepare,
    scenario_method_options,
)
from mpcc.types import Matrix

Progress = Callable[[float], None]
"""Called with the fraction of the run done (0..1)."""
SAMPLES = 250
"""Samples recorded per run by default (``record_interval: auto``), at most
:data:`SAMPLE_PERIOD` / ω_min apart."""
SAMPLE_PERIOD = 0.5
"""Largest automatic sample interval × ω_min (the slowest resisted mode): ≥ 4 samples per
steady-state window 2/ω_min."""


def _synthesise(
    sc: Scenario, method: str, object_only: bool, prepared: tuple[Any, Any, Any]
) -> tuple[Matrix, str]:
    """K_j of ``method`` (as :func:`mpcc.solve` gives it, without its analysis report)."""
    solver = get_method(method, **scenario_method_options(sc, method))
    system, closure, mats = prepare(sc, object_only) if object_only else prepared
    weights = tuple(float(sc.weights.get(p, 1.0)) for p in mats.points)
    C_star = desired_compliance(sc, mats.points)
    problem = Problem(mats, C_star, weights, system, closure.q, declared_load(sc))
    syn = solver.synthesize(problem)
    return np.asarray(syn.K_j, dtype=float), syn.method


def _set_timestep(model: mujoco.MjModel, data: mujoco.MjData, cfg: SimConfig, dt: float) -> None:
    """Time step dt (s) and the grasp constraints' time constant; state reset to t = 0."""
    model.opt.timestep = dt
    model.eq_solref[:, 0] = cfg.constraint_timeconst or 2.0 * dt
    model.eq_solref[:, 1] = 1.0
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)


def _damping(cfg: SimConfig, md: Modes, layout: MjLayout, m: int) -> Matrix:
    if isinstance(cfg.damping, str):
        return modal_damping(md, layout, cfg.damping_ratio)
    b = np.asarray(cfg.damping, dtype=float)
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


_BLAS: ThreadpoolController | None = None


def _one_blas_thread() -> Any:
    """A context limiting BLAS/LAPACK to one thread: at the simulator's sizes (≤ 30×30)
    OpenBLAS's threads only add hand-over cost, and with the other cores busy a threaded
    call stalls for up to ~20 ms (measured: docs/simulation.md). The controller (its scan
    of the loaded libraries costs ~2 ms) is made once per process."""
    global _BLAS
    if _BLAS is None:
        _BLAS = ThreadpoolController()
    return _BLAS.limit(limits=1, user_api="blas")


def simulate(
    scenario: Scenario | str | Path,
    method: str = "paper",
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
        object_only: Synthesise K_j for the object alone (the seed's baseline).
        K_j: A given joint stiffness ``(m, m)``, N·m/rad, instead of a method's.
        settings: Simulation settings overriding the scenario's ``simulation`` mapping
            (keys in :mod:`mpcc.simulation.config`).
        progress: Called with the fraction done after every recorded sample.

    Raises:
        SimulationError: Bad settings. A diverging run is not an error: the result has
            ``diverged`` set and no displacements.
    """
    with _one_blas_thread():  # BLAS on one thread for the whole call
        return _simulate(scenario, method, object_only, K_j, settings, progress)


def _simulate(
    scenario: Scenario | str | Path,
    method: str,
    object_only: bool,
    K_j: Matrix | None,
    settings: dict[str, Any] | None,
    progress: Progress | None,
) -> SimulationResult:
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
    system, closure, mats = prepare(sc)
    q0 = closure.q
    declared = sc.load.model_dump() if sc.load is not None else None
    cfg = parse_config(sc.simulation, mats.points, settings, declared)
    warnings: list[str] = []
    if cfg.squeeze:
        warnings.append(f"the declared squeeze ({cfg.squeeze:g} N) is not simulated")
    if K_j is None:
        K, method_name = _synthesise(sc, method, object_only, (system, closure, mats))
    else:
        K, method_name = np.asarray(K_j, dtype=float), "given"
        if cfg.recompute_interval is not None:
            raise SimulationError(
                "needs a method (a given K_j cannot be recomputed)",
                field="simulation.recompute_stiffness",
            )
    m = len(q0)
    if K.shape != (m, m):
        raise SimulationError(f"K_j must be {m}×{m}, got shape {K.shape}", field="stiffness")
    model, layout = build_model(sc, q0, timestep=1e-3, solref_time=2e-3)
    data = mujoco.MjData(model)
    md = modes(model, data, layout, K)
    dt_limit = stable_timestep(md)
    dt = cfg.timestep or dt_limit
    if cfg.timestep and md.omega_max * dt > 2.0:
        warnings.append(
            f"timestep {dt:g} s exceeds the stability limit 2/ω_max = {2 / md.omega_max:.3g} s"
        )
    B = _damping(cfg, md, layout, m)
    tendons = ServoTendons(model, layout, q0)
    if cfg.controller == "tendon":
        tendons.set(K, B)
    else:
        clear_servo_tendons(model)
    _set_timestep(model, data, cfg, dt)
    radius = step_spectral_radius(model, data)
    while cfg.timestep is None and radius > 1.0 + STEP_RADIUS_TOL and dt > 1e-3 * dt_limit:
        dt *= 0.5  # the automatic step must be stable: halve it until it is
        _set_timestep(model, data, cfg, dt)
        radius = step_spectral_radius(model, data)
    if radius > 1.0 + STEP_RADIUS_TOL:
        warnings.append(f"the linearised step map is unstable at dt = {dt:g} s ({radius:.6g})")
    _set_timestep(model, data, cfg, dt)  # the finite differences leave derived quantities
    w_min = md.omega_min
    auto = float(np.clip(15.0 / w_min, 1.0, 120.0)) if w_min > 0 else 10.0
    duration = cfg.duration or auto + cfg.profile_end
    interval = duration / SAMPLES if w_min <= 0 else min(duration / SAMPLES, SAMPLE_PERIOD / w_min)
    n_sub = max(1, round((cfg.record_interval or interval) / dt))
    n_rec = max(1, int(np.ceil(duration / (n_sub * dt))))
    window = max(2.0 / w_min if w_min > 0 else 1.0, 5 * n_sub * dt)
    discs, ob_warnings = parse_obstacles(list(sc.obstacles))
    warnings += ob_warnings
    arm_points = [len(b) + 1 for b in layout.link_bodies]
    clearance = Clearance(arm_points, discs, cfg.link_radius) if discs else None
    sampler = Sampler(model, data, layout, n_rec + 1, clearance)
    monitor = Monitor(
        window,
        cfg.steady_tolerance,
        sampler.group_sizes(),
        n_rec + 1,
        check_energy=cfg.recompute_interval is None,
    )
    loads = Loads(data, layout, cfg.loads)

    K_now, B_now, next_update = K, B, cfg.recompute_interval
    servo = None  # K_j(q) at the current posture, for recompute_stiffness
    damping = None  # B_j(K_j) at the current posture, for recompute_damping
    if next_update is not None:
        # B_j stays the t = 0 one (as mpcc.Controller keeps its modal B_j) unless asked
        servo = Controller.from_scenario(sc, method_name, object_only=object_only, damping=0.0)
        if cfg.recompute_damping and isinstance(cfg.damping, str):
            damping = ModalDamping(model, data, layout, cfg.damping_ratio)

    def record() -> None:
        energy, spring = sampler.record(K_now)
        monitor.update(float(data.time), sampler.flat(), energy, spring, loads.work)

    def step(n: int) -> None:
        if cfg.controller == "tendon":
            mujoco.mj_step(model, data, nstep=n)
            return
        for _ in range(n):
            theta, dtheta = data.qpos[layout.arm_qpos], data.qvel[layout.arm_dof]
            data.qfrc_applied[layout.arm_dof] = servo_torque(K_now, B_now, q0, theta, dtheta)
            mujoco.mj_step(model, data)

    record()
    wall0 = time.perf_counter()
    for k_rec in range(n_rec):
        s = cfg.profile_value(float(data.time))
        loads.apply(s)
        left = n_sub
        while left:  # step to the next sample, re-solving K_j at its update times
            n = left
            if next_update is not None:
                assert servo is not None
                if data.time >= next_update - 0.5 * dt:
                    K_now = servo.stiffness(data.qpos[layout.arm_qpos])
                    if damping is not None:
                        B_now = damping(K_now)
                        if cfg.controller == "tendon":
                            tendons.set(K_now, B_now)
                    elif cfg.controller == "tendon":
                        tendons.set_stiffness(K_now)  # B_j's terms stay those of t = 0
                    next_update += cfg.recompute_interval or 0.0
                n = min(left, max(1, round((next_update - data.time) / dt)))
            step(n)
            left -= n
        refresh(model, data)  # the positions and kinetic energy of the new state
        loads.advance(s)
        failure = mujoco_failure(data)
        if failure:
            monitor.failure = failure
            break
        record()
        if progress:
            progress(min(1.0, float(data.time) / duration))
        check = cfg.stop_when_steady and k_rec % 10 == 9
        if monitor.diverged or (check and monitor.steady):
            break
    wall = time.perf_counter() - wall0
    diverged = monitor.diverged
    history = sampler.history(list(layout.vo_bodies))
    prediction = linear_prediction(system, mats, q0, K, cfg.loads)
    if prediction is None:
        warnings.append("K_j leaves free modes: no linear prediction (C_true is unbounded)")
    clear_all = sampler.clear if discs else None
    angles = frame_angles(system, q0)
    info: dict[str, Any] = {
        "wall_time": wall,
        "real_time_factor": float(data.time) / wall if wall > 0 else None,
        "stable_timestep": dt_limit,
        "step_spectral_radius": radius,
        "frequencies": [float(w) for w in md.omega],
        "free_modes": int(md.free.sum()),
        "damping": "modal" if isinstance(cfg.damping, str) else "given",
        "damping_ratio": cfg.damping_ratio if isinstance(cfg.damping, str) else None,
        "controller": cfg.controller,
        "stiffness_recomputed": cfg.recompute_interval,
        "damping_recomputed": damping is not None,
        "profile": cfg.profile[0],
        "constraint_softness": constraint_softness(model, data),
        "settling_time": None if diverged else _settling_time(history),
        "link_clearances": None
        if clear_all is None
        else dict(zip(layout.link_names, (float(c) for c in clear_all.min(axis=0)), strict=True)),
        "joint_displacement": None if diverged else [float(x) for x in history.joints[-1]],
        "frame_angles_t0": angles,
        "q0": [float(x) for x in q0],
    }
    return SimulationResult(
        scenario=sc.name,
        method=method_name,
        object_only=object_only,
        K_j=K,
        B_j=B,
        loads=dict(cfg.loads),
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
        min_clearance=None if clear_all is None or clear_all.size == 0 else float(clear_all.min()),
        history=history,
        info=info,
        warnings=warnings,
    )


def _settling_time(h: History, band: float = 0.02) -> float | None:
    """Last time a controlled point's displacement was outside ±band of its final value."""
    series = [h.array("object")] + [h.vo(v) for v in h.virtual_objects]
    t = h.array("t")
    last = 0.0
    for s in series:
        final = s[-1]
        scale = max(float(np.abs(final).max()), 1e-300)
        outside = np.nonzero(np.abs(s - final).max(axis=1) > band * scale)[0]
        if outside.size:
            last = max(last, float(t[min(outside[-1] + 1, len(t) - 1)]))
    return last
