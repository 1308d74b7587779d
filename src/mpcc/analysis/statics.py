r"""Nonlinear statics of the planar closed chain under load, and its tangent compliance.

Coordinates :math:`z = [\theta;\ p_o;\ \varphi_o]` (joint angles, the object's world
position and angle: a global chart of SE(2)). The servo is a spring about the commanded
posture :math:`\theta_r` with a feed-forward torque :math:`\tau_{ff}`; world wrenches
:math:`w_o` act at the object's origin and :math:`w_i` at the virtual objects' points:

.. math::

   V(z) = \tfrac12 (\theta-\theta_r)^T K_j (\theta-\theta_r) - \tau_{ff}^T\theta
          - w_o\cdot[p_o;\varphi_o] - \sum_i w_i\cdot[p_i(\theta);\varphi_i(\theta)] .

Contact k constrains
:math:`c_k = H_k\,[R(\varphi_o+\alpha_k)^T r_k;\ \varphi_{t,k}-\varphi_o-\varphi^0_k] = 0`
with :math:`r_k = p_{t,k}(\theta) - p_o - R(\varphi_o)s_k` (fingertip minus contact point,
:math:`\alpha_k` the transmission frame's angle on the object); its Jacobian at the
unloaded reference is :math:`[\beta_o,\ -G_o T_{wo}]`, :math:`T_{wo} = \mathrm{blkdiag}(R_o^T, 1)`
(world object coordinates to the object's body twist). Equilibrium:
:math:`\nabla V + C_z^T\lambda = 0`, :math:`c = 0`, solved by Newton's method on the KKT
system; :math:`\lambda` are the contact forces the arms exert on the object (transmission
axes). The Hessian of the Lagrangian holds the geometric stiffness of the loads and of the
contact forces (:mod:`mpcc.models.geometric`); the tangent compliance at an equilibrium is

.. math:: C_{tan} = P N (N^T \nabla^2 L\, N)^{-1} N^T P^T,\quad N = \mathrm{null}(C_z),

with P giving each controlled body's displacement in its own frame at that equilibrium.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from mpcc.errors import MethodError, ModelError
from mpcc.linalg import RANK_RTOL, null_space, sym
from mpcc.models.geometric import geometric_stiffness
from mpcc.models.system import DualArmSystem
from mpcc.models.task_space import planar_angle as _angle
from mpcc.models.task_space import planar_placement
from mpcc.models.task_space import rot2 as _rot
from mpcc.types import Matrix, Vector

_S = np.array([[0.0, -1.0], [1.0, 0.0]])


@dataclass(frozen=True)
class PlanarLoad:
    """World-axis wrenches [fx, fy, m] (N, N, N·m) and a squeeze force (N).

    Attributes:
        object: On the object, at its origin.
        virtual_objects: Name → wrench at that virtual object's point.
        squeeze: Largest normal force with which the contacts press the object, produced
            by a feed-forward torque along the internal directions.
    """

    object: Vector = field(default_factory=lambda: np.zeros(3))
    virtual_objects: dict[str, Vector] = field(default_factory=dict)
    squeeze: float = 0.0

    @property
    def is_zero(self) -> bool:
        return (
            not np.any(self.object)
            and not any(np.any(w) for w in self.virtual_objects.values())
            and self.squeeze == 0.0
        )


@dataclass(frozen=True)
class Equilibrium:
    """A static equilibrium of the loaded closed chain.

    Attributes:
        z: [θ; p_o; φ_o] ``(m + 3,)`` (rad, m, rad).
        contact_forces: λ, the arms' forces on the object in transmission axes ``(L,)``.
        iterations: Newton iterations used.
    """

    z: Vector
    contact_forces: Vector
    iterations: int

    @property
    def q(self) -> Vector:
        return self.z[:-3]

    @property
    def object_pose(self) -> pin.SE3:
        return planar_placement(*self.z[-3:])


class StaticsBase:
    """What every nonlinear statics of the closed chain shares (planar and spatial).

    A subclass defines the coordinates z ``(n,)`` with ``z_ref`` the unloaded reference,
    the constraint c(z) and its Jacobian, the energy gradient (minus the generalized
    applied forces), the geometric part of the tangent stiffness, the point map and the
    contact forces that hold the load at the reference. Newton's method on the KKT
    conditions, the path-following solve, stability, the tangent compliance and the
    contact report are written once, here.

    Attributes:
        system: The closed system.
        q_ref: Commanded posture θ_r ``(m,)``, rad.
        K_j: Joint stiffness ``(m, m)``, N·m/rad.
        m: Number of joints.
        z_ref: The reference ``(n,)``.
        tau_ff: The constant feed-forward torque ``(m,)``, N·m.
        symmetric: Whether the tangent stiffness is symmetric (conservative loads).
        normal_axis: Index of the normal in a contact's transmission axes.
        force_rows: How many leading components of ``load.object`` are forces.
        load_name: How warnings call the load.
        geometric_subject: How warnings call its geometric stiffness.
    """

    system: DualArmSystem
    q_ref: Vector
    K_j: Matrix
    m: int
    z_ref: Vector
    tau_ff: Vector
    symmetric: bool = True
    normal_axis: int = 1
    force_rows: int = 2
    load_name: str = "the declared load"
    geometric_subject: str = "the declared load's geometric stiffness"

    @property
    def load(self) -> PlanarLoad:
        raise NotImplementedError

    # -- what a subclass defines ---------------------------------------------------------
    def constraint(self, z: Vector) -> Vector:
        raise NotImplementedError

    def constraint_jacobian(self, z: Vector) -> Matrix:
        raise NotImplementedError

    def energy_gradient(self, z: Vector) -> Vector:
        raise NotImplementedError

    def geometric_hessian(self, z: Vector, lam: Vector) -> Matrix:
        raise NotImplementedError

    def point_map(self, z: Vector) -> Matrix:
        raise NotImplementedError

    def reference_contact_forces(self) -> Vector:
        raise NotImplementedError

    def displacements(self, z: Vector) -> dict[str, Vector]:
        """Each controlled body's displacement from the reference to ``z``."""
        raise NotImplementedError

    def scaled(self, factor: float) -> StaticsBase:
        raise NotImplementedError

    def equilibrium(self, z: Vector, lam: Vector, iterations: int) -> Equilibrium:
        """The equilibrium record of (z, λ)."""
        return Equilibrium(z, lam, iterations)

    def with_stiffness(self, K_j: Matrix) -> StaticsBase:
        """The same chain and load with the joint stiffness ``K_j`` ``(m, m)``."""
        out = copy.copy(self)
        out.K_j = np.asarray(K_j, dtype=float)
        return out

    # -- shared ----------------------------------------------------------------------------
    def lagrangian_gradient(self, z: Vector, lam: Vector) -> Vector:
        """∇V + C_zᵀλ ``(n,)``."""
        return self.energy_gradient(z) + self.constraint_jacobian(z).T @ lam

    def lagrangian_hessian(self, z: Vector, lam: Vector) -> Matrix:
        """∇²(V + λᵀc) ``(n, n)``: K_j plus every geometric-stiffness term."""
        return self.K_j_block() + self.geometric_hessian(z, lam)

    def K_j_block(self) -> Matrix:
        """blkdiag(K_j, 0) ``(n, n)``."""
        n = self.z_ref.size
        K = np.zeros((n, n))
        K[: self.m, : self.m] = self.K_j
        return K

    def newton(
        self,
        z0: Vector,
        lam0: Vector | None = None,
        *,
        max_iterations: int = 30,
        tol: float = 1e-10,
    ) -> Equilibrium | None:
        """Newton's method on the KKT conditions from ``z0``; None if it does not converge
        (or converges to an unstable equilibrium)."""
        z = np.asarray(z0, dtype=float).copy()
        C = self.constraint_jacobian(z)
        L = C.shape[0]
        lam = np.asarray(
            np.linalg.lstsq(C.T, -self.energy_gradient(z), rcond=None)[0] if lam0 is None else lam0,
            dtype=np.float64,
        ).copy()
        scale = max(1.0, float(np.abs(self.K_j).max()))
        for it in range(max_iterations + 1):
            g = self.lagrangian_gradient(z, lam)
            c = self.constraint(z)
            if float(np.linalg.norm(g) / scale + np.linalg.norm(c)) < tol:
                eq = self.equilibrium(z, lam, it)
                return eq if self.is_stable(eq) else None
            if it == max_iterations:
                break
            C = self.constraint_jacobian(z)
            kkt = np.block([[self.lagrangian_hessian(z, lam), C.T], [C, np.zeros((L, L))]])
            try:
                step = np.linalg.solve(kkt, -np.concatenate([g, c]))
            except np.linalg.LinAlgError:
                return None
            n = self.z_ref.size
            z = z + step[:n]
            lam = lam + step[n:]
            if not np.all(np.isfinite(z)) or np.abs(z - self.z_ref).max() > 10.0:
                return None
        return None

    def is_stable(self, eq: Equilibrium, rtol: float = RANK_RTOL) -> bool:
        """Whether the tangent stiffness on the allowed motions is positive definite (its
        symmetric part, when non-conservative loads make it non-symmetric)."""
        N = null_space(self.constraint_jacobian(eq.z), rtol)
        KT = sym(N.T @ self.lagrangian_hessian(eq.z, eq.contact_forces) @ N)
        return bool(np.linalg.eigvalsh(KT).min() > 0)

    def first_step(self, z: Vector, lam: Vector) -> Vector:
        """The first Newton step in z from (z, λ): the linear prediction of the move."""
        C = self.constraint_jacobian(z)
        L = C.shape[0]
        kkt = np.block([[self.lagrangian_hessian(z, lam), C.T], [C, np.zeros((L, L))]])
        rhs = -np.concatenate([self.lagrangian_gradient(z, lam), self.constraint(z)])
        return np.asarray(np.linalg.solve(kkt, rhs)[: self.z_ref.size])

    def solve(self, z0: Vector | None = None, *, max_steps: int = 400) -> Equilibrium:
        """The stable equilibrium on the path from the unloaded reference.

        Newton's method from ``z0`` first (when given); else continuation along the load
        factor with adaptive steps, each starting Newton from the previous equilibrium. A
        step is accepted only when Newton lands near its own first (linear) step, so the
        path is followed continuously and never jumps to another branch across a limit
        point.

        Raises:
            MethodError: the path ends before the full load: a limit point (the chain
                buckles or snaps through) or the load exceeds what this stiffness holds.
        """
        if z0 is not None:
            eq = self.newton(z0)
            if eq is not None:
                return eq
        if self.load.is_zero and not self.tau_ff.any():
            return self.equilibrium(
                self.z_ref.copy(), np.zeros(len(self.constraint(self.z_ref))), 0
            )
        done, step = 0.0, 0.125
        z = self.z_ref.copy()
        lam: Vector | None = None
        for _ in range(max_steps):
            target = min(1.0, done + step)
            part = self.scaled(target)
            eq = part.newton(z, lam)
            if eq is not None:
                guess = eq.contact_forces if lam is None else lam
                predicted = part.first_step(z, guess)
                moved = eq.z - z
                if np.abs(moved).max() > 0.1 or np.linalg.norm(moved - predicted) > 0.25 * (
                    np.linalg.norm(predicted) + 1e-9
                ):
                    eq = None  # too far or too nonlinear for one step: refine
            if eq is None:
                step /= 2
                if step < 1e-5:
                    break
                continue
            z, lam, done = eq.z, eq.contact_forces, target
            if done >= 1.0:
                return eq
            step = min(2 * step, 0.25)
        force = float(np.linalg.norm(self.load.object[: self.force_rows])) * done
        at = f" (an object force of {force:.3g} N)" if force > 0 else ""
        raise MethodError(
            f"no stable static equilibrium under the declared load: the path from no load "
            f"ends at {100 * done:.3g} % of it{at}, a limit point (the chain buckles or snaps "
            "through) or more than this stiffness holds",
            field="load",
        )

    def contact_report(self, eq: Equilibrium) -> list[dict[str, float | str | None]]:
        """Per grasp, the arms' force on the object at ``eq``: normal (N, positive when
        pressing), tangential (N) and the friction coefficient it needs (None where the
        contact transmits no tangential force or does not press)."""
        out: list[dict[str, float | str | None]] = []
        start = 0
        for g in self.system.grasps:
            n = g.contact.n_transmitted
            f = g.contact.H.T @ eq.contact_forces[start : start + n]  # transmission axes
            start += n
            k = self.normal_axis  # [ft, fn, m] planar, [fx, fy, fn, mx, my, mz] spatial
            normal, tangential = float(f[k]), float(np.linalg.norm(f[:k]))
            frictional = g.contact.name in ("point_with_friction", "soft_finger")
            needs = tangential / normal if normal > 0 and frictional else None
            out.append(
                {
                    "grasp": g.field,
                    "contact": g.contact.name,
                    "normal_force": normal,
                    "tangential_force": tangential,
                    "required_friction": needs,
                }
            )
        return out

    def contact_warnings(self, eq: Equilibrium) -> list[str]:
        """Warnings for contacts that would have to pull (point contacts cannot)."""
        out = []
        for c in self.contact_report(eq):
            normal = c["normal_force"]
            if c["contact"] != "rigid" and isinstance(normal, float) and normal < 0:
                out.append(
                    f"{c['grasp']} ({c['contact']}) would have to pull the object with "
                    f"{-normal:.3g} N under the load: a point contact "
                    "separates; declare a squeeze (load.squeeze)"
                )
        return out

    def allowed_motions(self, z: Vector, rtol: float = RANK_RTOL) -> Matrix:
        """Basis of null(C_z) at z ``(n, d)``."""
        return null_space(self.constraint_jacobian(z), rtol)

    def tangent_compliance(self, eq: Equilibrium, rtol: float = RANK_RTOL) -> Matrix:
        """C_tan ``(nl, nl)`` at ``eq``: body-frame displacement per body-frame load increment.

        Symmetric when the loads are conservative (:attr:`symmetric`); otherwise
        :math:`PN(N^T\\nabla^2\\mathcal L N)^{-1}N^TP^T` with the non-symmetric tangent
        stiffness, column j the displacements per unit increment of load component j.

        Raises:
            MethodError: the tangent stiffness is singular or indefinite (unstable).
        """
        N = null_space(self.constraint_jacobian(eq.z), rtol)
        KT = N.T @ self.lagrangian_hessian(eq.z, eq.contact_forces) @ N
        if np.linalg.eigvalsh(sym(KT)).min() <= 0:
            raise MethodError(
                "the loaded equilibrium is unstable (tangent stiffness not positive)", field="load"
            )
        PN = self.point_map(eq.z) @ N
        if self.symmetric:
            return sym(PN @ np.linalg.solve(sym(KT), PN.T))
        return np.asarray(PN @ np.linalg.solve(KT, PN.T))


class PlanarStatics(StaticsBase):
    """The loaded closed chain of a planar :class:`DualArmSystem`.

    Args:
        system: The system; its object pose and ``q_ref`` define the reference.
        q_ref: Commanded posture θ_r ``(m,)``, rad (the closed, unloaded posture).
        K_j: Joint stiffness ``(m, m)``, N·m/rad.
        load: The external load and squeeze.
    """

    def __init__(self, system: DualArmSystem, q_ref: Vector, K_j: Matrix, load: PlanarLoad) -> None:
        if system.task.dim != 3:
            raise ModelError("load-aware statics are planar only so far", field="kind")
        self.system = system
        self.robot = system.robot
        self.q_ref = np.asarray(q_ref, dtype=float)
        self.K_j = np.asarray(K_j, dtype=float)
        self._load = load
        self.m = self.robot.n_joints
        pose = system.object_pose
        self.z_ref = np.concatenate([self.q_ref, pose.translation[:2], [_angle(pose.rotation)]])
        self._contacts = []
        for g in system.grasps:
            tip = self.robot.arms[g.arm].tip
            phi_tip = _angle(self.robot.placement(self.q_ref, tip).rotation)
            self._contacts.append(
                (
                    g,
                    tip,
                    g.point[:2],
                    _angle(g.placement.rotation),
                    phi_tip - self.z_ref[-1],
                )
            )
        self.tau_ff = self._squeeze_torque()

    @property
    def load(self) -> PlanarLoad:
        """The external load and squeeze."""
        return self._load

    # -- the model ------------------------------------------------------------------------
    def _squeeze_torque(self) -> Vector:
        r"""τ_ff = β_oᵀ f_sq with f_sq ∈ null(G_oᵀ), normal components pressing (≤ squeeze)."""
        if self.load.squeeze == 0.0:
            return np.zeros(self.m)
        mats = self.system.matrices(self.q_ref)
        internal = null_space(mats.G_o.T)
        if internal.shape[1] == 0:
            raise MethodError(
                "this grasp has no internal force to squeeze with", field="load.squeeze"
            )
        normals = np.concatenate(
            [(g.contact.H @ np.array([0.0, 1.0, 0.0])) for g in self.system.grasps]
        )
        u = internal @ np.linalg.lstsq(internal, normals, rcond=None)[0]  # closest to "press"
        if np.max(normals * u) <= 1e-12:
            raise MethodError(
                "the internal forces of this grasp cannot press", field="load.squeeze"
            )
        f_sq = self.load.squeeze * u / np.max(normals * u)
        return mats.beta_o.T @ f_sq

    def constraint(self, z: Vector) -> Vector:
        """c(z) ``(L,)``: transmitted components of fingertip-minus-contact motion."""
        q, p_o, phi_o = z[: self.m], z[-3:-1], z[-1]
        rows = []
        for g, tip, s, alpha, phi0 in self._contacts:
            T = self.robot.placement(q, tip)
            r = T.translation[:2] - p_o - _rot(phi_o) @ s
            e = np.concatenate([_rot(phi_o + alpha).T @ r, [_angle(T.rotation) - phi_o - phi0]])
            e[2] = (e[2] + np.pi) % (2 * np.pi) - np.pi
            rows.append(g.contact.H @ e)
        return np.concatenate(rows)

    def constraint_jacobian(self, z: Vector) -> Matrix:
        """∂c/∂z ``(L, m + 3)``."""
        q, p_o, phi_o = z[: self.m], z[-3:-1], z[-1]
        rows = []
        for g, tip, s, alpha, _ in self._contacts:
            T = self.robot.placement(q, tip)
            J = self.robot.jacobian(q, tip, "local_world_aligned")
            Rb = _rot(phi_o + alpha)
            r = T.translation[:2] - p_o - _rot(phi_o) @ s
            de = np.zeros((3, self.m + 3))
            de[:2, : self.m] = Rb.T @ J[:2]
            de[2, : self.m] = J[2]
            de[:2, self.m : self.m + 2] = -Rb.T
            de[:2, -1] = _S.T @ Rb.T @ r - _rot(alpha).T @ _S @ s
            de[2, -1] = -1.0
            rows.append(g.contact.H @ de)
        return np.vstack(rows)

    def energy_gradient(self, z: Vector) -> Vector:
        """∇V ``(m + 3,)``."""
        q = z[: self.m]
        g = np.zeros(self.m + 3)
        g[: self.m] = self.K_j @ (q - self.q_ref) - self.tau_ff
        for v in self.system.virtual_objects:
            w = self.load.virtual_objects.get(v.name)
            if w is not None:
                g[: self.m] -= self.robot.jacobian(q, v.frame, "local_world_aligned").T @ w
        g[self.m :] = -self.load.object
        return g

    def geometric_hessian(self, z: Vector, lam: Vector) -> Matrix:
        """The load- and contact-force-dependent part of ∇²L ``(m + 3, m + 3)``."""
        m = self.m
        q, p_o, phi_o = z[:m], z[-3:-1], z[-1]
        Hs = np.zeros((m + 3, m + 3))
        for v in self.system.virtual_objects:
            w = self.load.virtual_objects.get(v.name)
            if w is not None:
                Hs[:m, :m] -= geometric_stiffness(self.robot, q, v.frame, w)
        start = 0
        for g, tip, s, alpha, _ in self._contacts:
            n = g.contact.n_transmitted
            mu = g.contact.H.T @ lam[start : start + n]
            start += n
            mu_lin, mu_ang = mu[:2], mu[2]
            Rb = _rot(phi_o + alpha)
            nu = Rb @ mu_lin  # world force of the linear rows
            dnu = Rb @ _S @ mu_lin  # ∂ν/∂φ_o
            T = self.robot.placement(q, tip)
            J = self.robot.jacobian(q, tip, "local_world_aligned")
            r = T.translation[:2] - p_o - _rot(phi_o) @ s
            Hs[:m, :m] += geometric_stiffness(self.robot, q, tip, np.r_[nu, mu_ang])
            cross = J[:2].T @ dnu
            Hs[:m, -1] += cross
            Hs[-1, :m] += cross
            Hs[m : m + 2, -1] -= dnu
            Hs[-1, m : m + 2] -= dnu
            Ro_s = _rot(phi_o) @ s
            Hs[-1, -1] += -nu @ r - 2.0 * dnu @ (_S @ Ro_s) + nu @ Ro_s
        return Hs

    # -- solving ----------------------------------------------------------------------------
    def scaled(self, factor: float) -> PlanarStatics:
        """The same chain under ``factor`` times the load (for continuation)."""
        load = PlanarLoad(
            self.load.object * factor,
            {k: w * factor for k, w in self.load.virtual_objects.items()},
            self.load.squeeze * factor,
        )
        return PlanarStatics(self.system, self.q_ref, self.K_j, load)

    def displacements(self, z: Vector) -> dict[str, Vector]:
        """Each controlled body's displacement from the reference to ``z``: virtual objects
        in their own frame at the reference, the object in world axes; [dx, dy, dphi]."""
        out: dict[str, Vector] = {}
        q0, q1 = self.z_ref[: self.m], z[: self.m]
        for v in self.system.virtual_objects:
            T0, T1 = self.robot.placement(q0, v.frame), self.robot.placement(q1, v.frame)
            a0, a1 = _angle(T0.rotation), _angle(T1.rotation)
            d = _rot(a0).T @ (T1.translation[:2] - T0.translation[:2])
            out[v.name] = np.r_[d, (a1 - a0 + np.pi) % (2 * np.pi) - np.pi]
        out["object"] = z[-3:] - self.z_ref[-3:]
        return out

    # -- linearisation --------------------------------------------------------------------------
    def reference_contact_forces(self) -> Vector:
        """Contact forces that hold the declared load at the unloaded reference, ``(L,)``:
        the minimum-norm balance of the object's load plus the squeeze (an estimate of the
        loaded state that needs no equilibrium solve)."""
        z = self.z_ref
        C = self.constraint_jacobian(z)
        g = self.energy_gradient(z)
        g[: self.m] = -self.tau_ff  # the springs are at rest; joint loads go to the joints
        return (
            np.asarray(np.linalg.lstsq(C[:, self.m :].T, -g[self.m :], rcond=None)[0])
            + (np.linalg.lstsq(C[:, : self.m].T, self.tau_ff, rcond=None)[0])
        )

    def point_map(self, z: Vector) -> Matrix:
        """P at z ``(nl, m + 3)``: dz → each controlled body's displacement in its frame."""
        q, phi_o = z[: self.m], z[-1]
        rows = []
        for v in self.system.virtual_objects:
            J = self.robot.jacobian(q, v.frame, "local")
            rows.append(np.hstack([J, np.zeros((3, 3))]))
        obj = np.zeros((3, self.m + 3))
        obj[:2, self.m : self.m + 2] = _rot(phi_o).T
        obj[2, -1] = 1.0
        rows.append(obj)
        return np.vstack(rows)


GEOMETRIC_WARNING = 0.1
"""Warn when the load's geometric stiffness exceeds this fraction of the joint stiffness."""


def load_warnings(statics: StaticsBase) -> list[str]:
    """What a user must know about the declared load before trusting a linear compliance.

    * the load's geometric stiffness against the joint stiffness on the resisted motions
      (:func:`geometric_ratio`, warned above :data:`GEOMETRIC_WARNING`);
    * motions K_j does not resist along which the load's geometric stiffness is negative:
      any such load drives the chain away along them.
    """
    out = []
    ratio = geometric_ratio(statics)
    if np.isfinite(ratio) and ratio > GEOMETRIC_WARNING:
        out.append(
            f"{statics.geometric_subject} reaches {100 * ratio:.3g} % of the joint "
            "stiffness along some resisted motion: the response to it is far from linear (the "
            "compliance above holds for small loads only; try --method load-aware)"
        )
    unstable = destabilised_free_modes(statics)
    if unstable:
        out.append(
            f"{statics.load_name} has negative geometric stiffness along {unstable} motion(s) "
            "that K_j does not resist: under this load the chain runs away along them"
        )
    return out


def destabilised_free_modes(statics: StaticsBase) -> int:
    """How many of the motions K_j leaves free the declared load pushes away (negative
    geometric stiffness on them at the reference, with the holding contact forces)."""
    from mpcc.analysis.motions import motions_from_null_space

    z = statics.z_ref
    motions, T = motions_from_null_space(
        statics.allowed_motions(z), statics.point_map(z), statics.m
    )
    K_s = sym(motions.generalized_stiffness(statics.K_j))
    w, V = np.linalg.eigh(K_s)
    free = w <= RANK_RTOL * max(float(np.abs(w).max()), 1e-300)
    if not free.any():
        return 0
    G_s = sym(T.T @ statics.geometric_hessian(z, statics.reference_contact_forces()) @ T)
    g = np.linalg.eigvalsh(sym(V[:, free].T @ G_s @ V[:, free]))
    return int(np.count_nonzero(g < -RANK_RTOL * max(float(np.abs(G_s).max()), 1e-300)))


def geometric_ratio(statics: StaticsBase) -> float:
    r"""How large the declared load's geometric stiffness is against the joint stiffness.

    The largest :math:`|\mu|` with :math:`T^T K_{geo} T\, v = \mu\, Q^T K_j Q\, v` over the
    allowed motions at the unloaded reference, with the contact forces that hold the load
    there (:meth:`PlanarStatics.reference_contact_forces`). Motions K_j does not resist
    at all are left out (they are reported as free modes). Above ~0.1 the response to the
    load is not linear.
    """
    from mpcc.analysis.motions import motions_from_null_space

    z = statics.z_ref
    N = statics.allowed_motions(z)
    motions, T = motions_from_null_space(N, statics.point_map(z), statics.m)
    K_s = sym(motions.generalized_stiffness(statics.K_j))
    G_s = sym(T.T @ statics.geometric_hessian(z, statics.reference_contact_forces()) @ T)
    w, V = np.linalg.eigh(K_s)
    resisted = w > RANK_RTOL * max(float(w.max()), 1e-300)
    if not resisted.any():
        return float("inf")
    Wh = V[:, resisted] / np.sqrt(w[resisted])
    return float(np.abs(np.linalg.eigvalsh(sym(Wh.T @ G_s @ Wh))).max())
