r"""A real-time multi-point compliance controller: K_j recomputed at every tick.

:class:`Controller` turns the measured joint angles and velocities into joint torques,

.. math:: \tau = K_j(q)\,(q_{ref} - q) - B_j\,\dot q

(the paper's servo, eq. 51, with the sign convention of ``docs/derivations.md`` §1), where
:math:`K_j(q)` is the chosen method's stiffness **recomputed at the current posture**:
forward kinematics of both arms, the object's pose from the tips through the grasps
(:mod:`mpcc.control.planar`: a best fit of the grasp points for point contacts, a rigid
grasp's tip otherwise), the grasp and virtual-object Jacobians, then K_j.

Choices, all settable:

* **q_ref**, the servo's set point: the scenario's closed posture (the joint angles
  ``mpcc solve`` reports), or any posture (:meth:`Controller.set_reference`).
* **B_j**, the joint damping: by default the ``modal`` damping of the simulator (every mode
  of the closed chain critically damped at q_ref for K_j(q_ref), see
  :mod:`mpcc.control.damping`), fixed afterwards; or a number b (b·I), m numbers (a
  diagonal) or an m×m matrix, N·m·s/rad (:meth:`Controller.set_damping`).
* **C***, the desired compliance: the scenario's, changeable between ticks
  (:meth:`Controller.set_compliance`: a full matrix or blocks by name).

The ``exact`` method's defaults are the library's (posture and internal stiffness = the
geometric mean of the task stiffness eigenvalues at the current posture; the scenario's
``stiffness`` section applies). When C* cannot be realised at some posture (the point map
loses full row rank), every backend answers as the library does, with exact's weighted
least squares in closed form (:mod:`mpcc.control.kernel_lsq`), and counts the tick
(:attr:`Controller.lsq_ticks`).

Safety (:mod:`mpcc.control.safety`, shared with the spatial servo): a NaN or an infinity
in q or dq raises :class:`~mpcc.errors.MeasurementError` naming the joint, or returns the
hold torque −B_j dq (``set_safety(on_bad_measurement="hold")``); τ is clipped to the
effort limits (``links[i].effort_limit``, else the robot model's) and the clipped joints
counted (:attr:`Controller.saturated`); K_j's relative jumps and rank drops are reported
(:attr:`Controller.status`). The compiled tick does these checks inside its kernel.

Passivity (:mod:`mpcc.control.tank`, shared with the spatial servo): ``set_tank("on")``
applies each stiffness change while an energy tank, filled by the damping's dissipation,
holds the energy ½ eᵀΔK e it injects (else the change's passive part);
``set_tank("account")`` only sums it (:attr:`Controller.energy`).

Hot path: with the default ``numba`` backend a tick is one compiled call that allocates
nothing where C* is realisable (the least-squares ticks allocate their SVD's work
arrays); :meth:`update` allocates only the returned τ (pass ``out=`` to avoid even that).
Pass contiguous float64 arrays: anything else (lists, other dtypes, strided views) is
converted first, which costs about a microsecond.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, overload

import numpy as np

from mpcc.control import kernels as kn
from mpcc.control.damping import chain_inertia, initial_damping, modal_damping
from mpcc.control.engines import (
    BACKENDS,
    FAST_METHODS,
    FAST_OPTIONS,
    Engine,
    NumbaEngine,
    make_engine,
)
from mpcc.control.planar import PlanarChain
from mpcc.control.safety import (
    Guard,
    SafetyStatus,
    first_bad,
    measurement_error,
    model_effort_limits,
    relative_jump,
    saturate,
)
from mpcc.control.tank import MAX_ENERGY, EnergyReport, EnergyTank, make_tank
from mpcc.errors import MeasurementError, MethodError, ModelError
from mpcc.models.closure import Closure
from mpcc.models.robot import Robot
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.schema import Scenario, block_matrix
from mpcc.scenario.spatial import SpatialScenario
from mpcc.solve import (
    declared_load,
    desired_compliance,
    prepare,
    priority_weights,
    scenario_method_options,
)
from mpcc.types import Matrix, Vector

if TYPE_CHECKING:
    from mpcc.control.spatial import SpatialController
    from mpcc.methods import Synthesis
    from mpcc.models.gravity import GravityCompensation

Damping = str | float | Vector | Matrix


class ServoSettings:
    """The settings both servos (:class:`Controller`, :class:`SpatialController`) keep:
    m, C*, q_ref and B_j, read as copies."""

    _m: int
    _C: Matrix
    _q_ref: Vector
    _B: Matrix
    points: list[str]
    _block: int
    """Size l of one point's block of C*: 3 planar, 6 spatial."""

    def set_compliance(
        self,
        C_star: Matrix | None = None,
        *,
        object: Any = None,
        virtual_objects: dict[str, Any] | None = None,
    ) -> None:
        """Change C* (takes effect at the next tick).

        Args:
            C_star: The full ``(nl, nl)`` matrix (blocks in :attr:`points` order).
            object: The object's block: l numbers (diagonal) or an l×l matrix.
            virtual_objects: Name → block, for the virtual objects to change.

        Raises:
            MethodError: Not symmetric positive definite, a wrong shape or an unknown name.
        """
        C = new_compliance(self._C, self.points, self._block, C_star, object, virtual_objects)
        self._use_compliance(C)
        self._C = C

    def _use_compliance(self, C: Matrix) -> None:
        """Hand a new, checked C* to whatever the ticks read it from (nothing by default:
        the tick reads :attr:`_C`)."""

    # -- safety (mpcc.control.safety) -------------------------------------------------------
    joints: list[str]
    _guard: Guard | None = None

    def _safety(self) -> Guard:
        g = self._guard
        if g is None:
            robot = getattr(self, "robot", None)
            model = None if robot is None else robot.model
            limits = model_effort_limits([] if model is None else model.effortLimit, self._m)
            g = self._guard = Guard(list(self.joints), limits)
            g.reference_rank = self._reference_rank()
        return g

    def _reference_rank(self) -> float:
        """The rank at the reference posture, when the safety state is first made."""
        return float("nan")

    def set_safety(
        self,
        *,
        on_bad_measurement: str | None = None,
        effort_limits: Vector | float | None = None,
        jump_threshold: float | None = None,
        filter_time_constant: float | None = None,
        tick_period: float | None = None,
    ) -> None:
        """Change the safety settings given (:mod:`mpcc.control.safety`).

        Args:
            on_bad_measurement: ``"raise"`` (default: :class:`~mpcc.errors.MeasurementError`
                for a NaN or infinite q or dq) or ``"hold"`` (the hold torque, damping and
                gravity compensation, flagged in :attr:`status`).
            effort_limits: One or m numbers, N·m, ``inf`` for none (default: the robot
                model's ``effortLimit``); τ is clipped to them joint by joint.
            jump_threshold: The relative K_j change per tick counted as a jump (default
                0.25).
            filter_time_constant: T, s, of a first-order filter on the K_j that τ uses
                (default 0: none); its gain per tick is 1 − exp(−tick_period / T).
            tick_period: The ticks' period Δt, s (default 0.001).

        Raises:
            MethodError: An unknown mode, limits not positive, a negative threshold.
        """
        g = self._safety()
        g.configure(
            on_bad_measurement, effort_limits, jump_threshold, filter_time_constant, tick_period
        )
        self._use_safety(g)

    def _use_safety(self, guard: Guard) -> None:
        """Hand new safety settings to the ticks (nothing by default)."""

    @property
    def status(self) -> SafetyStatus:
        """The safety report: holding, per-joint saturation counts, K_j jumps, rank drops
        (:class:`~mpcc.control.safety.SafetyStatus`)."""
        return self._report(self._safety())

    def _report(self, guard: Guard) -> SafetyStatus:
        return guard.status(guard.holding, True)

    @property
    def holding(self) -> bool:
        """The last tick returned the hold torque (a non-finite measurement, hold mode)."""
        return self.status.holding

    @property
    def saturated(self) -> np.ndarray:
        """``(m,)`` int: per joint, the ticks at which τ was clipped at its effort limit
        (since construction or :meth:`reset_status`; the last tick's mask is
        ``status.saturated_last``)."""
        return self._safety().saturated.copy()

    @property
    def effort_limits(self) -> Vector:
        """The effort limits ``(m,)``, N·m (``inf``: none; a copy)."""
        return self._safety().limits.copy()

    def reset_status(self) -> None:
        """Zero the safety counters (holding, saturation, jumps, rank drops)."""
        self._safety().reset()

    # -- the energy account and tank (mpcc.control.tank) ------------------------------------
    _tank: EnergyTank | None = None

    def set_tank(
        self,
        mode: str = "on",
        *,
        initial_energy: float | None = None,
        max_energy: float = MAX_ENERGY,
        dissipation_fraction: float = 1.0,
    ) -> None:
        r"""Start the energy account anew (:mod:`mpcc.control.tank`), from the stiffness τ
        uses now (no period is needed: the fill is measured from the motion between
        ticks).

        Args:
            mode: ``"on"`` (the tank gates every stiffness change: a change is applied
                while the tank holds the energy it injects, else its largest passive
                part), ``"account"`` (τ unchanged; the injected and dissipated energy
                summed) or ``"off"`` (the default of a new controller: nothing computed).
            initial_energy: T(0), J; default ``max_energy``.
            max_energy: T_max, J (``inf``: no bound).
            dissipation_fraction: The fraction of the damping's dissipation fed to the
                tank (its sampled form, ≈ :math:`\dot q^TB_j\dot q\,\Delta t` per tick),
                in [0, 1].

        Raises:
            MethodError: An unknown mode or a setting out of its range.
        """
        self._tank = make_tank(
            self._servo_matrix(), mode, initial_energy, max_energy, dissipation_fraction
        )
        self._use_tank()

    def _use_tank(self) -> None:
        """Hand the tank's state to the ticks (the effort limits they clip to)."""

    def _tank_gates(self) -> bool:
        return self._tank is not None and self._tank.gating

    @property
    def tank_energy(self) -> float:
        """The tank's level T, J (NaN unless ``set_tank("on")``)."""
        tank = self._tank
        return tank.level if tank is not None and tank.gating else math.nan

    @property
    def energy(self) -> EnergyReport:
        """The energy account: injected by stiffness changes, dissipated, the spring's and
        the tank's energy, J (:class:`~mpcc.control.tank.EnergyReport`; zeros when off)."""
        if self._tank is None:
            return EnergyReport("off", math.nan, 0.0, 0.0, 0.0, 0, 0)
        return self._tank.report()

    def _servo_matrix(self) -> Matrix:
        """The stiffness the tick's τ used before the tank (K_j or its filtered value;
        the tick's own array)."""
        raise NotImplementedError

    def _tank_step(self, q: Vector, tau: Vector) -> None:
        """A finite tick's account, before the effort limits; with the tank on, τ ``(m,)``
        rewritten in place with the tank's stiffness K_a for the servo's K_s:
        τ += (K_a − K_s)(q_ref − q)."""
        tank = self._tank
        assert tank is not None
        K_s = self._servo_matrix()
        e = self._q_ref - q
        K_a = tank.step(K_s, q, e)
        if tank.gating:
            tau += (K_a - K_s) @ e

    def _kernel_limits(self, guard: Guard) -> Vector:
        """The limits the ticks clip to: none while the energy account runs (τ is clipped
        after it, which records what was delivered), else the guard's."""
        return np.full(self._m, math.inf) if self._tank is not None else guard.limits

    @property
    def n_joints(self) -> int:
        return self._m

    @property
    def C_star(self) -> Matrix:
        """The desired compliance ``(nl, nl)`` (a copy)."""
        return self._C.copy()

    @property
    def q_ref(self) -> Vector:
        return self._q_ref.copy()

    @property
    def B_j(self) -> Matrix:
        return self._B.copy()


class Controller(ServoSettings):
    """The multi-point compliance servo of one scenario; build it with :meth:`from_scenario`.

    Attributes:
        method: The stiffness method (``exact``, ``paper``, or any registered one with the
            ``reference`` backend).
        backend: ``numba``, ``lapack``, ``numpy`` or ``reference`` (:mod:`.engines`).
        points: Block names of C*: the virtual objects, then ``"object"``.
        joints: Joint names, ``arm.qi``, in joint order.
        lsq_ticks: Ticks at which C* could not be realised (``exact``: K_j is then its
            weighted least squares, in closed form).
        last_status: The last tick's status (:class:`~mpcc.control.kernel_slots.Status`:
            OK, or NOT_REALISABLE when C* could not be realised).
        warnings: What the user should know (e.g. a fallback to the reference backend).
        robot: The scenario's Pinocchio robot (:class:`mpcc.Robot`; its ``model`` holds
            both arms in the controller's joint order).
    """

    def __init__(
        self,
        scenario: Scenario,
        chain: PlanarChain,
        engine: Engine,
        C_star: Matrix,
        q_ref: Vector,
        B_j: Matrix,
        warnings: list[str],
    ) -> None:
        self.scenario = scenario
        self.chain = chain
        self.method = engine.method
        self.backend = engine.name
        self.points = list(chain.points)
        self.joints = list(chain.joints)
        self.lsq_ticks = 0
        self.warnings = warnings
        self._raw: int = kn.OK
        self._engine = engine
        self._m = m = chain.n_joints
        self._C = np.array(C_star, dtype=float)
        self._q_ref = np.array(q_ref, dtype=float)
        self._B = np.array(B_j, dtype=float)
        self._numba = isinstance(engine, NumbaEngine)
        if isinstance(engine, NumbaEngine):
            pk = engine.pack
            self._ip, self._fp = pk.ip, pk.fp
        self._tick = kn.tick
        self._modal: _Modal | None = None
        self.robot: Robot | None = None
        self._system: DualArmSystem | None = None
        self._Kf: Matrix | None = None
        self._mask = engine.pack.saturated if isinstance(engine, NumbaEngine) else np.zeros(m)

    # -- construction ----------------------------------------------------------------------
    @overload
    @classmethod
    def from_scenario(
        cls,
        scenario: Scenario,
        method: str = ...,
        *,
        backend: str = ...,
        object_only: bool = ...,
        q_ref: Vector | None = ...,
        damping: Damping | None = ...,
        damping_ratio: float | None = ...,
        prepared: tuple[DualArmSystem, Closure, ChainMatrices] | None = ...,
        **options: Any,
    ) -> Controller: ...

    @overload
    @classmethod
    def from_scenario(
        cls,
        scenario: SpatialScenario,
        method: str = ...,
        *,
        backend: str = ...,
        object_only: bool = ...,
        q_ref: Vector | None = ...,
        damping: Damping | None = ...,
        damping_ratio: float | None = ...,
        **options: Any,
    ) -> SpatialController: ...

    @overload
    @classmethod
    def from_scenario(
        cls,
        scenario: str | Path,
        method: str = ...,
        *,
        backend: str = ...,
        object_only: bool = ...,
        q_ref: Vector | None = ...,
        damping: Damping | None = ...,
        damping_ratio: float | None = ...,
        **options: Any,
    ) -> Controller | SpatialController: ...

    @classmethod
    def from_scenario(
        cls,
        scenario: Scenario | SpatialScenario | str | Path,
        method: str = "exact",
        *,
        backend: str = "auto",
        object_only: bool = False,
        q_ref: Vector | None = None,
        damping: Damping | None = None,
        damping_ratio: float | None = None,
        prepared: tuple[DualArmSystem, Closure, ChainMatrices] | None = None,
        **options: Any,
    ) -> Controller | SpatialController:
        """A controller for a scenario (a :class:`Scenario`, a file or a built-in name).

        A spatial scenario gets a :class:`~mpcc.control.spatial.SpatialController` (the
        gravity-compensated servo; ``backend`` must then be ``auto``, its compiled tick
        for ``exact`` and ``paper``, or ``reference``, the library's path at every tick).

        Args:
            method: ``exact`` (default) or ``paper`` run on the fast backends; any
                registered method runs on ``backend="reference"``.
            backend: ``auto`` (``numba`` when the method and options have a fast path,
                else ``reference``), or one of :data:`mpcc.control.engines.BACKENDS`.
            object_only: Control the object only (drop the virtual objects).
            q_ref: The servo's set point ``(m,)`` rad; default: the scenario's closed
                posture.
            damping: ``"modal"`` (default, see the module docstring), a number, m
                numbers or an m×m matrix (N·m·s/rad); default for a scenario with the
                top-level ``damping`` key: the B_j synthesised for it at the closed
                posture (giving ``damping`` or ``damping_ratio`` too is an error).
            damping_ratio: ζ of the ``modal`` damping (default 1).
            prepared: A planar scenario already prepared: :func:`mpcc.prepare`'s result
                for this scenario and ``object_only`` (skips closing the chain again, as
                the simulator does; not checked against the scenario).
            **options: The method's options (as for :func:`mpcc.solve`); the scenario's
                ``stiffness`` section gives the defaults.

        Raises:
            MethodError: Unknown method, backend or option; C* not positive definite; a
                fast backend asked for where C* cannot be realised exactly at q_ref.
            MpccError: Any error of the scenario or its chain (as :func:`mpcc.solve`).
        """
        sc = load_any_scenario(scenario) if isinstance(scenario, str | Path) else scenario
        if isinstance(sc, SpatialScenario):
            from mpcc.control.spatial import SpatialController

            if backend not in ("auto", "reference"):
                raise MethodError(
                    f"spatial scenarios have no {backend!r} backend (use 'auto')", field="backend"
                )
            return SpatialController.from_scenario(
                sc,
                method,
                object_only=object_only,
                q_ref=q_ref,
                damping=damping,
                damping_ratio=damping_ratio,
                compiled=backend == "auto",
                **options,
            )
        if not isinstance(sc, Scenario) or sc.kind != "planar":
            kind = getattr(sc, "kind", type(sc).__name__)
            raise ModelError(f"no controller for scenarios of kind {kind!r}", field="kind")
        options = {**scenario_method_options(sc, method), **options}
        system, closure, mats = prepare(sc, object_only) if prepared is None else prepared
        q0 = closure.q
        chain = PlanarChain.from_system(sc, system, q0)
        C_star = desired_compliance(sc, chain.points)
        weights = priority_weights(sc, chain.points)
        m = chain.n_joints
        ref = q0.copy() if q_ref is None else _vector(q_ref, m, "q_ref")
        warnings: list[str] = []
        chosen = backend
        if backend == "auto":
            fast = method in FAST_METHODS and set(options) <= FAST_OPTIONS[method]
            chosen = "numba" if fast else "reference"
        zeros = np.zeros((m, m))
        load = declared_load(sc)
        engine = make_engine(
            chosen, chain, system, method, C_star, weights, zeros, ref, options, load
        )
        if engine.evaluate(q0) == kn.Status.NOT_REALISABLE:
            warnings.append(
                "C* cannot be realised exactly at the reference posture: K_j is exact's "
                "weighted least squares (closed form) at every tick where it stays so"
            )
        ctl = cls(sc, chain, engine, C_star, ref, zeros, warnings)
        ctl.robot, ctl._system = system.robot, system
        ratio = 1.0 if damping_ratio is None else damping_ratio
        ctl._modal = _Modal(sc, system, mats, q0, ratio)
        ctl.set_damping(
            initial_damping(sc, system, mats, q0, C_star, weights, damping, damping_ratio)
        )
        ctl.set_safety(effort_limits=_planar_limits(sc, ctl.effort_limits))
        ctl.update(q0, np.zeros(m))  # compiles / loads the kernel; K_j at q0
        if ctl._numba:
            kn.tick.disable_compile()  # other argument types are converted, not compiled
        ctl._safety().reference_rank = float(engine.facts[kn.O_RANK])
        ctl._use_safety(ctl._safety())
        ctl.lsq_ticks = 0
        ctl.reset_status()
        return ctl

    # -- the hot path ----------------------------------------------------------------------
    def update(self, q: Vector, dq: Vector, out: Vector | None = None) -> Vector:
        """One control tick: K_j at ``q`` and τ = K_j(q)(q_ref − q) − B_j dq, clipped to the
        effort limits (:mod:`mpcc.control.safety`).

        Args:
            q: Measured joint angles ``(m,)``, rad, in the scenario's joint order.
            dq: Measured joint velocities ``(m,)``, rad/s.
            out: Where to write τ (a contiguous float64 array ``(m,)``); default: a new
                array.

        Returns:
            τ ``(m,)``, N·m (``out`` when given); the hold torque −B_j dq (dq's
            non-finite entries 0) for a non-finite measurement in hold mode.

        Raises:
            MeasurementError: q, dq or out has not m entries; q or dq has a NaN or an
                infinity (unless ``set_safety(on_bad_measurement="hold")``).
        """
        tau = np.empty(self._m) if out is None else out
        if self._numba:
            if type(q) is not np.ndarray or type(dq) is not np.ndarray:
                # lists and the like: convert first (numba would spend ~80 µs typing a
                # list before refusing it)
                q, dq = _vector(q, self._m, "q"), _vector(dq, self._m, "dq")
            try:
                status = self._tick(self._ip, self._fp, q, dq, tau)
            except TypeError:  # not float64 arrays (the kernel compiles no other types)
                q, dq = _vector(q, self._m, "q"), _vector(dq, self._m, "dq")
                ok = isinstance(tau, np.ndarray) and tau.dtype == np.float64
                if not (ok and tau.flags.c_contiguous):
                    raise MethodError("must be a contiguous float64 array", field="out") from None
                status = self._tick(self._ip, self._fp, q, dq, tau)
        else:
            q, dq = _vector(q, self._m, "q"), _vector(dq, self._m, "dq")
            status = self._python_tick(q, dq, tau)
        self._raw = status
        if status:
            self._status(status, q, dq, tau)
        if self._tank is not None:
            self._tank_tick(status, q, tau)
        return tau

    def _tank_tick(self, status: int, q: Vector, tau: Vector) -> None:
        """The energy account of a tick (a held one skipped); τ with the tank's stiffness
        when on, clipped to the effort limits here (the tick's own clip is off)."""
        tank = self._tank
        assert tank is not None
        if status & kn.CODE == kn.BAD_INPUT:
            tank.skip()
            return
        self._tank_step(q, tau)
        g = self._safety()
        sat = saturate(tau, g.limits)
        if sat.mask.any():
            tau[:] = sat.tau
            g.record_saturation(sat.mask)
            self._raw |= kn.SATURATED
        tank.delivered(tau)

    def _python_tick(self, q: Vector, dq: Vector, tau: Vector) -> int:
        """The tick of the NumPy and reference backends, with the compiled tick's checks."""
        if not (np.isfinite(q).all() and np.isfinite(dq).all()):
            return kn.Status.BAD_INPUT
        eng, g = self._engine, self._safety()
        K_old = np.array(eng.K)
        status = eng.evaluate(q)
        if not np.isfinite(eng.K).all():  # a stiffness divided by ~0: keep the last K_j
            eng.K, status = K_old, kn.Status.NOT_REALISABLE
        jump = relative_jump(K_old, eng.K)
        eng.facts[kn.O_JUMP] = jump
        if jump > g.jump_threshold:
            status |= kn.JUMPED
        if status == kn.Status.NOT_REALISABLE or eng.facts[kn.O_RANK] < g.reference_rank:
            status |= kn.RANK_DROP
        K = eng.K
        if self._Kf is not None:  # the first-order filter on K_j
            self._Kf += g.filter_gain * (K - self._Kf)
            K = self._Kf
        sat = saturate(K @ (self._q_ref - q) - self._B @ dq, self._kernel_limits(g))
        tau[:] = sat.tau
        if sat.mask.any():
            self._mask[:] = sat.mask
            status |= kn.SATURATED
        return status

    def _status(self, status: int, q: Vector, dq: Vector, tau: Vector) -> None:
        code = status & kn.CODE
        if code == kn.Status.BAD_SIZE:
            raise MeasurementError(f"q, dq and out must have {self._m} entries", field="q")
        g = self._safety()
        if code == kn.Status.BAD_INPUT:
            tau[:] = g.bad_measurement(q, dq, self._B, None, self._q_ref)
            if g.saturated_last.any():
                self._raw = status | kn.SATURATED
            return
        if code == kn.Status.NOT_REALISABLE:
            self.lsq_ticks += 1
        if status & kn.SATURATED:
            g.record_saturation(self._mask)
        if status & kn.JUMPED:
            g.record_jump(float(self._engine.facts[kn.O_JUMP]))
        if status & kn.RANK_DROP:
            g.record_rank(float(self._engine.facts[kn.O_RANK]), True)

    @property
    def last_status(self) -> kn.Status:
        """The last tick's status code (:class:`~mpcc.control.kernel_slots.Status`: OK,
        NOT_REALISABLE where C* could not be realised (K_j is exact's least squares),
        BAD_INPUT when it held)."""
        return kn.Status(self._raw & kn.CODE)

    def _report(self, guard: Guard) -> SafetyStatus:
        raw, f = self._raw, self._engine.facts
        holding = raw & kn.CODE == kn.Status.BAD_INPUT
        jump = 0.0 if holding else float(f[kn.O_JUMP])
        rank = float(f[kn.O_RANK])
        return guard.status(bool(holding), bool(raw & kn.SATURATED), jump, rank)

    def _use_safety(self, guard: Guard) -> None:
        alpha = guard.filter_gain
        self._Kf = None if alpha == 1.0 else np.array(self._engine.K)
        if isinstance(self._engine, NumbaEngine):
            self._engine.pack.set_effort_limits(self._kernel_limits(guard))
            self._engine.pack.set_watch(guard.jump_threshold, guard.reference_rank)
            self._engine.pack.set_filter(alpha)

    @property
    def K_servo(self) -> Matrix:
        """The K_j the last τ used ``(m, m)``, N·m/rad: :attr:`K_j`, its filtered value
        when the filter is on, the tank's K_a when the tank is on (a copy)."""
        if self._tank is not None and self._tank.gating:
            return self._tank.K.copy()
        return np.array(self._servo_matrix())

    def _servo_matrix(self) -> Matrix:
        if self._Kf is None:
            return self._engine.K
        if isinstance(self._engine, NumbaEngine):
            return self._engine.pack.K_filtered
        return self._Kf

    def _use_tank(self) -> None:
        if isinstance(self._engine, NumbaEngine):
            self._engine.pack.set_effort_limits(self._kernel_limits(self._safety()))

    # -- queries -----------------------------------------------------------------------------
    def stiffness(self, q: Vector) -> Matrix:
        """K_j ``(m, m)`` N·m/rad recomputed at ``q`` (a copy; also becomes the current K_j).

        When C* cannot be realised at ``q``, K_j is exact's least squares, counted in
        :attr:`lsq_ticks`.

        Raises:
            MeasurementError: ``q`` has not m entries, or a NaN or an infinity.
        """
        q = _measured(q, self._m, self.joints)
        status = self._engine.evaluate(q)
        self._raw = status
        if status == kn.Status.NOT_REALISABLE:
            self.lsq_ticks += 1
        return np.array(self._engine.K)

    @property
    def K_j(self) -> Matrix:
        """The joint stiffness of the last tick ``(m, m)``, N·m/rad (a copy)."""
        return np.array(self._engine.K)

    @property
    def object_pose(self) -> Vector:
        """The object pose ``[x, y, angle]`` estimated at the last tick (a copy)."""
        return np.array(self._engine.pose)

    def facts(self) -> dict[str, float]:
        """What the last tick decided: ``posture_stiffness``, ``internal_stiffness``
        (exact), ``rank`` (of the point map, or of β for paper),
        ``zero_stiffness_eigenvalues`` (paper) and ``realisable`` (1.0 or 0.0, exact),
        NaN where not applicable."""
        f = self._engine.facts
        refused = self.last_status == kn.Status.NOT_REALISABLE
        realisable = (0.0 if refused else 1.0) if self.method == "exact" else np.nan
        syn = self._engine.synthesis  # the reference backend: the library's own answer
        if syn is not None and "realisable" in syn.details:
            realisable = float(bool(syn.details["realisable"]))
        return {
            "posture_stiffness": float(f[kn.O_KP]),
            "internal_stiffness": float(f[kn.O_KI]),
            "rank": np.nan if refused else float(f[kn.O_RANK]),
            "zero_stiffness_eigenvalues": float(f[kn.O_ZERO]),
            "realisable": float(realisable),
        }

    def object_pose_at(self, q: Vector) -> Vector:
        """The object pose ``[x, y, angle]`` (m, m, rad) estimated from the tips at ``q``
        (rad; :meth:`PlanarChain.object_pose`), without a tick."""
        return self.chain.object_pose(_vector(q, self._m, "q"))

    def gravity_torque(self, q: Vector) -> Vector:
        """g(q) + τ_o ``(m,)``, N·m: zeros (planar scenarios lie in a horizontal plane)."""
        _vector(q, self._m, "q")
        return np.zeros(self._m)

    @property
    def tau_object(self) -> Vector:
        """τ_o ``(m,)``, N·m: zeros (no gravity in the plane)."""
        return np.zeros(self._m)

    @property
    def compensation(self) -> GravityCompensation | None:
        """The gravity terms at q_ref: None (no gravity in the plane)."""
        return None

    @property
    def synthesis(self) -> Synthesis | None:
        """The library's answer at the last tick (``reference`` backend; None otherwise)."""
        return self._engine.synthesis

    @property
    def system(self) -> DualArmSystem | None:
        """The scenario's dual-arm system (:class:`~mpcc.models.system.DualArmSystem`)."""
        return self._system

    # -- settings ----------------------------------------------------------------------------
    _block = 3

    def _use_compliance(self, C: Matrix) -> None:
        self._engine.set_compliance(C)  # the compiled tick keeps its own factors of C*

    def set_reference(self, q_ref: Vector) -> None:
        """Change the set point q_ref ``(m,)``, rad."""
        self._q_ref = _vector(q_ref, self._m, "q_ref").copy()
        if isinstance(self._engine, NumbaEngine):
            self._engine.pack.set_reference(self._q_ref)

    def set_damping(self, B_j: Damping) -> None:
        """Change B_j: a number, m numbers or an m×m matrix (N·m·s/rad), or ``"modal"``
        (recomputed at the scenario's closed posture for the current C*)."""
        if isinstance(B_j, str):
            if B_j != "modal" or self._modal is None:
                raise MethodError(f"must be 'modal' or numbers, got {B_j!r}", field="damping")
            md = self._modal
            K0 = self.stiffness(md.q0)
            B = modal_damping(chain_inertia(md.scenario, md.system, md.q0), md.mats, K0, md.ratio)
        else:
            B = _damping_matrix(B_j, self._m)
        self._B = B
        if isinstance(self._engine, NumbaEngine):
            self._engine.pack.set_damping(B)


def new_compliance(
    C_old: Matrix,
    points: list[str],
    l: int,
    C_star: Matrix | None,
    object: Any,
    virtual_objects: dict[str, Any] | None,
) -> Matrix:
    """C* after a ``set_compliance`` call: ``C_star`` (or a copy of ``C_old``) with the named
    blocks (l numbers or an l×l matrix, ``points`` order) replaced, checked.

    Raises:
        MethodError: An unknown name, a block of the wrong shape, or a result that is not
            finite, symmetric positive definite of the right size.
    """
    C = C_old.copy() if C_star is None else np.array(C_star, dtype=float)
    blocks = dict(virtual_objects or {})
    if object is not None:
        blocks["object"] = object
    for name, block in blocks.items():
        if name not in points:
            raise MethodError(
                f"no point named {name!r}; points are {', '.join(points)}", field="compliance"
            )
        b = block_matrix(block, l)
        if b.shape != (l, l):
            raise MethodError(
                f"the {name!r} block must be {l} numbers or a {l}×{l} matrix, got shape "
                f"{np.shape(block)}",
                field="compliance",
            )
        i = points.index(name)
        s = slice(l * i, l * (i + 1))
        C[s, :], C[:, s] = 0.0, 0.0
        C[s, s] = b
    check_compliance(C, l * len(points))
    return C


def check_compliance(C: Matrix, n: int) -> None:
    """Raise :class:`MethodError` unless C is a finite symmetric positive-definite n×n."""
    if C.shape != (n, n):
        raise MethodError(f"must be {n}×{n}, got shape {C.shape}", field="compliance")
    if not np.all(np.isfinite(C)) or not np.allclose(C, C.T, rtol=1e-12, atol=0.0):
        raise MethodError("must be finite and symmetric", field="compliance")
    if np.linalg.eigvalsh(0.5 * (C + C.T)).min() <= 0:
        raise MethodError(
            "must be positive definite: a zero compliance asks for infinite stiffness",
            field="compliance",
        )


def _vector(v: Any, m: int, name: str) -> Vector:
    a = np.ascontiguousarray(v, dtype=np.float64)
    if not a.flags.writeable:  # numba types read-only arrays apart
        a = a.copy()
    if a.shape != (m,):
        raise MethodError(f"must have {m} entries, got shape {a.shape}", field=name)
    return a


def _planar_limits(sc: Scenario, model_limits: Vector) -> Vector:
    """Per joint: the scenario's ``links[i].effort_limit`` where given, else the model's."""
    given = [link.effort_limit for arm in sc.arms for link in arm.links]
    return np.array([m if g is None else g for g, m in zip(given, model_limits, strict=True)])


def _measured(q: Any, m: int, joints: list[str]) -> Vector:
    """q as for :func:`_vector`, refused (MeasurementError) when not finite."""
    a = _vector(q, m, "q")
    bad = None if np.isfinite(a).all() else first_bad(a, a)
    if bad is not None:
        raise measurement_error(bad, joints)
    return a


def _damping_matrix(damping: Any, m: int) -> Matrix:
    b = np.asarray(damping, dtype=float)
    if b.ndim == 0:
        B = float(b) * np.eye(m)
    elif b.shape == (m,):
        B = np.diag(b)
    elif b.shape == (m, m):
        B = 0.5 * (b + b.T)
    else:
        raise MethodError(
            f"must be a number, {m} numbers or an {m}×{m} matrix, got shape {b.shape}",
            field="damping",
        )
    if not np.all(np.isfinite(B)):
        raise MethodError("must be finite", field="damping")
    return B


@dataclass(frozen=True)
class _Modal:
    """What the ``modal`` damping needs: the chain at its closed posture."""

    scenario: Scenario
    system: DualArmSystem
    mats: ChainMatrices
    q0: Vector
    ratio: float


__all__ = ["BACKENDS", "Controller", "check_compliance"]
