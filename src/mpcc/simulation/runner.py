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
from dataclasses import dataclass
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


@dataclass
class _Schedule:
    """How long a run lasts and how often it records (s, steps)."""

    duration: float
    n_sub: int
    n_rec: int
    window: float


def _stiffness(
    world: World, method: str, object_only: bool, K_j: Matrix | None
) -> tuple[Matrix, str]:
    """K_j ``(m, m)`` (a method's at θ(0), or the given one) and the method's name."""
    if K_j is None:
        K, method_name = world.synthesise(method, object_only)
    else:
        K, method_name = np.asarray(K_j, dtype=float), "given"
        if world.cfg.recompute_interval is not None:
            raise SimulationError(
                "needs a method (a given K_j cannot be recomputed)",
                field="simulation.recompute_stiffness",
            )
    m = len(world.q0)
    if K.shape != (m, m):
        raise SimulationError(f"K_j must be {m}×{m}, got shape {K.shape}", field="stiffness")
    return K, method_name


def _nominal_step(world: World, md: Modes) -> tuple[float, float]:
    """The time step dt (set, or the stability limit 2/ω_max) and that limit, s; a set
    step beyond the limit is warned about."""
    cfg = world.cfg
    dt_limit = stable_timestep(md)
    dt = cfg.timestep or dt_limit
    if cfg.timestep and md.omega_max * dt > 2.0:
        world.warnings.append(
            f"timestep {dt:g} s exceeds the stability limit 2/ω_max = {2 / md.omega_max:.3g} s"
        )
    return dt, dt_limit


def _stable_step(
    world: World, model: mujoco.MjModel, data: mujoco.MjData, dt: float, dt_limit: float
) -> tuple[float, float | None]:
    """The time step, halved until the linearised step map is stable where the world
    checks it (an automatic step only), and that map's spectral radius (``None``
    unchecked); the state is reset to t = 0 at the step."""
    cfg = world.cfg
    set_timestep(model, data, cfg, dt, world)
    if not world.check_step_map:
        return dt, None
    radius = step_spectral_radius(model, data)
    while cfg.timestep is None and radius > 1.0 + STEP_RADIUS_TOL and dt > 1e-3 * dt_limit:
        dt *= 0.5
        set_timestep(model, data, cfg, dt, world)
        radius = step_spectral_radius(model, data)
    if radius > 1.0 + STEP_RADIUS_TOL:
        world.warnings.append(
            f"the linearised step map is unstable at dt = {dt:g} s ({radius:.6g})"
        )
    set_timestep(model, data, cfg, dt, world)  # the finite differences leave derived data
    return dt, radius


def _schedule(cfg: SimConfig, md: Modes, dt: float) -> _Schedule:
    """The duration (set, or ~15 periods of the slowest mode plus the profile), the
    record interval in steps, the number of samples and the steadiness window."""
    w_min = md.omega_min
    auto = float(np.clip(15.0 / w_min, 1.0, 120.0)) if w_min > 0 else 10.0
    duration = cfg.duration or auto + cfg.profile_end
    interval = cfg.record_interval or default_record_interval(duration, w_min)
    n_sub = max(1, round(interval / dt))
    n_rec = max(1, int(np.ceil(duration / (n_sub * dt))))
    window = max(2.0 / w_min if w_min > 0 else 1.0, 5 * n_sub * dt)
    return _Schedule(duration, n_sub, n_rec, window)


class _Stepper:
    """Steps MuJoCo under the servo, re-solving K_j (and B_j) at its update times.

    With the tendon controller the servo lives in the model's tendons; otherwise the
    torque τ = K_j (θ(0) − θ) − B_j θ̇ (+ τ_o) is applied before every step.
    """

    def __init__(
        self,
        world: World,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        layout: MjLayout,
        tendons: ServoTendons,
        K: Matrix,
        B: Matrix,
    ) -> None:
        self.model, self.data, self.layout, self.tendons = model, data, layout, tendons
        self.q0, self.tau_o = world.q0, world.tau_o
        self.tendon = world.cfg.controller == "tendon"
        self.K, self.B = K, B
        self.every = world.cfg.recompute_interval
        self.next_update = self.every
        self.updates = 0
        self.servo: Any = None  # K_j(θ) at the current posture, for recompute_stiffness
        self.modal: ModalDamping | None = None  # B_j(K_j), with recompute_damping

    def recompute(
        self, world: World, method: str, method_name: str, object_only: bool, points: bool
    ) -> None:
        """Re-solve K_j at the current posture every ``recompute_interval`` (and B_j with
        ``recompute_damping``, unless the damping is set at the points)."""
        if self.every is None:
            return
        self.servo = world.stiffness_servo(method, method_name, object_only)
        if world.recompute_damping and not points:
            self.modal = ModalDamping(self.model, self.data, self.layout, world.cfg.damping_ratio)

    def step(self, n: int) -> None:
        """``n`` MuJoCo steps under the current K_j, B_j."""
        model, data, layout = self.model, self.data, self.layout
        if self.tendon:
            mujoco.mj_step(model, data, nstep=n)
            return
        for _ in range(n):
            theta, dtheta = data.qpos[layout.arm_qpos], data.qvel[layout.arm_dof]
            tau = servo_torque(self.K, self.B, self.q0, theta, dtheta)
            data.qfrc_applied[layout.arm_dof] = tau if self.tau_o is None else self.tau_o + tau
            mujoco.mj_step(model, data)

    def _update(self) -> None:
        assert self.servo is not None and self.every is not None and self.next_update is not None
        self.K = self.servo.stiffness(self.data.qpos[self.layout.arm_qpos])
        if self.modal is not None:
            self.B = self.modal(self.K)
            if self.tendon:
                self.tendons.set(self.K, self.B)
        elif self.tendon:
            self.tendons.set_stiffness(self.K)  # B_j's terms stay those of t = 0
        self.next_update += self.every
        self.updates += 1

    def advance(self, left: int, dt: float) -> None:
        """``left`` steps, stopping at every update time to re-solve K_j."""
        while left:
            n = left
            if self.next_update is not None:
                if self.data.time >= self.next_update - 0.5 * dt:
                    self._update()
                n = min(left, max(1, round((self.next_update - self.data.time) / dt)))
            self.step(n)
            left -= n


def _loop(
    world: World,
    stepper: _Stepper,
    rec: Any,
    plan: _Schedule,
    dt: float,
    progress: Progress | None,
) -> float:
    """Records, applies the load profile and steps until the end, a failure, divergence
    or (with ``stop_when_steady``) a steady state; the loop's wall time, s."""
    cfg, data, monitor = world.cfg, stepper.data, rec.monitor
    loads = world.load_driver(data, stepper.layout, rec)
    failed = FailureWatch(data)
    rec.record(stepper.K, loads.work)
    wall0 = time.perf_counter()
    for k_rec in range(plan.n_rec):
        s = cfg.profile_value(float(data.time))
        loads.apply(s)
        stepper.advance(plan.n_sub, dt)
        refresh(stepper.model, data)  # what a sample reads: poses, inertia, kinetic energy
        loads.advance(s)
        failure = failed()
        if failure:
            monitor.failure = failure
            break
        rec.record(stepper.K, loads.work)
        if progress:
            progress(min(1.0, float(data.time) / plan.duration))
        if monitor.diverged or (cfg.stop_when_steady and k_rec % 10 == 9 and monitor.steady):
            break
    return time.perf_counter() - wall0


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
    cfg = world.cfg
    if world.squeeze:
        world.warnings.append(f"the declared squeeze ({world.squeeze:g} N) is not simulated")
    K, method_name = _stiffness(world, method, object_only, K_j)
    model, layout = world.build()
    data = mujoco.MjData(model)
    md = modes(model, data, layout, K)
    dt, dt_limit = _nominal_step(world, md)
    B_points = joint_damping_at_points(world.sc, world.q0, object_only)  # the `damping` key
    B = damping(cfg, md, layout, len(world.q0)) if B_points is None else B_points
    tendons = ServoTendons(model, layout, world.q0)
    if cfg.controller == "tendon":
        tendons.set(K, B)
    else:
        clear_servo_tendons(model)
    world.prepare(model, layout)
    dt, radius = _stable_step(world, model, data, dt, dt_limit)
    plan = _schedule(cfg, md, dt)
    rec = world.recorder(
        model,
        data,
        layout,
        K_j=K,
        window=plan.window,
        capacity=plan.n_rec + 1,
        check_energy=cfg.recompute_interval is None,
    )
    stepper = _Stepper(world, model, data, layout, tendons, K, B)
    stepper.recompute(world, method, method_name, object_only, B_points is not None)
    wall = _loop(world, stepper, rec, plan, dt, progress)
    clearances = world.clearances(rec, rec.history)
    info = _info(
        world, stepper, md, wall, (dt_limit, radius), B_points is not None, rec, clearances[0]
    )
    return _result(
        world, rec, (method_name, object_only), (K, B, dt), clearances[1], info, float(data.time)
    )


def _info(
    world: World,
    stepper: _Stepper,
    md: Modes,
    wall: float,
    limits: tuple[float, float | None],
    points: bool,
    rec: Any,
    link_clearances: Any,
) -> dict[str, Any]:
    """The run's ``info``: timing, the stable step (``limits``: 2/ω_max and the step map's
    spectral radius), modes, damping and servo settings, settling."""
    cfg, data = world.cfg, stepper.data
    diverged, history = rec.monitor.diverged, rec.history
    modal_b = isinstance(cfg.damping, str) and not points
    dt_limit, radius = limits
    return {
        "wall_time": wall,
        "real_time_factor": float(data.time) / wall if wall > 0 else None,
        "stable_timestep": dt_limit,
        **({} if radius is None else {"step_spectral_radius": radius}),
        "frequencies": [float(w) for w in md.omega],
        "free_modes": int(md.free.sum()),
        "damping": "points" if points else "modal" if modal_b else "given",
        "damping_ratio": cfg.damping_ratio if modal_b else None,
        "controller": cfg.controller,
        "stiffness_recomputed": stepper.every,
        "damping_recomputed": stepper.modal is not None,
        "stiffness_updates": stepper.updates,
        "profile": cfg.profile[0],
        "constraint_softness": constraint_softness(stepper.model, data),
        "settling_time": None if diverged else settling_time(history),
        "link_clearances": link_clearances,
        "joint_displacement": None if diverged else [float(x) for x in history.joints[-1]],
        "q0": [float(x) for x in world.q0],
    }


def _result(
    world: World,
    rec: Any,
    run_of: tuple[str, bool],
    servo: tuple[Matrix, Matrix, float],
    min_clearance: Any,
    info: dict[str, Any],
    t_end: float,
) -> SimulationResult:
    """The typed result of a finished run (``run_of``: method name and object-only;
    ``servo``: K_j, B_j and the time step); displacements ``None`` when it diverged."""
    (method_name, object_only), (K, B, dt) = run_of, servo
    monitor, history = rec.monitor, rec.history
    diverged = monitor.diverged
    prediction = world.prediction(K)
    final = None if diverged else object_frames(world, history.object[-1])
    return world.result_type(
        scenario=world.sc.name,
        method=method_name,
        object_only=object_only,
        K_j=K,
        B_j=B,
        loads=dict(world.loads),
        timestep=dt,
        duration=t_end,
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
        info=world.info(info),
        warnings=world.warnings,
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
