"""What every nonlinear statics of the closed chain shares: the load record, the
equilibrium record and :class:`StaticsBase` (Newton's method on the KKT conditions, the
path-following load continuation, stability, the tangent compliance, the contact report).

The planar chain is :class:`mpcc.analysis.statics.PlanarStatics`, the spatial one
:class:`mpcc.analysis.spatial_statics.SpatialStatics`; the formulas are in
docs/derivations.md. The planar chain reads the robot through
:class:`mpcc.analysis.frame_kinematics.FrameKinematics`.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from mpcc.errors import MethodError
from mpcc.linalg import RANK_RTOL, null_space, sym
from mpcc.models.system import DualArmSystem
from mpcc.models.task_space import planar_placement
from mpcc.types import Matrix, Tensor3, Vector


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
        stacked: Whether the stacked methods are vectorised (see below).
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
    stacked: bool = False
    """Whether :meth:`constraint_jacobians`, :meth:`point_maps` and
    :meth:`geometric_hessians` evaluate a stack of points at a fraction of the per-point
    cost (else they loop over the points)."""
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

    def constraints(self, Z: Matrix) -> Matrix:
        """:meth:`constraint` at each row of ``Z`` ``(b, n)``: ``(b, L)``."""
        return np.array([self.constraint(z) for z in Z])

    def constraint_jacobians(self, Z: Matrix) -> Tensor3:
        """:meth:`constraint_jacobian` at each row of ``Z`` ``(b, n)``: ``(b, L, n)``."""
        return np.array([self.constraint_jacobian(z) for z in Z])

    def point_maps(self, Z: Matrix) -> Tensor3:
        """:meth:`point_map` at each row of ``Z`` ``(b, n)``: ``(b, nl, n)``."""
        return np.array([self.point_map(z) for z in Z])

    def geometric_hessians(self, Z: Matrix, lam: Vector) -> Tensor3:
        """:meth:`geometric_hessian` at each row of ``Z`` ``(b, n)`` with the contact forces
        λ ``(L,)``, or ``(b, L)`` one per row (Z may then be one row for all): ``(b, n, n)``."""
        lam = np.asarray(lam, dtype=float)
        if lam.ndim == 1:
            return np.array([self.geometric_hessian(z, lam) for z in Z])
        Z = np.broadcast_to(Z, (len(lam), Z.shape[1]))
        return np.array([self.geometric_hessian(z, lk) for z, lk in zip(Z, lam, strict=True)])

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
    def squeeze_contact_forces(self, G_o: Matrix) -> Vector:
        """f_sq ∈ null(G_oᵀ) ``(L,)`` closest to "every normal pressing", largest normal
        component ``load.squeeze`` (N); zero without squeeze.

        Args:
            G_o: The grasp matrix at the reference ``(L, l)``.
        """
        grasps = self.system.grasps
        if self.load.squeeze == 0.0:
            return np.zeros(sum(g.contact.n_transmitted for g in grasps))
        internal = null_space(G_o.T)
        if internal.shape[1] == 0:
            raise MethodError(
                "this grasp has no internal force to squeeze with", field="load.squeeze"
            )
        normal = np.eye(G_o.shape[1])[self.normal_axis]
        normals = np.concatenate([g.contact.H @ normal for g in grasps])
        u = internal @ np.linalg.lstsq(internal, normals, rcond=None)[0]  # closest to "press"
        if np.max(normals * u) <= 1e-12:
            raise MethodError(
                "the internal forces of this grasp cannot press", field="load.squeeze"
            )
        return np.asarray(self.load.squeeze * u / np.max(normals * u))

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
        return self._newton(z0, lam0, max_iterations=max_iterations, tol=tol)[0]

    def _newton(
        self,
        z0: Vector,
        lam0: Vector | None = None,
        *,
        max_iterations: int = 30,
        tol: float = 1e-10,
    ) -> tuple[Equilibrium | None, Vector | None]:
        """:meth:`newton`, and its first step in z (:meth:`first_step` from (z0, λ0);
        None when z0 already converges or the first KKT system is singular)."""
        z = np.asarray(z0, dtype=float).copy()
        n = self.z_ref.size
        C = self.constraint_jacobian(z)
        L = C.shape[0]
        lam = np.asarray(
            np.linalg.lstsq(C.T, -self.energy_gradient(z), rcond=None)[0] if lam0 is None else lam0,
            dtype=np.float64,
        ).copy()
        scale = max(1.0, float(np.abs(self.K_j).max()))
        first: Vector | None = None
        for it in range(max_iterations + 1):
            g = self.energy_gradient(z) + C.T @ lam  # the Lagrangian's gradient, C_z at z
            c = self.constraint(z)
            if float(np.linalg.norm(g) / scale + np.linalg.norm(c)) < tol:
                eq = self.equilibrium(z, lam, it)
                return (eq if self.is_stable(eq) else None), first
            if it == max_iterations:
                break
            kkt = np.block([[self.lagrangian_hessian(z, lam), C.T], [C, np.zeros((L, L))]])
            try:
                step = np.linalg.solve(kkt, -np.concatenate([g, c]))
            except np.linalg.LinAlgError:
                return None, first
            if first is None:
                first = step[:n]
            z = z + step[:n]
            lam = lam + step[n:]
            if not np.all(np.isfinite(z)) or np.abs(z - self.z_ref).max() > 10.0:
                return None, first
            C = self.constraint_jacobian(z)
        return None, first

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
        eq, done = self._follow_path(max_steps)
        if eq is not None:
            return eq
        force = float(np.linalg.norm(self.load.object[: self.force_rows])) * done
        at = f" (an object force of {force:.3g} N)" if force > 0 else ""
        raise MethodError(
            f"no stable static equilibrium under the declared load: the path from no load "
            f"ends at {100 * done:.3g} % of it{at}, a limit point (the chain buckles or snaps "
            "through) or more than this stiffness holds",
            field="load",
        )

    def _follow_path(self, max_steps: int) -> tuple[Equilibrium | None, float]:
        """Continuation from the unloaded reference: the equilibrium at the full load, or
        None and the load factor where the path ends (see :meth:`solve`)."""
        done, step = 0.0, 0.125
        z = self.z_ref.copy()
        lam: Vector | None = None
        for _ in range(max_steps):
            target = min(1.0, done + step)
            part = self.scaled(target)
            eq, first = part._newton(z, lam)
            if eq is not None:
                # Newton's own first step is the linear prediction when it started from λ
                predicted = (
                    first
                    if lam is not None and first is not None
                    else part.first_step(z, eq.contact_forces if lam is None else lam)
                )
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
                return eq, done
            step = min(2 * step, 0.25)
        return None, done

    def limit_factor(self, max_steps: int = 400) -> float | None:
        """The load factor s at which the path of stable equilibria from no load ends (a
        limit point: the chain buckles or snaps through), or None when it reaches the full
        load; the critical load is s times the load. Resolved to the continuation's
        smallest step (1e-5 of the load)."""
        if self.load.is_zero and not self.tau_ff.any():
            return None
        eq, done = self._follow_path(max_steps)
        return None if eq is not None else done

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
        """Warnings for contacts that would have to pull (point contacts cannot); a normal
        force within round-off of zero (1e-9 of the largest contact force component, at
        least 1 N) is not a pull."""
        out = []
        tol = 1e-9 * max(1.0, float(np.abs(eq.contact_forces).max(initial=0.0)))
        for c in self.contact_report(eq):
            normal = c["normal_force"]
            if c["contact"] != "rigid" and isinstance(normal, float) and normal < -tol:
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
