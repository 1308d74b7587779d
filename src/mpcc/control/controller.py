r"""A real-time multi-point compliance controller: K_j recomputed at every tick.

:class:`Controller` turns the measured joint angles and velocities into joint torques,

.. math:: \tau = K_j(q)\,(q_{ref} - q) - B_j\,\dot q

(the seed's servo, eq. 51, with the sign convention of ``docs/derivations.md`` §1), where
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

Hot path: with the default ``numba`` backend a tick is one compiled call that allocates
nothing where C* is realisable (the least-squares ticks allocate their SVD's work
arrays); :meth:`update` allocates only the returned τ (pass ``out=`` to avoid even that).
Pass contiguous float64 arrays: anything else (lists, other dtypes, strided views) is
converted first, which costs about a microsecond.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, overload

import numpy as np

from mpcc.control import kernels as kn
from mpcc.control.damping import chain_inertia, modal_damping
from mpcc.control.engines import (
    BACKENDS,
    FAST_METHODS,
    FAST_OPTIONS,
    Engine,
    NumbaEngine,
    make_engine,
)
from mpcc.control.planar import PlanarChain
from mpcc.errors import MethodError, ModelError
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
        last_status: The last tick's status (:data:`mpcc.control.kernels.OK`, or
            ``NOT_REALISABLE`` when C* could not be realised).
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
        self.last_status = kn.OK
        self._engine = engine
        self._m = chain.n_joints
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
        damping: Damping = ...,
        damping_ratio: float = ...,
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
        damping: Damping = ...,
        damping_ratio: float = ...,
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
        damping: Damping = ...,
        damping_ratio: float = ...,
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
        damping: Damping = "modal",
        damping_ratio: float = 1.0,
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
                numbers or an m×m matrix (N·m·s/rad).
            damping_ratio: ζ of the ``modal`` damping.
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
        if engine.evaluate(q0) == kn.NOT_REALISABLE:
            warnings.append(
                "C* cannot be realised exactly at the reference posture: K_j is exact's "
                "weighted least squares (closed form) at every tick where it stays so"
            )
        ctl = cls(sc, chain, engine, C_star, ref, zeros, warnings)
        ctl.robot = system.robot
        ctl._modal = _Modal(sc, system, mats, q0, damping_ratio)
        ctl.set_damping(damping)
        ctl.update(q0, np.zeros(m))  # compiles / loads the kernel; K_j at q0
        if ctl._numba:
            kn.tick.disable_compile()  # other argument types are converted, not compiled
        ctl.lsq_ticks = 0
        return ctl

    # -- the hot path ----------------------------------------------------------------------
    def update(self, q: Vector, dq: Vector, out: Vector | None = None) -> Vector:
        """One control tick: K_j at ``q`` and τ = K_j(q)(q_ref − q) − B_j dq.

        Args:
            q: Measured joint angles ``(m,)``, rad, in the scenario's joint order.
            dq: Measured joint velocities ``(m,)``, rad/s.
            out: Where to write τ (a contiguous float64 array ``(m,)``); default: a new
                array.

        Returns:
            τ ``(m,)``, N·m (``out`` when given).

        Raises:
            MethodError: q, dq or out has not m entries.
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
            status = self._engine.evaluate(q)
            np.subtract(self._engine.K @ (self._q_ref - q), self._B @ dq, out=tau)
        self.last_status = status
        if status:
            self._status(status)
        return tau

    def _status(self, status: int) -> None:
        if status == kn.BAD_SIZE:
            raise MethodError(f"q, dq and out must have {self._m} entries", field="q")
        if status == kn.NOT_REALISABLE:
            self.lsq_ticks += 1

    # -- queries -----------------------------------------------------------------------------
    def stiffness(self, q: Vector) -> Matrix:
        """K_j ``(m, m)`` N·m/rad recomputed at ``q`` (a copy; also becomes the current K_j).

        When C* cannot be realised at ``q``, K_j is exact's least squares, counted in
        :attr:`lsq_ticks`.
        """
        status = self._engine.evaluate(_vector(q, self._m, "q"))
        self.last_status = status
        if status:
            self._status(status)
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
        (exact), ``rank`` (of the point map, or of β for paper) and
        ``zero_stiffness_eigenvalues`` (paper), NaN where not applicable."""
        f = self._engine.facts
        return {
            "posture_stiffness": float(f[kn.O_KP]),
            "internal_stiffness": float(f[kn.O_KI]),
            "rank": float(f[kn.O_RANK]),
            "zero_stiffness_eigenvalues": float(f[kn.O_ZERO]),
        }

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
