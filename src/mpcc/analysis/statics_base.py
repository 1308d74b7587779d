"""What every nonlinear statics of the closed chain shares: :class:`StaticsBase`
(Newton's method on the KKT conditions, stability, the tangent compliance), with the
records it takes and returns (:class:`PlanarLoad`, :class:`Equilibrium`, from
:mod:`mpcc.analysis.statics_records`).

The planar chain is :class:`mpcc.analysis.statics.PlanarStatics`, the spatial one
:class:`mpcc.analysis.spatial_statics.SpatialStatics`; the formulas are in
docs/derivations.md. The path-following load continuation is in
:mod:`mpcc.analysis.path_following`, the contact forces and their report in
:mod:`mpcc.analysis.contact_forces` (both called as methods of :class:`StaticsBase`); the
planar chain reads the robot through :class:`mpcc.analysis.frame_kinematics.FrameKinematics`.
"""

from __future__ import annotations

import copy

import numpy as np

from mpcc.analysis import contact_forces, path_following
from mpcc.analysis.statics_records import Equilibrium, PlanarLoad
from mpcc.errors import MethodError
from mpcc.linalg import RANK_RTOL, null_space, sym
from mpcc.models.system import DualArmSystem
from mpcc.types import Matrix, Tensor3, Vector

__all__ = ["Equilibrium", "PlanarLoad", "StaticsBase"]


class StaticsBase:
    """What every nonlinear statics of the closed chain shares (planar and spatial).

    A subclass defines the coordinates z ``(n,)`` with ``z_ref`` the unloaded reference,
    the constraint c(z) and its Jacobian, the energy gradient (minus the generalized
    applied forces), the geometric part of the tangent stiffness, the point map and the
    contact forces that hold the load at the reference. Newton's method on the KKT
    conditions, the path-following solve, stability, the tangent compliance and the
    contact report are written once, here (the path following in
    :mod:`~mpcc.analysis.path_following`, the contact forces in
    :mod:`~mpcc.analysis.contact_forces`).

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
        component ``load.squeeze`` (N); zero without squeeze
        (:func:`~mpcc.analysis.contact_forces.squeeze_contact_forces`).

        Args:
            G_o: The grasp matrix at the reference ``(L, l)``.
        """
        return contact_forces.squeeze_contact_forces(self, G_o)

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
        return self.newton_with_first_step(z0, lam0, max_iterations=max_iterations, tol=tol)[0]

    def newton_with_first_step(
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
        """The stable equilibrium on the path from the unloaded reference: Newton's method
        from ``z0`` first (when given), else continuation along the load factor
        (:func:`~mpcc.analysis.path_following.solve`).

        Raises:
            MethodError: the path ends before the full load: a limit point (the chain
                buckles or snaps through) or the load exceeds what this stiffness holds.
        """
        return path_following.solve(self, z0, max_steps=max_steps)

    def limit_factor(self, max_steps: int = 400) -> float | None:
        """The load factor s at which the path of stable equilibria from no load ends, or
        None when it reaches the full load (:func:`~mpcc.analysis.path_following.limit_factor`)."""
        return path_following.limit_factor(self, max_steps)

    def contact_report(self, eq: Equilibrium) -> list[contact_forces.ContactEntry]:
        """Per grasp, the arms' force on the object at ``eq``: normal, tangential and
        internal force, the friction it needs and uses
        (:func:`~mpcc.analysis.contact_forces.contact_report`)."""
        return contact_forces.contact_report(self, eq)

    def contact_warnings(self, eq: Equilibrium) -> list[str]:
        """Warnings for contacts that would have to pull
        (:func:`~mpcc.analysis.contact_forces.contact_warnings`)."""
        return contact_forces.contact_warnings(self, eq)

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
