r"""The geometric stiffness of the spatial closed chain in closed form.

:math:`K_{geo}(z, \lambda) = \partial(C_z^T\lambda - Q(z))/\partial z` ``(m + 6, m + 6)`` of
:class:`mpcc.analysis.spatial_statics.SpatialStatics`, differentiated term by term from
its ``constraint_jacobian`` and ``applied_forces`` (coordinates :math:`z = [\theta;\ p_o;\
\phi]`, rad, m, rad). Per contact k, with :math:`\mu = H_k^T\lambda_k = [\mu_f; \mu_m]`
(N; N·m, transmission axes), its generalized force is

.. math:: C_k^T\lambda_k = \begin{bmatrix} J_v^T f + J_\omega^T n \\ -f \\
   -J_r(\phi)^T R_o^T (r\times f + n)\end{bmatrix},\qquad f = R_{tr}\mu_f,\quad
   n = R_{tr}\,\mathrm{Jlog_3}(E)\,\mu_m,

with :math:`J_v, J_\omega` the tip's world-aligned Jacobian, :math:`r = p_{tip} - p_o`,
:math:`R_{tr} = R_o\,{}^oR_{tr}` and :math:`E = R_{tr}^T R_{tip} R_0^T`. Its derivative
uses the tip's kinematic Hessian (Pinocchio, world-aligned), the object's world rotation
increment :math:`\epsilon = R_o J_r(\phi)\,\delta\phi`, the relative rotation's
right increment :math:`E^T R_{tr}^T(J_\omega\delta\theta - \epsilon)`, and the derivatives
of :math:`J_r(\phi)` and :math:`\mathrm{Jlog_3}(\mathrm{Exp}\,\omega) = J_r(\omega)^{-1}`
(:func:`so3_jacobian_derivative`). The loads add their Jacobians' Hessians and the
derivative of :math:`J_r(\phi)R_{o,ref}^T\mu_o`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from mpcc.analysis.frame_kinematics import FrameKinematics
from mpcc.models.geometric import wrench_hessian
from mpcc.types import Matrix, Vector

if TYPE_CHECKING:
    from mpcc.analysis.spatial_statics import SpatialStatics

_SERIES_JR = 1e-2
"""Below this angle (rad) the coefficients of J_r use their Taylor series."""
_SERIES_JR_INV = 1e-1
"""Below this angle (rad) the coefficients of J_r⁻¹ use their Taylor series (the closed
form loses ~eps/θ⁴)."""


def skew(v: Vector) -> Matrix:
    """[v]× ``(3, 3)``: [v]× u = v × u."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def so3_jacobian_derivative(
    w: Vector, mu: Vector, *, inverse: bool = False, transpose: bool = False
) -> Matrix:
    r"""∂(A(w) μ)/∂w ``(3, 3)`` for A the right Jacobian of SO(3) or its inverse.

    :math:`A(w) = I + \alpha(\theta)[w] + \beta(\theta)[w]^2`, θ = |w|: ``pin.Jexp3(w)``
    (:math:`J_r`), or with ``inverse`` ``pin.Jlog3(pin.exp3(w))`` (:math:`J_r^{-1}`);
    ``transpose`` takes :math:`A^T` (α → −α).

    Args:
        w: Rotation vector ``(3,)``, rad.
        mu: The vector A multiplies ``(3,)`` (any unit).
        inverse: Differentiate :math:`J_r^{-1}` instead of :math:`J_r`.
        transpose: Differentiate the transpose.

    Returns:
        D ``(3, 3)`` with ``D[:, i]`` = ∂(A μ)/∂w_i (mu's unit per rad).
    """
    t = float(np.linalg.norm(w))
    t2 = t * t
    if inverse:
        alpha, da = 0.5, 0.0
        if t < _SERIES_JR_INV:
            beta = 1 / 12 + t2 / 720 + t2 * t2 / 30240
            db = 1 / 360 + t2 / 7560 + t2 * t2 / 201600
        else:
            s, c = np.sin(t), np.cos(t)
            beta = 1 / t2 - (1 + c) / (2 * t * s)
            db = -2 / t2**2 + (t + s) / (2 * t2 * t * (1 - c))
    elif t < _SERIES_JR:
        alpha, da = -0.5 + t2 / 24, 1 / 12 - t2 / 180
        beta, db = 1 / 6 - t2 / 120, -1 / 60 + t2 / 1260
    else:
        s, c = np.sin(t), np.cos(t)
        alpha, da = -(1 - c) / t2, (2 * (1 - c) - t * s) / t2**2
        beta, db = (t - s) / (t2 * t), (t * (1 - c) - 3 * (t - s)) / (t2 * t2 * t)
    if transpose:
        alpha, da = -alpha, -da
    u = np.cross(w, mu)  # [w] μ
    v = np.cross(w, u)  # [w]² μ
    W, M = skew(w), skew(mu)
    # ∂/∂w of α[w]μ + β[w]²μ; da, db are α'(θ)/θ and β'(θ)/θ
    return np.asarray(
        da * np.outer(u, w) - alpha * M + db * np.outer(v, w) - beta * (skew(u) + W @ M)
    )


def geometric_hessian(statics: SpatialStatics, z: Vector, lam: Vector) -> Matrix:
    """K_geo ``(m + 6, m + 6)`` = ∂(C_zᵀλ − Q)/∂z in closed form (N·m/rad, mixed).

    Args:
        statics: The chain.
        z: [θ; p_o; φ] ``(m + 6,)``, rad, m, rad.
        lam: Contact forces ``(L,)`` (N; N·m), the rows of the constraint.

    Returns:
        The Jacobian of the constraint and load forces at ``z``; not symmetric when a
        moment is declared.
    """
    st = statics
    m = st.m
    n = m + 6
    z = np.asarray(z, dtype=float)
    lam = np.asarray(lam, dtype=float)
    q, p_o, phi = z[:m], z[m : m + 3], z[-3:]
    R_o = st.object_rotation(z)
    Jr = np.asarray(pin.Jexp3(phi))
    fk = FrameKinematics.of(st.robot)
    tips = tuple(c[0] for c in st._contacts)
    T = fk.placements(q, tips)
    J = fk.jacobians(q, tips, "local_world_aligned")
    H = fk.jacobian_derivatives(q, tips, "local_world_aligned")
    K = np.zeros((n, n))
    eps = np.zeros((3, n))  # δz → the object's world rotation increment
    eps[:, -3:] = R_o @ Jr
    moment = np.zeros(3)  # Σ r × f + n, world axes
    d_moment = np.zeros((3, n))  # its derivative plus [moment] ε
    row = 0
    for k, contact in enumerate(st._contacts):
        Hk = contact[3]
        mu = Hk.T @ lam[row : row + len(Hk)]
        row += len(Hk)
        m_w, d_m = _contact_terms(K, m, contact, mu, (R_o, p_o, eps), (T[k], J[k], H[k]))
        moment += m_w
        d_moment += d_m + skew(m_w) @ eps
    K[-3:] -= Jr.T @ R_o.T @ d_moment
    K[-3:, -3:] -= so3_jacobian_derivative(phi, R_o.T @ moment, transpose=True)
    _subtract_loads(K, st, fk, q, phi)
    return K


def _contact_terms(
    K: Matrix,
    m: int,
    contact: Any,
    mu: Vector,
    obj: tuple[Matrix, Vector, Matrix],
    tip: tuple[Matrix, Matrix, Any],
) -> tuple[Vector, Matrix]:
    """Adds one contact's terms to the joint and object-position rows of ``K`` and returns
    its moment about the object's origin (world axes) and that moment's derivative.

    Args:
        K: The Hessian being assembled ``(m + 6, m + 6)``, changed in place.
        m: The number of joints.
        contact: The statics' contact record (its transmission rotation, rows, R0).
        mu: The contact's wrench in its transmission frame ``(6,)``, N and N·m.
        obj: R_o, p_o and ε (δz → the object's world rotation increment, ``(3, m + 6)``).
        tip: The tip's placement ``(4, 4)``, Jacobian ``(6, m)`` and its derivative.
    """
    _, _, R_otr, _, _, R0 = contact
    R_o, p_o, eps = obj
    Tk, Jk, Hk = tip
    R_tr = R_o @ R_otr
    r = Tk[:3, 3] - p_o
    E = R_tr.T @ Tk[:3, :3] @ R0.T
    Jlog = np.asarray(pin.Jlog3(E))
    f = R_tr @ mu[:3]
    n_w = R_tr @ (Jlog @ mu[3:])
    Jv, Jw = Jk[:3], Jk[3:]
    eta = -eps.copy()
    eta[:, :m] += Jw
    d_nu = so3_jacobian_derivative(pin.log3(E), mu[3:], inverse=True) @ Jlog @ E.T @ R_tr.T @ eta
    d_f = -skew(f) @ eps
    d_n = -skew(n_w) @ eps + R_tr @ d_nu
    d_r = np.zeros_like(eps)  # δz → δr (r = p_tip − p_o)
    d_r[:, m : m + 3] = -np.eye(3)
    d_r[:, :m] += Jv
    K[:m, :m] += wrench_hessian(f, Hk[:3]) + wrench_hessian(n_w, Hk[3:])
    K[:m] += Jv.T @ d_f + Jw.T @ d_n
    K[m : m + 3] += skew(f) @ eps
    return np.cross(r, f) + n_w, -skew(f) @ d_r + skew(r) @ d_f + d_n


def _subtract_loads(
    K: Matrix, st: SpatialStatics, fk: FrameKinematics, q: Vector, phi: Vector
) -> None:
    """−∂Q/∂z of the declared loads: the virtual objects' wrenches and the object's moment."""
    m = st.m
    loaded = [
        (v.frame, st.load.virtual_objects[v.name])
        for v in st.system.virtual_objects
        if v.name in st.load.virtual_objects
    ]
    if loaded:
        Hv = fk.jacobian_derivatives(q, tuple(f for f, _ in loaded), "local_world_aligned")
        for i, (_, w) in enumerate(loaded):
            K[:m, :m] -= wrench_hessian(w, Hv[i])
    mu_o = np.asarray(st.load.object, dtype=float)[3:]
    if np.any(mu_o):
        K[-3:, -3:] -= so3_jacobian_derivative(phi, st.R_ref.T @ mu_o)
