r"""Nonlinear statics of the spatial closed chain under gravity and load, tangent compliance.

Coordinates :math:`z = [\theta;\ p_o;\ \phi]` ``(m + 6,)`` (rad, m, rad): the joint angles,
the object's world position and a rotation vector of the object relative to its
reference orientation, in the object's reference axes:

.. math:: R_o(\phi) = R_{o,ref}\,\mathrm{Exp}(\phi),\qquad T_o = (R_o(\phi),\ p_o),

a chart of SE(3) around the reference (:math:`|\phi| < \pi`), with :math:`z_{ref} =
[\theta_r;\ p_{o,ref};\ 0]`. The object's body twist is
:math:`[R_o^T\dot p_o;\ J_r(\phi)\dot\phi]`, :math:`J_r` the right Jacobian of SO(3)
(``pin.Jexp3``).

**Contacts.** For contact k, with its transmission frame :math:`T_{tr,k} = T_o\,{}^oT_{tr,k}`
and the tip frame :math:`T_{t,k}(\theta)`, the relative placement
:math:`T_{tr,k}^{-1}T_{t,k} = (R_{rel,k}, d_k)` is compared with its value at the reference
:math:`(R^0_k, d^0_k)`:

.. math:: c_k = H_k\begin{bmatrix} d_k - d^0_k \\ \log_3(R_{rel,k} R^{0\,T}_k)\end{bmatrix},

so c = 0 at the closed posture and its Jacobian there is :math:`[\beta_o,\ -G_o\,T_{wo}]`
with :math:`T_{wo} = \mathrm{blkdiag}(R_{o,ref}^T, I_3)`.

**Servo and gravity.** The servo is :math:`\tau = K_j(\theta_r - \theta) + g(\theta) + \tau_o
+ \tau_{sq}` (:mod:`mpcc.models.gravity`). The compensation :math:`g(\theta)` equals the
arms' generalized gravity at every posture, so the arms' weight and its compensation cancel
exactly: they drop out of the equilibrium and add no stiffness. :math:`\tau_o =
\beta_o^T\lambda_o` (constant, computed at θ_r) carries the object's weight
:math:`m_o\,g` at its centre (the object frame's origin), :math:`\tau_{sq}` is the optional
squeeze. The weight always acts; declared loads are world-axis wrenches
:math:`w = [f; \mu]` at each body's frame origin.

**Non-conservative moments.** A moment fixed in world axes does no integrable work under
finite rotations, so the loads are applied generalized forces (virtual work with the body
Jacobians): :math:`J_{i}^T w_i` (world-aligned Jacobian of virtual object i) on the joints,
:math:`f_o + m_o g` on :math:`p_o` and :math:`J_r(\phi)R_{o,ref}^T\mu_o` on φ. The
equilibrium residual is

.. math:: r(z, \lambda) = \begin{bmatrix}K_j(\theta - \theta_r) - \tau_o - \tau_{sq}\\ 0 \\ 0
   \end{bmatrix} - Q(z) + C_z^T\lambda = 0,\qquad c(z) = 0,

and the tangent stiffness is its Jacobian :math:`\partial r/\partial z = \mathrm{blkdiag}(K_j, 0)
+ K_{geo}(z, \lambda)`. :math:`K_{geo}` (``geometric_hessian``) is the Jacobian of
:math:`C_z^T\lambda - Q(z)` in closed form (:mod:`mpcc.analysis.spatial_geometric`: the
tips' kinematic Hessians and the derivatives of the SO(3) Jacobians); central differences
of the first derivatives (step :data:`HESSIAN_STEP`) remain as the tests' reference. It is
symmetric when no moment is declared (then everything is a gradient) and not otherwise.
The tangent compliance is :math:`C_{tan} = PN(N^T\,\partial r/\partial z\,N)^{-1}N^TP^T`:
column j holds the controlled bodies' displacements (each in its own frame at the
equilibrium) per unit increment of load component j (same frames), so it need not be
symmetric either.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from mpcc.analysis import spatial_geometric
from mpcc.analysis.statics import PlanarStatics
from mpcc.analysis.statics_base import Equilibrium, PlanarLoad, StaticsBase
from mpcc.errors import ModelError
from mpcc.models.system import DualArmSystem
from mpcc.types import Matrix, Vector

HESSIAN_STEP = 1e-5
"""Central-difference step of the reference geometric stiffness (rad for θ and φ, m for
p_o)."""


@dataclass(frozen=True)
class SpatialLoad(PlanarLoad):
    """The load of a spatial chain: declared wrenches, squeeze, and the object's weight.

    Attributes:
        object: World-axis wrench [fx, fy, fz, mx, my, mz] (N, N·m) at the object's origin
            (its centre of mass) ``(6,)``.
        virtual_objects: Name → world-axis wrench ``(6,)`` at that virtual object's frame
            origin.
        squeeze: Largest normal force with which the contacts press the object (N).
        object_mass: The object's mass, kg.
        gravity: Gravitational acceleration, world axes ``(3,)``, m/s².

    ``is_zero`` is about the declared part only (as for :class:`PlanarLoad`);
    :attr:`acts` also counts the weight.
    """

    object: Vector = field(default_factory=lambda: np.zeros(6))
    object_mass: float = 0.0
    gravity: Vector = field(default_factory=lambda: np.zeros(3))

    @property
    def weight(self) -> Vector:
        """m_o g ``(3,)``, N, world axes."""
        return self.object_mass * np.asarray(self.gravity, dtype=float)

    @property
    def acts(self) -> bool:
        """Whether anything loads the chain (a declared load or the object's weight)."""
        return not self.is_zero or bool(np.any(self.weight))

    def scaled(self, factor: float) -> SpatialLoad:
        """``factor`` times every part, the weight included (for continuation)."""
        return SpatialLoad(
            object=self.object * factor,
            virtual_objects={k: w * factor for k, w in self.virtual_objects.items()},
            squeeze=self.squeeze * factor,
            object_mass=self.object_mass,
            gravity=np.asarray(self.gravity, dtype=float) * factor,
        )


@dataclass(frozen=True)
class SpatialEquilibrium(Equilibrium):
    """A static equilibrium of the spatial chain; z = [θ; p_o; φ] ``(m + 6,)``.

    Attributes:
        reference_rotation: R_o,ref ``(3, 3)``, the chart's base orientation.
    """

    reference_rotation: Matrix = field(default_factory=lambda: np.eye(3))

    @property
    def q(self) -> Vector:
        return self.z[:-6]

    @property
    def object_pose(self) -> pin.SE3:
        R = self.reference_rotation @ np.asarray(pin.exp3(self.z[-3:]))
        return pin.SE3(R, self.z[-6:-3].copy())


class SpatialStatics(StaticsBase):
    """The loaded closed chain of a spatial :class:`DualArmSystem` (see the module).

    Args:
        system: The system; its object pose and ``q_ref`` define the reference.
        q_ref: Commanded posture θ_r ``(m,)``, rad (the closed posture).
        K_j: Joint stiffness ``(m, m)``, N·m/rad.
        load: Declared loads, squeeze and the object's weight.
    """

    symmetric = False
    normal_axis = 2
    force_rows = 3

    def __init__(
        self, system: DualArmSystem, q_ref: Vector, K_j: Matrix, load: SpatialLoad
    ) -> None:
        if system.task.dim != 6:
            raise ModelError("spatial statics need a spatial scenario", field="kind")
        self.system = system
        self.robot = system.robot
        self.q_ref = np.asarray(q_ref, dtype=float)
        self.K_j = np.asarray(K_j, dtype=float)
        self._load = load
        self.m = self.robot.n_joints
        pose = system.object_pose
        self.R_ref = np.asarray(pose.rotation, dtype=float).copy()
        self.z_ref = np.concatenate([self.q_ref, pose.translation, np.zeros(3)])
        self._contacts: list[tuple[str, Vector, Matrix, Matrix, Vector, Matrix]] = []
        for g in system.grasps:
            tip = self.robot.arms[g.arm].tip
            item = (tip, g.point, np.asarray(g.placement.rotation), g.contact.H)
            d, R_rel = self._relative(self.z_ref, *item[:3])[:2]
            self._contacts.append((*item, d, R_rel))
        mats = system.matrices(self.q_ref)
        w_g = np.r_[self.R_ref.T @ load.weight, np.zeros(3)]  # object axes
        self.weight_forces = -np.linalg.pinv(mats.G_o.T) @ w_g
        """λ_o ``(L,)``: the contact forces carrying the weight at θ_r (models.gravity)."""
        self.tau_o = mats.beta_o.T @ self.weight_forces
        self.squeeze_forces = self.squeeze_contact_forces(mats.G_o)
        """f_sq ``(L,)``: the contact forces of the squeeze at θ_r."""
        self.tau_ff = self.tau_o + mats.beta_o.T @ self.squeeze_forces

    @property
    def load(self) -> SpatialLoad:
        """Declared loads, squeeze and weight."""
        return self._load

    @property
    def load_name(self) -> str:  # type: ignore[override]
        """How warnings call the load."""
        if not self.load.is_zero:
            return "the declared load with the object's weight"
        return "the object's weight"

    @property
    def geometric_subject(self) -> str:  # type: ignore[override]
        """How warnings call the load's geometric stiffness."""
        return f"the geometric stiffness of {self.load_name}"

    def equilibrium(self, z: Vector, lam: Vector, iterations: int) -> SpatialEquilibrium:
        return SpatialEquilibrium(z, lam, iterations, self.R_ref)

    def scaled(self, factor: float) -> SpatialStatics:
        """The same chain under ``factor`` times the load and the weight (τ_o scales too)."""
        return SpatialStatics(self.system, self.q_ref, self.K_j, self.load.scaled(factor))

    # -- the model ------------------------------------------------------------------------
    def object_rotation(self, z: Vector) -> Matrix:
        """R_o(φ) ``(3, 3)``."""
        return self.R_ref @ np.asarray(pin.exp3(z[-3:]))

    def _relative(
        self, z: Vector, tip: str, s: Vector, R_otr: Matrix
    ) -> tuple[Vector, Matrix, Matrix, Vector, Matrix]:
        """d (tip origin in transmission axes), R_rel, R_tr, r = p_tip − p_o, R_o."""
        q, p_o = z[: self.m], z[-6:-3]
        R_o = self.object_rotation(z)
        T = self.robot.placement(q, tip)
        R_tr = R_o @ R_otr
        r = np.asarray(T.translation) - p_o
        d = R_otr.T @ (R_o.T @ r - s)
        return d, R_tr.T @ np.asarray(T.rotation), R_tr, r, R_o

    def constraint(self, z: Vector) -> Vector:
        """c(z) ``(L,)``: transmitted components of the tip's placement relative to the
        transmission frame, minus their reference values (m; rad)."""
        rows = []
        for tip, s, R_otr, H, d0, R0 in self._contacts:
            d, R_rel = self._relative(z, tip, s, R_otr)[:2]
            rows.append(H @ np.r_[d - d0, pin.log3(R_rel @ R0.T)])
        return np.concatenate(rows)

    def constraint_jacobian(self, z: Vector) -> Matrix:
        """∂c/∂z ``(L, m + 6)``."""
        q, phi = z[: self.m], z[-3:]
        Jr = np.asarray(pin.Jexp3(phi))
        rows = []
        for tip, s, R_otr, H, _, R0 in self._contacts:
            _, R_rel, R_tr, r, R_o = self._relative(z, tip, s, R_otr)
            J = self.robot.jacobian(q, tip, "local_world_aligned")
            Jl_inv = np.asarray(pin.Jlog3(R_rel @ R0.T)).T  # left Jacobian inverse of log3
            de = np.zeros((6, self.m + 6))
            de[:3, : self.m] = R_tr.T @ J[:3]
            de[3:, : self.m] = Jl_inv @ R_tr.T @ J[3:]
            de[:3, self.m : self.m + 3] = -R_tr.T
            de[:3, -3:] = R_otr.T @ spatial_geometric.skew(R_o.T @ r) @ Jr
            de[3:, -3:] = -Jl_inv @ R_otr.T @ Jr
            rows.append(H @ de)
        return np.vstack(rows)

    def applied_forces(self, z: Vector) -> Vector:
        """Q(z) ``(m + 6,)``: the generalized forces of the declared loads and the weight
        (virtual work with the body Jacobians), N·m on θ, N on p_o, N·m on φ."""
        q, phi = z[: self.m], z[-3:]
        Q = np.zeros(self.m + 6)
        for v in self.system.virtual_objects:
            w = self.load.virtual_objects.get(v.name)
            if w is not None:
                Q[: self.m] += self.robot.jacobian(q, v.frame, "local_world_aligned").T @ w
        w_o = np.asarray(self.load.object, dtype=float)
        Q[self.m : self.m + 3] = w_o[:3] + self.load.weight
        Q[-3:] = np.asarray(pin.Jexp3(phi)) @ self.R_ref.T @ w_o[3:]
        return Q

    def energy_gradient(self, z: Vector) -> Vector:
        """The residual without the contact forces ``(m + 6,)``: servo minus Q(z) (the
        gradient of the potential when no moment is declared)."""
        g = -self.applied_forces(z)
        g[: self.m] += self.K_j @ (z[: self.m] - self.q_ref) - self.tau_ff
        return g

    def _geometric_forces(self, z: Vector, lam: Vector) -> Vector:
        """C_zᵀλ − Q(z) ``(m + 6,)``: the z-dependent part of the residual besides K_j."""
        return self.constraint_jacobian(z).T @ lam - self.applied_forces(z)

    def geometric_hessian(self, z: Vector, lam: Vector) -> Matrix:
        """K_geo ``(m + 6, m + 6)`` = ∂(C_zᵀλ − Q)/∂z in closed form (N·m/rad, mixed);
        not symmetric when a moment is declared.

        Args:
            z: [θ; p_o; φ] ``(m + 6,)``, rad, m, rad.
            lam: Contact forces λ ``(L,)``, N and N·m in transmission axes.
        """
        return spatial_geometric.geometric_hessian(self, z, lam)

    def _geometric_hessian_fd(self, z: Vector, lam: Vector) -> Matrix:
        """:meth:`geometric_hessian` by central differences of :meth:`constraint_jacobian`
        and :meth:`applied_forces` (step :data:`HESSIAN_STEP`; the tests' reference,
        truncation error ~1e-10 relative)."""
        h = HESSIAN_STEP
        cols = []
        for e in np.eye(z.size):
            cols.append(
                self._geometric_forces(z + h * e, lam) - self._geometric_forces(z - h * e, lam)
            )
        return np.column_stack(cols) / (2 * h)

    # -- linearisation ------------------------------------------------------------------
    def reference_contact_forces(self) -> Vector:
        """Contact forces holding the load at the reference ``(L,)``: the minimum-norm
        balance of the object's weight and declared wrench (λ_o for the weight alone) plus
        the squeeze; loads on virtual objects are left to the joints."""
        C = self.constraint_jacobian(self.z_ref)
        g = self.energy_gradient(self.z_ref)
        lam = np.linalg.lstsq(C[:, self.m :].T, -g[self.m :], rcond=None)[0]
        return np.asarray(lam + self.squeeze_forces)

    def point_map(self, z: Vector) -> Matrix:
        """P at z ``(nl, m + 6)``: dz → each controlled body's displacement (twist) in its
        own frame, virtual objects first, the object last."""
        q = z[: self.m]
        rows = []
        for v in self.system.virtual_objects:
            rows.append(np.hstack([self.robot.jacobian(q, v.frame, "local"), np.zeros((6, 6))]))
        obj = np.zeros((6, self.m + 6))
        obj[:3, self.m : self.m + 3] = self.object_rotation(z).T
        obj[3:, -3:] = np.asarray(pin.Jexp3(z[-3:]))
        rows.append(obj)
        return np.vstack(rows)

    def displacements(self, z: Vector) -> dict[str, Vector]:
        """Each controlled body's displacement from the reference to ``z``: virtual objects
        in their own frame at the reference ([d; log3(R0ᵀR1)]), the object in world axes
        ([Δp; log3(R R_refᵀ)])."""
        out: dict[str, Vector] = {}
        q0, q1 = self.z_ref[: self.m], z[: self.m]
        for v in self.system.virtual_objects:
            T0, T1 = self.robot.placement(q0, v.frame), self.robot.placement(q1, v.frame)
            R0 = np.asarray(T0.rotation)
            out[v.name] = np.r_[
                R0.T @ (T1.translation - T0.translation), pin.log3(R0.T @ T1.rotation)
            ]
        R = self.object_rotation(z)
        out["object"] = np.r_[z[-6:-3] - self.z_ref[-6:-3], pin.log3(R @ self.R_ref.T)]
        return out


def statics_for(system: DualArmSystem, q_ref: Vector, K_j: Matrix, load: PlanarLoad) -> StaticsBase:
    """The nonlinear statics of ``system``'s closed chain: planar or spatial.

    Args:
        system: A closed system (either task space).
        q_ref: θ_r ``(m,)``, rad.
        K_j: ``(m, m)``, N·m/rad.
        load: A :class:`PlanarLoad` (planar) or :class:`SpatialLoad` (spatial; a plain
            :class:`PlanarLoad` of 6-D wrenches is taken as weightless).
    """
    if system.task.dim == 3:
        return PlanarStatics(system, q_ref, K_j, load)
    if not isinstance(load, SpatialLoad):
        load = SpatialLoad(load.object, dict(load.virtual_objects), load.squeeze)
    return SpatialStatics(system, q_ref, K_j, load)


def load_acts(load: PlanarLoad | None) -> bool:
    """Whether a load loads the chain: a declared load, or (spatial) the object's weight."""
    if load is None:
        return False
    return load.acts if isinstance(load, SpatialLoad) else not load.is_zero
