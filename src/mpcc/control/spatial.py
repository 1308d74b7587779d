r"""The multi-point compliance servo of a spatial (URDF) scenario, gravity compensated.

:class:`SpatialController` is the spatial :class:`~mpcc.control.Controller`: it turns the
measured joint angles and velocities into joint torques

.. math:: \tau = K_j(q)\,(q_{ref} - q) - B_j\,\dot q + g(q) + \tau_o ,

* :math:`K_j(q)` ``(m, m)`` N·m/rad: the method's stiffness **recomputed at the current
  posture**: on the library's path one Pinocchio pass
  (:class:`~mpcc.control.spatial_chain.SpatialChain`: the tips' placements and the
  chain's matrices, equal to the last bit to :meth:`DualArmSystem.matrices`), the
  object's pose estimated from the tips (below) and the method's stiffness on them
  (:class:`~mpcc.control.spatial_synthesis.TickSynthesis`: ``exact`` in closed form,
  within 5e-13 of max |K_j| of the library's; any other method its own ``synthesize``),
  so K_j(q) equals ``solve`` on the scenario at that posture; the compiled tick computes
  the same (below);
* :math:`g(q)` ``(m,)`` N·m: the arms' generalized gravity at the current q (Pinocchio's,
  :func:`mpcc.models.gravity.arm_gravity`; the compiled tick's own equals it);
* :math:`\tau_o` ``(m,)`` N·m: the constant feed-forward carrying the object's weight,
  computed at q_ref (:func:`mpcc.models.gravity.gravity_compensation`), so that q_ref
  with the object at rest is an equilibrium of the chain under gravity.

**Object pose from the tips.** With a rigid grasp (the first in arm order) the object
follows that tip exactly: :math:`X_o(q) = T_{tip}(q)\,T_{tip}(q_0)^{-1}X_o(q_0)`. With no
rigid grasp it is the least-squares rigid motion D (Kabsch) that best carries the tips'
frames from q_0 to q, :math:`X_o(q) = D\,X_o(q_0)`: D fits, per tip, its origin and the
three points at distance a along its axes (a = half the distance between the contact
points, so that turning and shifting weigh alike). Two contact points alone would leave
the turn about the line joining them undetermined; the tips' axes fix it, averaged
over the two tips.

**Two paths, one answer.** :meth:`SpatialController.update` with ``exact`` or ``paper``
runs the compiled tick (:class:`~mpcc.control.spatial_tick.CompiledTick`: kinematics,
g(q), the pose, the matrices, K_j, τ and the fail-safe checks of
:mod:`mpcc.control.safety` in one numba call; Python decodes its status only when it is
not OK); :meth:`~SpatialController.stiffness`, :meth:`~SpatialController.gravity_torque`
and :meth:`~SpatialController.object_pose_at` are the library's (the reference;
tests/test_spatial_tick.py holds the two equal), and so is ``update`` for other methods.
``exact`` realises C* in closed form where the point map has full row rank and takes its
weighted least squares elsewhere. The constant terms (τ_o, B_j, the tips' reference
frames, the chain's constant blocks) are built once (docs/controller.md).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from mpcc.control import kernels as kn
from mpcc.control.controller import (
    Damping,
    ServoSettings,
    _damping_matrix,
    _measured,
    _vector,
)
from mpcc.control.damping import chain_inertia, initial_damping, modal_damping
from mpcc.control.safety import Guard, SafetyStatus, first_bad, hold_torque
from mpcc.control.spatial_chain import SpatialChain
from mpcc.control.spatial_kernels import spatial_tick
from mpcc.control.spatial_pack import PoseFit
from mpcc.control.spatial_slots import FEEDFORWARD_CUT, HELD
from mpcc.control.spatial_synthesis import TickSynthesis
from mpcc.control.spatial_tick import CompiledTick
from mpcc.errors import MethodError, ModelError
from mpcc.methods import Synthesis, get_method
from mpcc.models.gravity import GravityCompensation, arm_gravity, gravity_compensation
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.spatial import SpatialScenario
from mpcc.solve import (
    declared_load,
    desired_compliance,
    joint_names,
    prepare,
    priority_weights,
    scenario_method_options,
)
from mpcc.types import Matrix, Vector


class SpatialController(ServoSettings):
    """The gravity-compensated servo of one spatial scenario; build it with
    :meth:`from_scenario`.

    Attributes:
        method: The stiffness method's name.
        points: Block names of C*: the virtual objects, then ``"object"``.
        joints: Joint names (the URDF's), in joint order.
        warnings: What the method said at the closed posture.
        lsq_ticks: Ticks of :meth:`update` at which ``exact`` could not realise C* (K_j
            is then its weighted least squares, in closed form).
        robot: The scenario's Pinocchio robot (:class:`mpcc.Robot`).
        scenario: The scenario.
        chain: The chain's matrices and tips in one Pinocchio pass per tick
            (:class:`~mpcc.control.spatial_chain.SpatialChain`).
    """

    def __init__(
        self, scenario: SpatialScenario, system: DualArmSystem, q0: Vector, method: str, solver: Any
    ) -> None:
        self.scenario, self.system, self.robot = scenario, system, system.robot
        self.method = method
        self.points = list(system.points)
        self.joints = joint_names(scenario)
        self.warnings: list[str] = []
        self._solver = solver
        self.chain = SpatialChain(system)
        self._synth = TickSynthesis(solver, self.chain.G_o, system)
        self._m = self.robot.n_joints
        self._q0 = np.array(q0, dtype=float)
        self._weights = priority_weights(scenario, self.points)
        self._C = desired_compliance(scenario, self.points)
        self._load = declared_load(scenario)
        self._gdata = self.robot.model.createData()
        self._pose0 = system.object_pose.copy()
        self.chain.update(self._q0)
        tips = self.chain.tips
        rigid = [k for k, g in enumerate(system.grasps) if g.contact.kind.holds_orientation]
        self._rigid = rigid[0] if rigid else None
        self._tip_to_object = tips[rigid[0]].inverse() * self._pose0 if rigid else None
        spread = float(np.linalg.norm(tips[0].translation - tips[1].translation))
        self._arm_len = max(0.5 * spread, 1e-3)
        self._ref_points = self._tip_points(tips)
        self._q_ref = self._q0.copy()
        self._K = np.zeros((self._m, self._m))
        self._B = np.zeros((self._m, self._m))
        self._comp: GravityCompensation | None = None
        self._ratio = 1.0
        self.synthesis: Synthesis | None = None
        self._tick: CompiledTick | None = None
        self._from_tick = False  # the last K_j is the compiled tick's (else the library's)
        self.lsq_ticks = 0

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def from_scenario(
        cls,
        scenario: SpatialScenario | str | Path,
        method: str = "exact",
        *,
        object_only: bool = False,
        q_ref: Vector | None = None,
        damping: Damping | None = None,
        damping_ratio: float | None = None,
        compiled: bool = True,
        **options: Any,
    ) -> SpatialController:
        """A controller for a spatial scenario (a :class:`SpatialScenario`, file or name).

        Args:
            method: Any registered method (``exact``, default; ``paper`` ...).
            object_only: Control the object only (drop the virtual objects).
            q_ref: The servo's set point ``(m,)`` rad; default: the closed posture.
            damping: ``"modal"`` (every closed-chain mode at q_0 damped with ratio
                ``damping_ratio`` for K_j(q_0), then fixed), a number, m numbers or an
                m×m matrix (N·m·s/rad); default for a scenario with the top-level
                ``damping`` key: the B_j synthesised for it at q_0 (giving ``damping``
                or ``damping_ratio`` too is an error).
            damping_ratio: ζ of the ``modal`` damping (default 1).
            compiled: :meth:`update` through the compiled tick where it applies
                (:mod:`mpcc.control.spatial_tick`); False: the library's path, the
                reference, at every tick.
            **options: The method's options (as for :func:`mpcc.solve`); the scenario's
                ``stiffness`` section gives the defaults.

        Raises:
            ModelError: Not a spatial scenario (``kind``).
            MethodError: Unknown method or option, bad q_ref or damping.
            MpccError: Any error of the scenario or its chain (as :func:`mpcc.solve`).
        """
        sc = load_any_scenario(scenario) if isinstance(scenario, str | Path) else scenario
        if not isinstance(sc, SpatialScenario):
            raise ModelError(
                "SpatialController needs a spatial scenario; use mpcc.Controller", field="kind"
            )
        options = {**scenario_method_options(sc, method), **options}
        try:
            solver = get_method(method, **options)
        except TypeError as exc:
            raise MethodError(f"bad option for {method!r}: {exc}", field="options") from None
        system, closure, mats = prepare(sc, object_only)
        ctl = cls(sc, system, closure.q, method, solver)
        ctl._ratio = 1.0 if damping_ratio is None else float(damping_ratio)
        damping = initial_damping(
            sc, system, mats, closure.q, ctl._C, ctl._weights, damping, damping_ratio
        )
        # each synthesis at q_0 once: the modal damping's (or a plain one), then set_reference's
        ctl.set_damping(damping)
        if not isinstance(damping, str):
            ctl.stiffness(closure.q)
        assert ctl.synthesis is not None
        ctl.warnings = list(ctl.synthesis.warnings)
        ctl.set_reference(closure.q if q_ref is None else q_ref)
        if q_ref is not None:  # K_j(q_0), as after the default set point
            ctl.stiffness(closure.q)
        if compiled:
            ctl._compile()
        if ctl.synthesis.details.get("realisable") is False and ctl._tick is None:
            ctl.warnings.append(
                "not real-time: every tick where C* cannot be realised runs the library's "
                "least squares (no compiled tick)"
            )
        return ctl

    # -- the servo -------------------------------------------------------------------------
    def update(self, q: Vector, dq: Vector, out: Vector | None = None) -> Vector:
        r"""One tick: K_j at ``q`` and τ = K_j(q)(q_ref − q) − B_j dq + g(q) + τ_o.

        Args:
            q: Measured joint angles ``(m,)``, rad, in the scenario's joint order.
            dq: Measured joint velocities ``(m,)``, rad/s.
            out: Where to write τ ``(m,)``; default: a new array.

        Returns:
            τ ``(m,)``, N·m (``out`` when given), clipped to the effort limits joint by
            joint; the hold torque g(q̃) + τ_o − B_j dq̃ for a non-finite measurement in
            hold mode (:mod:`mpcc.control.safety`).

        Raises:
            MeasurementError: q, dq or out has not m entries; q or dq has a NaN or an
                infinity (unless ``set_safety(on_bad_measurement="hold")``).
        """
        tick = self._tick
        if tick is None:
            return self._library_update(q, dq, out)
        if type(q) is not np.ndarray or type(dq) is not np.ndarray:
            q, dq = _vector(q, self._m, "q"), _vector(dq, self._m, "dq")
        tau = self._out_buffer(out)
        ip, fp = tick.pack.ip, tick.pack.fp
        try:
            status = spatial_tick(ip, fp, q, dq, tau)
        except TypeError:  # not float64 arrays (the kernel compiles no other types)
            q, dq = _vector(q, self._m, "q"), _vector(dq, self._m, "dq")
            status = spatial_tick(ip, fp, q, dq, tau)
        if status & _DECODE:
            tau = self._decode(status, q, dq, tau)
        else:  # OK, or clipped (the kernel counted it)
            self._raw = status
            self._K, self._from_tick = tick.K, True
        if self._tank is not None:
            self._tank_tick(q, dq, tau)
        return tau if out is None or tau is out else _write(tau, out)

    def _tank_tick(self, q: Vector, dq: Vector, tau: Vector) -> None:
        """The energy account of a compiled tick (a held one skipped); τ with the tank's
        stiffness when on, clipped to the effort limits here (the tick's own clip is off;
        the feed-forward g(q) + τ_o is the tick's, τ − K_s e + B_j dq)."""
        tank = self._tank
        assert tank is not None
        if self._raw & HELD or self._raw & kn.CODE == kn.BAD_INPUT:
            tank.skip()
            return
        ff = tau - self._servo_matrix() @ (self._q_ref - q) + self._B @ dq
        self._tank_step(q, tau)
        g = self._safety()
        if (np.abs(tau) > g.limits).any():
            tau[:] = g.limit(tau, ff)
            self._raw |= kn.SATURATED
        else:
            g.saturated_last[:] = False
        tank.delivered(tau - ff)

    def _out_buffer(self, out: Vector | None) -> Vector:
        """The array the compiled tick writes τ into: ``out`` when it can (float64,
        contiguous, writeable), else a new one."""
        if out is None:
            return np.empty(self._m)
        if type(out) is np.ndarray and out.dtype == np.float64:
            flags = out.flags
            if flags.c_contiguous and flags.writeable:
                return out
        if np.shape(out) != (self._m,):
            raise MethodError(f"must have {self._m} entries", field="out")
        return np.empty(self._m)

    def _decode(self, status: int, q: Vector, dq: Vector, tau: Vector) -> Vector:
        """A compiled tick whose status is not OK: the errors, the hold torque, the counts."""
        code = status & kn.CODE
        if code == kn.Status.BAD_SIZE:  # the checks of the library's path, in its order
            _vector(q, self._m, "q"), _vector(dq, self._m, "dq")
            raise MethodError(f"must have {self._m} entries", field="out")
        if code == kn.Status.BAD_INPUT:
            return self._hold(q, dq, tau)
        assert self._tick is not None
        pk, g = self._tick.pack, self._safety()
        self._K, self._from_tick = self._tick.K, True
        self.lsq_ticks += code == kn.Status.NOT_REALISABLE
        if status & HELD:  # a stiffness divided by ~0 (or τ overflowing): no stiffness
            ff = self.gravity_torque(q)
            tau[:] = hold_torque(self._B, dq, ff)
            g.record_rank(float(pk.out[kn.O_RANK]), True)
            self._raw = kn.Status.NOT_REALISABLE | HELD
            if (np.abs(tau) > g.limits).any():
                tau[:] = g.limit(tau, ff)
                self._raw |= kn.SATURATED
            return tau
        self._raw = status  # a clipped tick: the kernel counted it, status reads its mask
        if status & kn.JUMPED:
            g.record_jump(float(pk.out[kn.O_JUMP]))
        if status & kn.RANK_DROP:
            g.record_rank(float(pk.out[kn.O_RANK]), True)
        return tau

    def _library_update(self, q: Vector, dq: Vector, out: Vector | None) -> Vector:
        """:meth:`update` on the library's path: the checks and the finish in Python."""
        q, dq = _vector(q, self._m, "q"), _vector(dq, self._m, "dq")
        if out is not None and np.shape(out) != (self._m,):
            raise MethodError(f"must have {self._m} entries", field="out")
        if not math.isfinite(float(q @ q + dq @ dq)) and first_bad(q, dq) is not None:
            return _write(self._hold(q, dq, None), out)
        tau = self._servo(q, dq)
        return self._finish(q, dq, tau, out)

    # -- safety (mpcc.control.safety) ------------------------------------------------------
    _raw: int = kn.OK  # the last tick's status: its code and flags
    _K_last: Matrix | None = None
    _q_last: Vector | None = None
    _Kf: Matrix | None = None

    def _use_safety(self, guard: Guard) -> None:
        alpha = guard.filter_gain
        self._Kf = None if alpha == 1.0 else self._K.copy()
        if self._tick is not None:
            pk = self._tick.pack
            pk.set_effort_limits(self._kernel_limits(guard))
            pk.set_watch(guard.jump_threshold, guard.reference_rank)
            pk.scal[kn.S_ALPHA] = alpha
            if self._Kf is not None:  # the compiled tick's K_f, from the current K_j
                pk.K_filtered[:] = self._Kf
                self._Kf = pk.K_filtered

    def reset_status(self) -> None:
        """Zero the safety counters (holding, saturation, jumps, rank drops)."""
        super().reset_status()
        self._raw &= ~kn.SATURATED  # the last tick's mask is zeroed with the counters
        if self._tick is not None:
            self._tick.pack.out[kn.O_JUMP] = 0.0
            self._tick.pack.saturation_counts[:] = 0.0

    @property
    def saturated(self) -> np.ndarray:
        """``(m,)`` int: per joint, the ticks at which τ was clipped at its effort limit
        (since construction or :meth:`reset_status`; the last tick's mask is
        ``status.saturated_last``)."""
        return self._report(self._safety()).saturated

    @property
    def K_servo(self) -> Matrix:
        """The K_j the last τ used ``(m, m)``, N·m/rad: :attr:`K_j`, its filtered value
        when the filter is on, the tank's K_a when the tank is on (a copy)."""
        if self._tank is not None and self._tank.gating:
            return self._tank.K.copy()
        return self._servo_matrix().copy()

    def _servo_matrix(self) -> Matrix:
        return self._K if self._Kf is None else self._Kf

    def _use_tank(self) -> None:
        if self._tick is not None:
            self._tick.pack.set_effort_limits(self._kernel_limits(self._safety()))

    def _hold(self, q: Vector, dq: Vector, out: Vector | None) -> Vector:
        """A non-finite measurement: raise, or the hold torque (g at q̃ from the last finite q)."""
        g = self._safety()
        if self._tick is not None:
            ql = self._tick.pack.q_last
            last = self._q_ref if math.isnan(ql[0]) else ql
        else:
            last = self._q_ref if self._q_last is None else self._q_last
        tau = g.bad_measurement(q, dq, self._B, self.gravity_torque, last)
        if self._tank is not None:  # outside the energy account
            self._tank.skip()
        self._raw = kn.Status.BAD_INPUT | (kn.SATURATED if g.saturated_last.any() else 0)
        return _write(tau, out)

    def _finish(self, q: Vector, dq: Vector, tau: Vector, out: Vector | None) -> Vector:
        """The library path's finish after a tick's τ: the jump and rank reports, a
        non-finite τ replaced by the hold torque, the effort limits."""
        g = self._safety()
        g.holding = False
        details = {} if self.synthesis is None else self.synthesis.details
        code = kn.Status.NOT_REALISABLE if details.get("realisable") is False else kn.Status.OK
        rank = float(details.get("rank_PN", details.get("beta_rank", np.nan)))
        ff = None
        if math.isfinite(float(tau @ tau)):
            g.record_jump(self._jump(self._K))
            g.record_rank(rank)
            if self._Kf is not None:  # the first-order filter: τ with K_f for K_j
                dK = g.filter_gain * (self._K - self._Kf)
                tau = tau + (self._Kf + dK - self._K) @ (self._q_ref - q)
                self._Kf += dK
            if self._tank is not None:  # the energy account; the tank's K_a in τ when on
                self._tank_step(q, tau)
        else:  # a stiffness divided by ~0 (or τ overflowing): no stiffness this tick
            ff = self.gravity_torque(q)
            tau, code = hold_torque(self._B, dq, ff), kn.Status.NOT_REALISABLE
            g.record_rank(rank, True)
            if self._tank is not None:
                self._tank.skip()
        if self._q_last is None:
            self._q_last = q.copy()
        else:
            self._q_last[:] = q
        self._raw = code
        if (np.abs(tau) > g.limits).any():
            tau = g.limit(tau, self.gravity_torque(q) if ff is None else ff)
        else:
            g.saturated_last[:] = False
        if self._tank is not None and ff is None:  # what the servo delivered, for the account
            self._tank.delivered(tau - self.gravity_torque(q))
        return _write(tau, out)

    def _jump(self, K: Matrix) -> float:
        """K_j's change from the last tick's, relative (Frobenius); keeps a copy of K."""
        last = self._K_last
        if last is None:
            self._K_last = np.array(K, dtype=float)
            return 0.0
        d = K - last
        n2 = float(np.vdot(last, last))
        np.copyto(last, K)
        return math.sqrt(float(np.vdot(d, d)) / n2) if n2 > 0 else 0.0

    def _reference_rank(self) -> float:
        # _compile asks for it after from_scenario's last synthesis, at the closed posture;
        # on the library's path the first update does, after its own synthesis
        return self.facts()["rank"]

    def _report(self, guard: Guard) -> SafetyStatus:
        holding = self._raw & kn.CODE == kn.Status.BAD_INPUT
        if self._tick is None:
            return guard.status(holding, True)
        pk, raw = self._tick.pack, self._raw
        saturated = bool(raw & kn.SATURATED)
        if saturated and not (holding or raw & HELD or self._tank is not None):  # the tick mask
            guard.saturated_last = pk.saturated != 0
        out = pk.out  # the last jump and rank are the compiled tick's
        report = guard.status(holding, saturated, float(out[kn.O_JUMP]), float(out[kn.O_RANK]))
        counts = pk.saturation_counts  # the kernel's counts, added to the Python paths'
        return report._replace(
            saturated=report.saturated + counts[:-1].astype(np.int64),
            feedforward_cuts=report.feedforward_cuts + int(counts[-1]),
        )

    @property
    def last_status(self) -> kn.Status:
        """The last tick's status code (:class:`~mpcc.control.kernel_slots.Status`: OK,
        NOT_REALISABLE when C* was not realisable there (least squares) or the stiffness
        not finite, BAD_INPUT when it held)."""
        return kn.Status(self._raw & kn.CODE)

    @property
    def backend(self) -> str:
        """``numba`` where :meth:`update` runs the compiled tick, else ``reference`` (the
        library's methods on Pinocchio)."""
        return "reference" if self._tick is None else "numba"

    def facts(self) -> dict[str, float]:
        """What the last tick decided: ``posture_stiffness``, ``internal_stiffness``
        (exact), ``rank`` (of the point map for exact, of β for paper),
        ``zero_stiffness_eigenvalues`` (paper) and ``realisable`` (1.0 or 0.0, exact),
        NaN where not applicable."""
        nan = float("nan")
        if self._from_tick and self._tick is not None:
            return self._tick.facts()
        d = {} if self.synthesis is None else self.synthesis.details

        def num(key: str) -> float:
            v = d.get(key, nan)
            return float(v) if v is not None else nan

        rank = num("rank_PN") if "rank_PN" in d else num("beta_rank")
        return {
            "posture_stiffness": num("posture_stiffness"),
            "internal_stiffness": num("internal_stiffness"),
            "rank": rank,
            "zero_stiffness_eigenvalues": num("zero_joint_stiffness_eigenvalues"),
            "realisable": num("realisable"),
        }

    def _servo(self, q: Vector, dq: Vector) -> Vector:
        """τ at checked ``q``, ``dq`` on the library's path."""
        K = self.stiffness(q)
        self.lsq_ticks += (
            self.synthesis is not None and self.synthesis.details.get("realisable") is False
        )
        return K @ (self._q_ref - q) - self._B @ dq + self.gravity_torque(q)

    def _compile(self) -> None:
        """Build the compiled tick (None where it does not apply) for the current settings."""
        rigid = -1 if self._rigid is None else self._rigid
        t2o = self._tip_to_object if self._tip_to_object is not None else pin.SE3.Identity()
        fit = PoseFit(rigid, t2o, self._ref_points, self._pose0, self._arm_len)
        self._tick = CompiledTick.build(
            self._solver, self.chain, self.robot, fit, self._C, self._weights, self._B, self._q_ref
        )
        if self._tick is not None:
            pk = self._tick.pack
            pk.set_tau_object(self.tau_object)
            self._tick.torque(self._q_ref, np.zeros(self._m))  # load the compiled code now
            spatial_tick.disable_compile()  # other argument types are converted, not compiled
            pk.clear_history()
            self._use_safety(self._safety())  # the effort limits, the watch, the filter

    def stiffness(self, q: Vector) -> Matrix:
        """K_j ``(m, m)`` N·m/rad at ``q`` (rad); it also becomes the current K_j.

        Raises:
            MeasurementError: ``q`` has not m entries, or a NaN or an infinity.
        """
        self._matrices(_measured(q, self._m, self.joints))
        return self._K.copy()

    def gravity_torque(self, q: Vector) -> Vector:
        """g(q) + τ_o ``(m,)``, N·m: the arms' generalized gravity at ``q`` plus the
        feed-forward carrying the object."""
        q = _vector(q, self._m, "q")
        return arm_gravity(self.robot, q, self._gdata) + self.tau_object

    @property
    def object_pose(self) -> pin.SE3:
        """The object's world placement estimated at the last tick (a copy)."""
        if self._from_tick and self._tick is not None:  # the compiled tick's estimate
            p = self._tick.pack.pose
            return pin.SE3(p[:9].reshape(3, 3).copy(), p[9:].copy())
        return pin.SE3(self.system.object_pose)

    def object_pose_at(self, q: Vector) -> pin.SE3:
        """The object's world placement estimated from the tips at ``q`` (rad; module
        docstring), without a tick."""
        self.chain.update(_vector(q, self._m, "q"))
        return self._pose_from_tips(self.chain.tips)

    def _pose_from_tips(self, tips: list[pin.SE3]) -> pin.SE3:
        if self._tip_to_object is not None and self._rigid is not None:
            return tips[self._rigid] * self._tip_to_object
        P0, P1 = self._ref_points, self._tip_points(tips)
        c0, c1 = P0.mean(axis=0), P1.mean(axis=0)
        U, _, Vt = np.linalg.svd((P0 - c0).T @ (P1 - c1))
        S = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
        R = Vt.T @ S @ U.T
        return pin.SE3(R, c1 - R @ c0) * self._pose0

    def _tip_points(self, tips: list[pin.SE3]) -> Matrix:
        a = self._arm_len
        return np.vstack([[T.translation, *(T.translation + a * T.rotation.T)] for T in tips])

    def _matrices(self, q: Vector) -> ChainMatrices:
        q = _vector(q, self._m, "q")
        chain = self.chain
        chain.update(q)
        pose = self._pose_from_tips(chain.tips)
        self.system.object_pose = pose
        mats = chain.matrices(pose)
        self.synthesis = self._synth.synthesize(mats, self._C, self._weights, q, self._load)
        self._K = np.asarray(self.synthesis.K_j, dtype=float)
        self._from_tick = False
        return mats

    # -- state -----------------------------------------------------------------------------
    @property
    def K_j(self) -> Matrix:
        """The joint stiffness of the last tick ``(m, m)``, N·m/rad (a copy)."""
        return self._K.copy()

    @property
    def tau_object(self) -> Vector:
        """τ_o ``(m,)``, N·m, the feed-forward computed at q_ref (zeros without gravity)."""
        return np.zeros(self._m) if self._comp is None else self._comp.tau_object.copy()

    @property
    def compensation(self) -> GravityCompensation | None:
        """The gravity terms at q_ref (τ_o, the contact forces λ_o, the object's weight)."""
        return self._comp

    # -- settings --------------------------------------------------------------------------
    _block = 6  # C*'s blocks are 6×6 (set_compliance: ServoSettings')

    def set_reference(self, q_ref: Vector) -> None:
        """Change the set point q_ref ``(m,)``, rad; τ_o is recomputed there (the object's
        pose estimated from the tips at q_ref; K_j becomes K_j(q_ref) until the next tick)."""
        ref = _vector(q_ref, self._m, "q_ref").copy()
        mats = self._matrices(ref)
        self._q_ref = ref
        self._comp = gravity_compensation(self.system, mats, ref, self.scenario.object.mass)
        if self._tick is not None:
            self._tick.pack.set_reference(ref)
            self._tick.pack.set_tau_object(self.tau_object)

    def set_damping(self, B_j: Damping) -> None:
        """Change B_j: a number, m numbers or an m×m matrix (N·m·s/rad), or ``"modal"``
        (recomputed at the closed posture q_0 for the current C*; K_j becomes K_j(q_0)
        until the next tick)."""
        if isinstance(B_j, str):
            if B_j != "modal":
                raise MethodError(f"must be 'modal' or numbers, got {B_j!r}", field="damping")
            mats = self._matrices(self._q0)
            M_z = chain_inertia(self.scenario, self.system, self._q0)
            self._B = modal_damping(M_z, mats, self._K, self._ratio)
        else:
            self._B = _damping_matrix(B_j, self._m)
        if self._tick is not None:
            self._tick.pack.set_damping(self._B)

    def _use_compliance(self, C: Matrix) -> None:
        if self._tick is not None:
            self._tick.pack.set_compliance(C)


_DECODE = ~(kn.SATURATED | FEEDFORWARD_CUT)
"""The status bits :meth:`SpatialController.update` decodes in Python (a clipped tick is
counted by the kernel)."""


def _write(tau: Vector, out: Vector | None) -> Vector:
    if out is None:
        return tau
    out[:] = tau
    return out


__all__ = ["SpatialController"]
