"""How a :class:`mpcc.Controller` computes K_j(q): the backends, one interface.

=============  =========================================================================
backend        what runs at every tick
=============  =========================================================================
``numba``      one compiled call (:mod:`mpcc.control.kernels`): closed-form planar
               kinematics, the SVD-free ``exact`` / ``paper`` stiffness and τ
``lapack``     closed-form kinematics in NumPy, the SVD-free algebra through
               ``scipy.linalg.lapack`` directly (:mod:`mpcc.control.algebra`)
``numpy``      the same with ``np.linalg`` / ``scipy.linalg``
``reference``  the library itself: Pinocchio kinematics,
               :meth:`DualArmSystem.matrices`, the registered method's ``synthesize``
               (any method, any option; SVDs and pseudo-inverses at every step)
=============  =========================================================================

All backends take the object pose from the joint angles the same way
(:meth:`PlanarChain.object_pose`), so they compute the same K_j at the same q.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mpcc.analysis.statics_base import PlanarLoad
from mpcc.control import kernels as kn
from mpcc.control.algebra import (
    NotRealisableError,
    exact_stiffness,
    internal_basis,
    paper_stiffness,
)
from mpcc.control.kernel_lsq import lsq_exact_stiffness
from mpcc.control.pack import PackedChain
from mpcc.control.planar import PlanarChain
from mpcc.errors import MethodError
from mpcc.linalg import RANK_RTOL
from mpcc.methods import Method, Problem, Synthesis, get_method
from mpcc.methods.exact import residual_scaling
from mpcc.models.system import DualArmSystem
from mpcc.models.task_space import planar_placement
from mpcc.types import Matrix, Vector

BACKENDS = ("numba", "lapack", "numpy", "reference")
FAST_METHODS = {"exact": kn.Method.EXACT, "paper": kn.Method.PAPER}
"""Methods with an SVD-free fast path, and their kernel codes."""
FAST_OPTIONS = {"exact": {"posture_stiffness", "internal_stiffness", "rtol"}, "paper": {"rtol"}}
"""The method options the fast backends implement."""


class Engine:
    """K_j at a posture. Subclasses fill :attr:`K` (the last good K_j) and :attr:`pose`.

    Attributes:
        K: Joint stiffness of the last successful evaluation ``(m, m)``, N·m/rad.
        pose: Object pose ``[x, y, angle]`` estimated at the last evaluation.
        facts: k_p, k_int (exact; NaN otherwise), rank, zero-stiffness eigenvalue count.
    """

    name = "engine"

    def __init__(self, chain: PlanarChain, method: str) -> None:
        self.chain = chain
        self.method = method
        m = chain.n_joints
        self.K = np.zeros((m, m))
        self.pose = np.zeros(3)
        self.facts = np.full(kn.N_OUT, np.nan)
        self.synthesis: Synthesis | None = None
        """The library's answer at the last evaluation (``reference`` only)."""

    def evaluate(self, q: Vector) -> int:
        """Recompute K_j (into :attr:`K`) at ``q`` ``(m,)``; returns a kernel status."""
        raise NotImplementedError

    def set_compliance(self, C_star: Matrix) -> None:
        raise NotImplementedError


class NumbaEngine(Engine):
    """The compiled backend; also owns the damping and the reference posture (τ is
    computed in the kernel)."""

    name = "numba"

    def __init__(self, chain: PlanarChain, method: str, pack: PackedChain) -> None:
        super().__init__(chain, method)
        self.pack = pack
        self.code = FAST_METHODS[method]
        pack.set_method(self.code)
        self.K = pack.K
        self.pose = pack.pose
        self.facts = pack.out
        self._zeros = np.zeros(chain.n_joints)
        self._tau = np.zeros(chain.n_joints)

    def evaluate(self, q: Vector) -> int:
        # the tick kernel (one compiled entry point to load), τ into a scratch buffer; its
        # status code only (the flags are the servo's)
        # (the K_j filter, a servo's, is not advanced)
        pk = self.pack
        alpha = pk.scal[kn.S_ALPHA]
        pk.scal[kn.S_ALPHA] = 1.0
        try:
            return int(kn.tick(pk.ip, pk.fp, q, self._zeros, self._tau)) & kn.CODE
        finally:
            pk.scal[kn.S_ALPHA] = alpha

    def set_compliance(self, C_star: Matrix) -> None:
        self.pack.set_compliance(C_star)


class AlgebraEngine(Engine):
    """NumPy kinematics with the SVD-free algebra (``numpy`` or ``lapack`` flavour)."""

    def __init__(
        self,
        chain: PlanarChain,
        method: str,
        flavor: str,
        C_star: Matrix,
        weights: tuple[float, ...],
        posture: float | None,
        internal: float | None,
        rtol: float,
    ) -> None:
        super().__init__(chain, method)
        self.name = flavor
        self.flavor = flavor
        self.w = chain.transmission_weights(weights)
        self.weights = weights
        self.posture, self.internal, self.rtol = posture, internal, rtol
        self.set_compliance(C_star)

    def set_compliance(self, C_star: Matrix) -> None:
        self.C = np.asarray(C_star, dtype=float)
        self.C_inv = np.linalg.inv(self.C)
        self.logdet = float(np.linalg.slogdet(self.C)[1])

    def evaluate(self, q: Vector) -> int:
        ch = self.chain
        self.pose = ch.object_pose(q)
        beta_o, J_vo, J_v = ch.matrices(q, self.pose)
        if self.method == "exact":
            try:
                K, kp, ki = exact_stiffness(
                    ch.point_map(beta_o, J_vo),
                    beta_o,
                    ch.V_int,
                    self.C_inv,
                    self.logdet,
                    self.posture,
                    self.internal,
                    self.rtol,
                    self.flavor,  # type: ignore[arg-type]
                )
            except NotRealisableError:
                return self._least_squares(ch.point_map(beta_o, J_vo), beta_o)
            self.K = K
            self.facts[:4] = (kp, ki, ch.n_points, 0)
        else:
            K, s, zero = paper_stiffness(
                ch.beta(beta_o, J_v),
                ch.G,
                self.C,
                self.w,
                self.rtol,
                self.flavor,  # type: ignore[arg-type]
            )
            self.K = K
            self.facts[:4] = (np.nan, np.nan, s, zero)
        return kn.Status.OK

    def _least_squares(self, M_theta: Matrix, beta_o: Matrix) -> int:
        """exact's weighted least squares where C* is not realisable (compiled twin of
        the library's closed form); returns NOT_REALISABLE."""
        Qi = internal_basis(beta_o, self.chain.V_int, "numpy")
        A = M_theta - (M_theta @ Qi) @ Qi.T
        D = residual_scaling(self.C, self.weights, 3)
        nan = math.nan
        K, kp, ki, r = lsq_exact_stiffness(
            A,
            np.ascontiguousarray(Qi),
            self.C,
            D,
            nan if self.posture is None else self.posture,
            nan if self.internal is None else self.internal,
            self.rtol,
        )
        self.K = K
        self.facts[:4] = (kp, ki, r, 0)
        return kn.Status.NOT_REALISABLE


class ReferenceEngine(Engine):
    """The library's own pipeline at every call (any registered method and option)."""

    name = "reference"

    def __init__(
        self,
        chain: PlanarChain,
        method: str,
        system: DualArmSystem,
        C_star: Matrix,
        weights: tuple[float, ...],
        options: dict[str, Any],
        load: PlanarLoad | None = None,
    ) -> None:
        super().__init__(chain, method)
        self.system = system
        self.weights = weights
        self.solver: Method = get_method(method, **options)
        self.C = np.asarray(C_star, dtype=float)
        self.load = load
        self.details: dict[str, Any] = {}
        self.warnings: list[str] = []

    def set_compliance(self, C_star: Matrix) -> None:
        self.C = np.asarray(C_star, dtype=float)

    def evaluate(self, q: Vector) -> int:
        q = np.asarray(q, dtype=float)
        self.pose = self.chain.object_pose(q)
        s = self.system
        posed = DualArmSystem(s.robot, planar_placement(*self.pose), s.grasps, s.virtual_objects)
        mats = posed.matrices(q)
        syn = self.solver.synthesize(Problem(mats, self.C, self.weights, posed, q, self.load))
        self.K = syn.K_j
        self.synthesis = syn
        d = syn.details
        self.details, self.warnings = d, syn.warnings
        self.facts[:4] = (
            d.get("posture_stiffness", np.nan),
            d.get("internal_stiffness", np.nan),
            d.get("rank_PN", d.get("beta_rank", np.nan)),
            d.get("zero_joint_stiffness_eigenvalues", np.nan),
        )
        return kn.Status.OK


def make_engine(
    backend: str,
    chain: PlanarChain,
    system: DualArmSystem,
    method: str,
    C_star: Matrix,
    weights: tuple[float, ...],
    B_j: Matrix,
    q_ref: Vector,
    options: dict[str, Any],
    load: PlanarLoad | None = None,
) -> Engine:
    """The engine for ``backend`` (see the module docstring).

    Raises:
        MethodError: The backend is unknown, or a fast backend is asked for a method or an
            option it does not implement.
    """
    if backend not in BACKENDS:
        raise MethodError(
            f"unknown backend {backend!r}; backends are {', '.join(BACKENDS)}", field="backend"
        )
    get_method(method, **options)  # checks the method's name and options
    if backend == "reference":
        return ReferenceEngine(chain, method, system, C_star, weights, options, load)
    if method not in FAST_METHODS:
        raise MethodError(
            f"backend {backend!r} implements {', '.join(FAST_METHODS)} only; use "
            "backend='reference' for other methods",
            field="method",
        )
    extra = set(options) - FAST_OPTIONS[method]
    if extra:
        raise MethodError(
            f"backend {backend!r} does not take {', '.join(sorted(extra))} for {method}; "
            "use backend='reference'",
            field="method",
        )
    posture = options.get("posture_stiffness")
    internal = options.get("internal_stiffness")
    rtol = float(options.get("rtol", RANK_RTOL))
    if backend == "numba":
        pack = PackedChain(chain, C_star, weights, B_j, q_ref, posture, internal, rtol)
        return NumbaEngine(chain, method, pack)
    return AlgebraEngine(chain, method, backend, C_star, weights, posture, internal, rtol)
