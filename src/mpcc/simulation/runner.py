"""One simulation pipeline for both task spaces: a :class:`~.world.World` run to the end.

:func:`run` picks K_j (a ``solve`` method, or a given matrix) and B_j (:func:`damping`),
writes them into the servo tendons (:mod:`.impedance`), sets the time step from the closed
chain's highest frequency (:mod:`.dynamics`), applies the loads and steps until the
duration ends or the state is steady, re-solving K_j at its update times
(``recompute_stiffness``) and watching for divergence (:mod:`.monitor`). What depends on
the task space (model, read-out, loads, gravity terms, prediction) comes from the world.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
from threadpoolctl import ThreadpoolController

from mpcc.analysis.prediction import wrench_to_body, wrench_to_world
from mpcc.simulation.config import SimConfig, SimulationError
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
from mpcc.simulation.mjcf import MjLayout
from mpcc.simulation.monitor import FailureWatch
from mpcc.simulation.point_damping import joint_damping_at_points
from mpcc.simulation.result import History, SimulationResult
from mpcc.simulation.state import constraint_softness, default_record_interval, refresh
from mpcc.simulation.world import World
from mpcc.types import Matrix, Vector

Progress = Callable[[float], None]
"""Called with the fraction of the run done (0..1)."""


def damping(cfg: SimConfig, md: Modes, layout: MjLayout, m: int) -> Matrix:
    """B_j ``(m, m)``, N·m·s/rad: the modal damping of ``md``, or the ``damping`` setting
    (b·I, a diagonal, or a symmetric matrix)."""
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


def set_timestep(
    model: mujoco.MjModel, data: mujoco.MjData, cfg: SimConfig, dt: float, world: World
) -> None:
    """Time step dt (s) and the grasp constraints' time constant; state reset to t = 0
    (with the world's applied forces) and forwarded."""
    model.opt.timestep = dt
    model.eq_solref[:, 0] = cfg.constraint_timeconst or 2.0 * dt
    model.eq_solref[:, 1] = 1.0
    mujoco.mj_resetData(model, data)
    world.reset(data)
    mujoco.mj_forward(model, data)


_BLAS: ThreadpoolController | None = None


def one_blas_thread() -> Any:
    """A context limiting BLAS/LAPACK to one thread: at the simulator's sizes (≤ 30×30)
    OpenBLAS's threads only add hand-over cost, and with the other cores busy a threaded
    call stalls for up to ~20 ms (measured: docs/simulation.md). The controller (its scan
    of the loaded libraries costs ~2 ms) is made once per process."""
    global _BLAS
    if _BLAS is None:
        _BLAS = ThreadpoolController()
    return _BLAS.limit(limits=1, user_api="blas")


def insert_after(d: dict[str, Any], key: str, extra: dict[str, Any]) -> dict[str, Any]:
    """``d`` with ``extra``'s items placed right after ``key`` (JSON key order)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        out[k] = v
        if k == key:
            out.update(extra)
    return out


def run(
    world: World,
    method: str,
    object_only: bool,
    K_j: Matrix | None,
    progress: Progress | None,
) -> SimulationResult:
    """Simulate ``world`` under τ = K_j (θ(0) − θ) − B_j θ̇ (+ the world's terms).

    Args:
        world: The scenario set up in its task space.
        method: The ``solve`` method giving K_j (ignored when ``K_j`` is given).
        object_only: Synthesise K_j for the object alone.
        K_j: A given joint stiffness ``(m, m)``, N·m/rad, instead of a method's.
        progress: Called with the fraction done after every recorded sample.

    Raises:
        SimulationError: Bad settings. A diverging run is not an error: the result has
            ``diverged`` set and no displacements.
    """
    cfg, q0, warnings = world.cfg, world.q0, world.warnings
    if world.squeeze:
        warnings.append(f"the declared squeeze ({world.squeeze:g} N) is not simulated")
    if K_j is None:
        K, method_name = world.synthesise(method, object_only)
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
    model, layout = world.build()
    data = mujoco.MjData(model)
    md = modes(model, data, layout, K)
    dt_limit = stable_timestep(md)
    dt = cfg.timestep or dt_limit
    if cfg.timestep and md.omega_max * dt > 2.0:
        warnings.append(
            f"timestep {dt:g} s exceeds the stability limit 2/ω_max = {2 / md.omega_max:.3g} s"
        )
    B_points = joint_damping_at_points(world.sc, q0, object_only)  # the `damping` key
    B = damping(cfg, md, layout, m) if B_points is None else B_points
    tendons = ServoTendons(model, layout, q0)
    if cfg.controller == "tendon":
        tendons.set(K, B)
    else:
        clear_servo_tendons(model)
    world.prepare(model, layout)
    set_timestep(model, data, cfg, dt, world)
    radius = None
    if world.check_step_map:
        radius = step_spectral_radius(model, data)
        while cfg.timestep is None and radius > 1.0 + STEP_RADIUS_TOL and dt > 1e-3 * dt_limit:
            dt *= 0.5  # the automatic step must be stable: halve it until it is
            set_timestep(model, data, cfg, dt, world)
            radius = step_spectral_radius(model, data)
        if radius > 1.0 + STEP_RADIUS_TOL:
            warnings.append(f"the linearised step map is unstable at dt = {dt:g} s ({radius:.6g})")
        set_timestep(model, data, cfg, dt, world)  # the finite differences leave derived data
    w_min = md.omega_min
    auto = float(np.clip(15.0 / w_min, 1.0, 120.0)) if w_min > 0 else 10.0
    duration = cfg.duration or auto + cfg.profile_end
    interval = cfg.record_interval or default_record_interval(duration, w_min)
    n_sub = max(1, round(interval / dt))
    n_rec = max(1, int(np.ceil(duration / (n_sub * dt))))
    window = max(2.0 / w_min if w_min > 0 else 1.0, 5 * n_sub * dt)
    every = cfg.recompute_interval
    rec = world.recorder(
        model, data, layout, K_j=K, window=window, capacity=n_rec + 1, check_energy=every is None
    )
    monitor = rec.monitor
    loads = world.load_driver(data, layout, rec)
    failed = FailureWatch(data)

    K_now, B_now, next_update, updates = K, B, every, 0
    servo = None  # K_j(θ) at the current posture, for recompute_stiffness
    modal = None  # B_j(K_j) at the current posture, with recompute_damping
    if every is not None:
        servo = world.stiffness_servo(method, method_name, object_only)
        if world.recompute_damping and B_points is None:
            modal = ModalDamping(model, data, layout, cfg.damping_ratio)
    tendon, tau_o = cfg.controller == "tendon", world.tau_o

    def step(n: int) -> None:
        if tendon:
            mujoco.mj_step(model, data, nstep=n)
            return
        for _ in range(n):
            theta, dtheta = data.qpos[layout.arm_qpos], data.qvel[layout.arm_dof]
            tau = servo_torque(K_now, B_now, q0, theta, dtheta)
            data.qfrc_applied[layout.arm_dof] = tau if tau_o is None else tau_o + tau
            mujoco.mj_step(model, data)

    rec.record(K_now, loads.work)
    wall0 = time.perf_counter()
    for k_rec in range(n_rec):
        s = cfg.profile_value(float(data.time))
        loads.apply(s)
        left = n_sub
        while left:  # step to the next sample, re-solving K_j at its update times
            n = left
            if next_update is not None:
                assert servo is not None and every is not None
                if data.time >= next_update - 0.5 * dt:
                    K_now = servo.stiffness(data.qpos[layout.arm_qpos])
                    if modal is not None:
                        B_now = modal(K_now)
                        if tendon:
                            tendons.set(K_now, B_now)
                    elif tendon:
                        tendons.set_stiffness(K_now)  # B_j's terms stay those of t = 0
                    next_update += every
                    updates += 1
                n = min(left, max(1, round((next_update - data.time) / dt)))
            step(n)
            left -= n
        refresh(model, data)  # what a sample reads: poses, inertia, kinetic energy
        loads.advance(s)
        failure = failed()
        if failure:
            monitor.failure = failure
            break
        rec.record(K_now, loads.work)
        if progress:
            progress(min(1.0, float(data.time) / duration))
        if monitor.diverged or (cfg.stop_when_steady and k_rec % 10 == 9 and monitor.steady):
            break
    wall = time.perf_counter() - wall0
    diverged = monitor.diverged
    history = rec.history
    prediction = world.prediction(K)
    final = None if diverged else object_frames(world, history.object[-1])
    link_clearances, min_clearance = world.clearances(rec, history)
    modal_b = isinstance(cfg.damping, str) and B_points is None
    common: dict[str, Any] = {
        "wall_time": wall,
        "real_time_factor": float(data.time) / wall if wall > 0 else None,
        "stable_timestep": dt_limit,
        **({} if radius is None else {"step_spectral_radius": radius}),
        "frequencies": [float(w) for w in md.omega],
        "free_modes": int(md.free.sum()),
        "damping": "points" if B_points is not None else "modal" if modal_b else "given",
        "damping_ratio": cfg.damping_ratio if modal_b else None,
        "controller": cfg.controller,
        "stiffness_recomputed": every,
        "damping_recomputed": modal is not None,
        "stiffness_updates": updates,
        "profile": cfg.profile[0],
        "constraint_softness": constraint_softness(model, data),
        "settling_time": None if diverged else settling_time(history),
        "link_clearances": link_clearances,
        "joint_displacement": None if diverged else [float(x) for x in history.joints[-1]],
        "q0": [float(x) for x in q0],
    }
    return world.result_type(
        scenario=world.sc.name,
        method=method_name,
        object_only=object_only,
        K_j=K,
        B_j=B,
        loads=dict(world.loads),
        timestep=dt,
        duration=float(data.time),
        steady=bool(monitor.steady) and not diverged,
        diverged=diverged,
        failure=monitor.failure,
        object_displacement=None if final is None else final[0],
        virtual_object_displacements=None
        if diverged
        else {v: s[-1] for v, s in history.virtual_objects.items()},
        prediction=prediction,
        min_clearance=min_clearance,
        history=history,
        info=world.info(common),
        warnings=warnings,
        object_displacement_world=None if final is None else final[1],
        prediction_object_world=None
        if prediction is None
        else wrench_to_world(prediction.object, world.object_rotation),
    )


def object_frames(world: World, d: Vector) -> tuple[Vector, Vector]:
    """The object's displacement ``d`` (as the world's recorder holds it) in its frame at
    t = 0 and in world axes: [R0ᵀ dp; R0ᵀ dr] and [R0 dp; R0 dr] (planar: the xy block
    of R0 turns the translation, the angle is unchanged), m and rad."""
    R0 = world.object_rotation
    if world.history_object_frame == "world":
        return wrench_to_body(d, R0), np.asarray(d, dtype=float)
    return np.asarray(d, dtype=float), wrench_to_world(d, R0)


def settling_time(h: History, band: float = 0.02) -> float:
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
