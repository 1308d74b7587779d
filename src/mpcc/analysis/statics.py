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

import numpy as np

from mpcc.analysis.statics_base import FrameKinematics, PlanarLoad, StaticsBase
from mpcc.errors import ModelError
from mpcc.models.system import DualArmSystem
from mpcc.models.task_space import planar_angle, rot2
from mpcc.types import Matrix, Vector

_S = np.array([[0.0, -1.0], [1.0, 0.0]])


class PlanarStatics(StaticsBase):
    """The loaded closed chain of a planar :class:`DualArmSystem`.

    Args:
        system: The system; its object pose and ``q_ref`` define the reference.
        q_ref: Commanded posture θ_r ``(m,)``, rad (the closed, unloaded posture).
        K_j: Joint stiffness ``(m, m)``, N·m/rad.
        load: The external load and squeeze.
        kinematics: The robot's :class:`FrameKinematics` to share (a new one if None).
    """

    def __init__(
        self,
        system: DualArmSystem,
        q_ref: Vector,
        K_j: Matrix,
        load: PlanarLoad,
        kinematics: FrameKinematics | None = None,
    ) -> None:
        if system.task.dim != 3:
            raise ModelError("load-aware statics are planar only so far", field="kind")
        self.system = system
        self.robot = system.robot
        self.kinematics = kinematics if kinematics is not None else FrameKinematics(self.robot)
        self.q_ref = np.asarray(q_ref, dtype=float)
        self.K_j = np.asarray(K_j, dtype=float)
        self._load = load
        self.m = self.robot.n_joints
        pose = system.object_pose
        self.z_ref = np.concatenate(
            [self.q_ref, pose.translation[:2], [planar_angle(pose.rotation)]]
        )
        self._contacts = []
        for g in system.grasps:
            tip = self.robot.arms[g.arm].tip
            phi_tip = planar_angle(self.robot.placement(self.q_ref, tip).rotation)
            self._contacts.append(
                (
                    g,
                    tip,
                    g.point[:2],
                    planar_angle(g.placement.rotation),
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
        r"""τ_ff = β_oᵀ f_sq (:meth:`~StaticsBase.squeeze_contact_forces`); zero without squeeze."""
        if self.load.squeeze == 0.0:
            return np.zeros(self.m)
        mats = self.system.matrices(self.q_ref)
        return mats.beta_o.T @ self.squeeze_contact_forces(mats.G_o)

    def constraint(self, z: Vector) -> Vector:
        """c(z) ``(L,)``: transmitted components of fingertip-minus-contact motion."""
        q, p_o, phi_o = z[: self.m], z[-3:-1], z[-1]
        R_o = rot2(phi_o)
        rows = []
        for g, tip, s, alpha, phi0 in self._contacts:
            R, p = self.kinematics.placement(q, tip)
            r = p[:2] - p_o - R_o @ s
            e = np.concatenate([rot2(phi_o + alpha).T @ r, [planar_angle(R) - phi_o - phi0]])
            e[2] = (e[2] + np.pi) % (2 * np.pi) - np.pi
            rows.append(g.contact.H @ e)
        return np.concatenate(rows)

    def constraint_jacobian(self, z: Vector) -> Matrix:
        """∂c/∂z ``(L, m + 3)``."""
        q, p_o, phi_o = z[: self.m], z[-3:-1], z[-1]
        kin, R_o = self.kinematics, rot2(phi_o)
        rows = []
        for g, tip, s, alpha, _ in self._contacts:
            J = kin.jacobian(q, tip, "local_world_aligned")
            Rb = rot2(phi_o + alpha)
            r = kin.placement(q, tip)[1][:2] - p_o - R_o @ s
            de = np.zeros((3, self.m + 3))
            de[:2, : self.m] = Rb.T @ J[:2]
            de[2, : self.m] = J[2]
            de[:2, self.m : self.m + 2] = -Rb.T
            de[:2, -1] = _S.T @ Rb.T @ r - rot2(alpha).T @ _S @ s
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
                g[: self.m] -= self.kinematics.jacobian(q, v.frame, "local_world_aligned").T @ w
        g[self.m :] = -self.load.object
        return g

    def geometric_hessian(self, z: Vector, lam: Vector) -> Matrix:
        """The load- and contact-force-dependent part of ∇²L ``(m + 3, m + 3)``."""
        m, kin = self.m, self.kinematics
        q, p_o, phi_o = z[:m], z[-3:-1], z[-1]
        R_o = rot2(phi_o)
        Hs = np.zeros((m + 3, m + 3))
        for v in self.system.virtual_objects:
            w = self.load.virtual_objects.get(v.name)
            if w is not None:
                Hs[:m, :m] -= _geometric_stiffness(kin, q, v.frame, w)
        start = 0
        for g, tip, s, alpha, _ in self._contacts:
            n = g.contact.n_transmitted
            mu = g.contact.H.T @ lam[start : start + n]
            start += n
            mu_lin, mu_ang = mu[:2], mu[2]
            Rb = rot2(phi_o + alpha)
            nu = Rb @ mu_lin  # world force of the linear rows
            dnu = Rb @ _S @ mu_lin  # ∂ν/∂φ_o
            J = kin.jacobian(q, tip, "local_world_aligned")
            Ro_s = R_o @ s
            r = kin.placement(q, tip)[1][:2] - p_o - Ro_s
            Hs[:m, :m] += _geometric_stiffness(kin, q, tip, np.r_[nu, mu_ang])
            cross = J[:2].T @ dnu
            Hs[:m, -1] += cross
            Hs[-1, :m] += cross
            Hs[m : m + 2, -1] -= dnu
            Hs[-1, m : m + 2] -= dnu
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
        return PlanarStatics(self.system, self.q_ref, self.K_j, load, self.kinematics)

    def displacements(self, z: Vector) -> dict[str, Vector]:
        """Each controlled body's displacement from the reference to ``z``: virtual objects
        in their own frame at the reference, the object in world axes; [dx, dy, dphi]."""
        out: dict[str, Vector] = {}
        q0, q1 = self.z_ref[: self.m], z[: self.m]
        for v in self.system.virtual_objects:
            T0, T1 = self.robot.placement(q0, v.frame), self.robot.placement(q1, v.frame)
            a0, a1 = planar_angle(T0.rotation), planar_angle(T1.rotation)
            d = rot2(a0).T @ (T1.translation[:2] - T0.translation[:2])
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
            J = self.kinematics.jacobian(q, v.frame, "local")
            rows.append(np.hstack([J, np.zeros((3, 3))]))
        obj = np.zeros((3, self.m + 3))
        obj[:2, self.m : self.m + 2] = rot2(phi_o).T
        obj[2, -1] = 1.0
        rows.append(obj)
        return np.vstack(rows)


def _geometric_stiffness(kin: FrameKinematics, q: Vector, frame: str, wrench: Vector) -> Matrix:
    """:func:`mpcc.models.geometric.geometric_stiffness` ``(m, m)`` (N·m/rad) from the
    kinematic Hessian in ``kin``."""
    dJ = kin.jacobian_derivative(q, frame, "local_world_aligned")
    return np.asarray(np.einsum("a,aji->ji", np.asarray(wrench, dtype=float), dJ))


__all__ = ["PlanarStatics"]
