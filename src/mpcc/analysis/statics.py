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
from dataclasses import dataclass

import numpy as np

from mpcc.analysis.frame_kinematics import FrameKinematics
from mpcc.analysis.statics_base import PlanarLoad, StaticsBase
from mpcc.errors import ModelError
from mpcc.linalg import block_diag
from mpcc.models.system import DualArmSystem
from mpcc.models.task_space import planar_angle, rot2
from mpcc.types import Matrix, Tensor3, Vector

_XY = np.array([1.0, 1j])
"""[x, y] @ _XY = x + iy."""


@dataclass(frozen=True)
class _ContactGeometry:
    """The kinematics and contact geometry at a stack of b points z (k contacts), from one
    forward-kinematics pass per point. Planar vectors are complex numbers x + iy (a
    rotation by φ is a product with e^{iφ}, S = R(π/2) a product with i).

    Attributes:
        Jc: The tips' linear Jacobians, world axes ``(b, k, m)`` (complex).
        Jw: The tips' angular Jacobians ``(b, k, m)``.
        hess: The tips' kinematic Hessians, world axes ``(b, k, 3, m, m)``.
        rb: e^{i(φ_o + α_k)}, the transmission frames' world rotations ``(b, k)``.
        r: Tip minus contact point, world ``(b, k)``, m (complex).
        Ro_s: R(φ_o) s_k, the contact points relative to the object's origin ``(b, k)``, m.
        phi: The tips' world angles ``(b, k)``, rad.
        J_vo: The virtual objects' Jacobians in their own frames ``(b, v, 3, m)``.
        hess_loaded: The loaded virtual objects' kinematic Hessians, world axes
            ``(b, u, 3, m, m)``.
    """

    Jc: Tensor3
    Jw: Tensor3
    hess: np.ndarray
    rb: Matrix
    r: Matrix
    Ro_s: Matrix
    phi: Matrix
    J_vo: np.ndarray
    hess_loaded: np.ndarray


class PlanarStatics(StaticsBase):
    """The loaded closed chain of a planar :class:`DualArmSystem`.

    Args:
        system: The system; its object pose and ``q_ref`` define the reference.
        q_ref: Commanded posture θ_r ``(m,)``, rad (the closed, unloaded posture).
        K_j: Joint stiffness ``(m, m)``, N·m/rad.
        load: The external load and squeeze.
        kinematics: The :class:`FrameKinematics` to read the robot through (the robot's
            shared one if None).
    """

    stacked = True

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
        self.kinematics = kinematics if kinematics is not None else FrameKinematics.of(self.robot)
        self.q_ref = np.asarray(q_ref, dtype=float)
        self.K_j = np.asarray(K_j, dtype=float)
        self.m = self.robot.n_joints
        pose = system.object_pose
        self.z_ref = np.concatenate(
            [self.q_ref, pose.translation[:2], [planar_angle(pose.rotation)]]
        )
        grasps = system.grasps
        self._tips = tuple(self.robot.arms[g.arm].tip for g in grasps)
        self._vo_frames = tuple(v.frame for v in system.virtual_objects)
        # planar vectors as complex numbers x + iy: the contact points (object frame), the
        # transmission frames' rotations on the object e^{iα_k}
        self._s = np.array([complex(*g.point[:2]) for g in grasps])
        self._ea = np.exp(1j * np.array([planar_angle(g.placement.rotation) for g in grasps]))
        tip_angles = [
            planar_angle(self.robot.placement(self.q_ref, t).rotation) for t in self._tips
        ]
        self._phi0 = np.array(tip_angles) - self.z_ref[-1]
        self._ds = np.conj(self._ea) * 1j * self._s  # R(α_k)ᵀ S s_k: part of ∂e_k/∂φ_o
        # H = blkdiag(H_k) (L, 3k) applied to [x, y, angle] per contact: H e = Re(Hc e_xy) + Ha e_φ
        H = block_diag(*[g.contact.H for g in grasps]).reshape(-1, len(grasps), 3)
        self._Hc, self._Ha = H[:, :, 0] - 1j * H[:, :, 1], np.ascontiguousarray(H[:, :, 2])
        self._geometry_at: tuple[bytes, _ContactGeometry] | None = None
        self._set_load(load)

    def _set_load(self, load: PlanarLoad) -> None:
        """The load and what depends on it: the loaded virtual objects, τ_ff."""
        self._load = load
        loaded = [v for v in self.system.virtual_objects if v.name in load.virtual_objects]
        self._loaded_frames = tuple(v.frame for v in loaded)
        self._loaded_wrenches = np.array([load.virtual_objects[v.name] for v in loaded])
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

    def _geometry(self, Z: Matrix) -> _ContactGeometry:
        """The kinematics and contacts' geometry at the rows of ``Z`` ``(b, m + 3)`` (kept
        for one Z)."""
        key = Z.tobytes()
        if self._geometry_at is not None and self._geometry_at[0] == key:
            return self._geometry_at[1]
        m, k = self.m, len(self._tips)
        # the tips, and the loaded virtual objects (their Hessians for K_geo)
        Ta, Ja, dJ, J_vo = self.kinematics.postures(
            Z[:, :m], self._tips + self._loaded_frames, self._vo_frames
        )
        Ta, Ja, dJ, dJ_loaded = Ta[:, :k], Ja[:, :k], dJ[:, :k], dJ[:, k:]
        eo = np.exp(1j * Z[:, -1:])  # e^{iφ_o} (b, 1)
        Ro_s = eo * self._s
        geo = _ContactGeometry(
            Jc=_XY @ Ja[:, :, :2],
            Jw=Ja[:, :, 2],
            hess=dJ,
            rb=eo * self._ea,
            r=Ta[:, :, :2, 3] @ _XY - (Z[:, m : m + 2] @ _XY)[:, None] - Ro_s,
            Ro_s=Ro_s,
            phi=np.arctan2(Ta[:, :, 1, 0], Ta[:, :, 0, 0]),
            J_vo=J_vo,
            hess_loaded=dJ_loaded,
        )
        self._geometry_at = (key, geo)
        return geo

    def constraint(self, z: Vector) -> Vector:
        """c(z) ``(L,)``: transmitted components of fingertip-minus-contact motion."""
        return np.asarray(self.constraints(z[None])[0])

    def constraints(self, Z: Matrix) -> Matrix:
        """c at each row of ``Z`` ``(b, m + 3)``: ``(b, L)``."""
        geo = self._geometry(Z)
        d = np.conj(geo.rb) * geo.r  # R(φ_o + α_k)ᵀ r_k
        angle = (geo.phi - Z[:, -1:] - self._phi0 + np.pi) % (2 * np.pi) - np.pi
        return np.asarray((d @ self._Hc.T).real + angle @ self._Ha.T)

    def constraint_jacobian(self, z: Vector) -> Matrix:
        """∂c/∂z ``(L, m + 3)``."""
        return np.asarray(self.constraint_jacobians(z[None])[0])

    def constraint_jacobians(self, Z: Matrix) -> Tensor3:
        """∂c/∂z at each row of ``Z`` ``(b, m + 3)``: ``(b, L, m + 3)``."""
        m, geo = self.m, self._geometry(Z)
        # the linear rows Rbᵀ ∂r/∂z = Rbᵀ [J, -1, -i, -i r] (∂Rbᵀ/∂φ_o r = Sᵀ Rbᵀ r), minus
        # R(α)ᵀ S s from the contact point; the angular rows [J_φ, 0, 0, -1]
        lin = np.empty((*geo.r.shape, m + 3), dtype=complex)
        lin[:, :, :m] = geo.Jc
        lin[:, :, m : m + 2] = _XY * -1.0
        lin[:, :, -1] = -1j * geo.r
        lin *= np.conj(geo.rb)[:, :, None]
        lin[:, :, -1] -= self._ds
        C = (self._Hc @ lin).real
        C[:, :, :m] += self._Ha @ geo.Jw
        C[:, :, -1] -= self._Ha.sum(axis=1)
        return np.asarray(C)

    def energy_gradient(self, z: Vector) -> Vector:
        """∇V ``(m + 3,)``."""
        q = z[: self.m]
        g = np.zeros(self.m + 3)
        g[: self.m] = self.K_j @ (q - self.q_ref) - self.tau_ff
        if self._loaded_frames:
            J = self.kinematics.jacobians(q, self._loaded_frames, "local_world_aligned")
            g[: self.m] -= np.einsum("vaj,va->j", J, self._loaded_wrenches)
        g[self.m :] = -self.load.object
        return g

    def geometric_hessian(self, z: Vector, lam: Vector) -> Matrix:
        """The load- and contact-force-dependent part of ∇²L ``(m + 3, m + 3)``."""
        return np.asarray(self.geometric_hessians(z[None], lam)[0])

    def geometric_hessians(self, Z: Matrix, lam: Vector) -> Tensor3:
        """:meth:`geometric_hessian` at each row of ``Z`` ``(b, m + 3)`` with the contact
        forces λ ``(L,)``, or ``(b, L)`` one per row (Z may then be one row for all):
        ``(b, m + 3, m + 3)``."""
        m, geo = self.m, self._geometry(Z)
        mu = lam @ np.conj(self._Hc)  # each contact's linear force, transmission axes
        nu = geo.rb * mu  # ... in world axes (b, k)
        b = len(nu)
        Hs = np.zeros((b, m + 3, m + 3))
        if self._loaded_frames:
            # models.geometric.wrench_hessian, stacked over the points and the loaded frames
            Hs[:, :m, :m] -= np.einsum("va,bvaji->bji", self._loaded_wrenches, geo.hess_loaded)
        w = np.empty((*nu.shape, 3))  # [ν_k; μ_φ,k], the wrench at tip k
        w[:, :, 0], w[:, :, 1], w[:, :, 2] = nu.real, nu.imag, lam @ self._Ha
        dJ = geo.hess.reshape(len(Z), w[0].size, -1)  # (b, 3k, m²)
        Hs[:, :m, :m] += (w.reshape(b, 1, -1) @ dJ).reshape(b, m, m)
        dnu = 1j * nu  # ∂ν_k/∂φ_o
        border = np.empty((b, m + 3))  # ∂²L/∂φ_o∂z
        border[:, :m] = (dnu[:, None] @ np.conj(geo.Jc))[:, 0].real  # Σ_k J_kᵀ ∂ν_k/∂φ_o
        sdnu = dnu.sum(axis=1)
        border[:, m], border[:, m + 1] = -sdnu.real, -sdnu.imag
        # Σ_k ν_k·(R s_k − r_k) − 2 ∂ν_k/∂φ_o·(S R s_k) = −Σ_k ν_k·(r_k + R s_k)
        border[:, -1] = -(np.conj(nu) * (geo.r + geo.Ro_s)).real.sum(axis=1)
        Hs[:, :, -1] += border
        Hs[:, -1, :-1] += border[:, :-1]
        return Hs

    # -- solving ----------------------------------------------------------------------------
    def scaled(self, factor: float) -> PlanarStatics:
        """The same chain under ``factor`` times the load (for continuation)."""
        load = PlanarLoad(
            self.load.object * factor,
            {k: w * factor for k, w in self.load.virtual_objects.items()},
            self.load.squeeze * factor,
        )
        out = copy.copy(self)  # the chain, its kinematics and caches are the same
        out._set_load(load)
        return out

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
        return np.asarray(self.point_maps(z[None])[0])

    def point_maps(self, Z: Matrix) -> Tensor3:
        """P at each row of ``Z`` ``(b, m + 3)``: ``(b, nl, m + 3)``."""
        m, nvo, b = self.m, len(self._vo_frames), Z.shape[0]
        P = np.zeros((b, 3 * nvo + 3, m + 3))
        if nvo:
            P[:, : 3 * nvo, :m] = self._geometry(Z).J_vo.reshape(b, -1, m)
        c, s = np.cos(Z[:, -1]), np.sin(Z[:, -1])
        P[:, -3, m], P[:, -3, m + 1] = c, s  # R(φ_o)ᵀ
        P[:, -2, m], P[:, -2, m + 1] = -s, c
        P[:, -1, -1] = 1.0
        return P


__all__ = ["PlanarStatics"]
