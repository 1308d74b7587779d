r"""A grasp-force problem: the contacts, their friction, the grasp map, and the settings.

The object is in equilibrium under the stacked contact forces
:math:`f = (f_1, \dots, f_n) \in \mathbb{R}^{L}`, :math:`L = \sum_k l_{ck}`, and the load
wrench :math:`w \in \mathbb{R}^{l}` (everything else acting on the object, gravity
included) when :math:`G f + w = 0`, with :math:`G \in \mathbb{R}^{l \times L}` the grasp
map (in mpcc's models, :math:`G = G_o^T`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from mpcc.analysis.grasp_force.layout import ContactLayout
from mpcc.errors import ModelError
from mpcc.linalg import RANK_RTOL, numerical_rank
from mpcc.types import Matrix, Vector

OBJECTIVES = ("normal_sum", "internal_norm")
"""``normal_sum``: the least squeeze, :math:`\\sum_k f_{n,k}`; ``internal_norm``: the least
internal force in the least-squares sense, :math:`\\|f_{int}\\|_2^2`."""


@dataclass(frozen=True)
class GraspForceSettings:
    """How much of the friction a grasp may use, and how hard each contact must press.

    Attributes:
        max_friction_usage: u ∈ (0, 1]: every contact stays inside its friction cone
            scaled by u (``|f_t| ≤ u μ f_n``), the margin against slip.
        min_normal_force: f_min ≥ 0, N: every unilateral contact presses at least this
            hard. The default 1 N keeps a contact closed against force errors of a few
            tenths of a newton (a fingertip force sensor's resolution, joint-torque
            ripple) and makes the optimum unique where friction alone would let a contact
            go slack.
        objective: One of :data:`OBJECTIVES`.
    """

    max_friction_usage: float = 0.8
    min_normal_force: float = 1.0
    objective: str = "normal_sum"

    def __post_init__(self) -> None:
        u, fmin = self.max_friction_usage, self.min_normal_force
        if not (np.isfinite(u) and 0.0 < u <= 1.0):
            raise ModelError(f"must be in (0, 1], got {u}", field="max_friction_usage")
        if not (np.isfinite(fmin) and fmin >= 0.0):
            raise ModelError(f"must be a finite force ≥ 0 N, got {fmin}", field="min_normal_force")
        if self.objective not in OBJECTIVES:
            raise ModelError(
                f"unknown objective {self.objective!r}; objectives are {', '.join(OBJECTIVES)}",
                field="objective",
            )


@dataclass(frozen=True)
class GraspForceProblem:
    """The contacts and the grasp map (build it with :func:`grasp_problem`).

    Attributes:
        layouts: Per contact, its :class:`ContactLayout`.
        friction: μ per contact ``(n,)`` (unused for frictionless and rigid contacts).
        torsion: γ per contact ``(n,)``, m (used by soft fingers only).
        G: Grasp map ``(l, L)``: stacked contact forces → the wrench on the object.
        names: Per contact, the name used in messages (``"grasps[0]"``).
    """

    layouts: tuple[ContactLayout, ...]
    friction: Vector
    torsion: Vector
    G: Matrix
    names: tuple[str, ...]
    offsets: tuple[int, ...] = field(init=False)

    def __post_init__(self) -> None:
        starts = np.cumsum([0, *(c.size for c in self.layouts)])
        object.__setattr__(self, "offsets", tuple(int(s) for s in starts))

    def rows(self, k: int) -> slice:
        """The slice of contact ``k``'s components in the stacked force."""
        return slice(self.offsets[k], self.offsets[k + 1])


def grasp_problem(
    layouts: list[ContactLayout] | tuple[ContactLayout, ...],
    G: Matrix,
    friction: Vector | list[float],
    torsion: Vector | list[float] | None = None,
    names: list[str] | tuple[str, ...] | None = None,
) -> GraspForceProblem:
    """Check and assemble a :class:`GraspForceProblem`.

    Raises:
        ModelError: the sizes disagree, or a friction coefficient a contact needs is not
            a finite positive number (the field names the contact).
    """
    n = len(layouts)
    names = tuple(names) if names is not None else tuple(f"contact {k}" for k in range(n))
    mu = np.asarray(friction, dtype=float).reshape(-1)
    gam = np.zeros(n) if torsion is None else np.asarray(torsion, dtype=float).reshape(-1)
    G = np.asarray(G, dtype=float)
    L = sum(c.size for c in layouts)
    if len(names) != n or mu.size != n or gam.size != n:
        raise ModelError(f"{n} contacts need {n} names, μ and γ", field="contacts")
    if G.ndim != 2 or G.shape[1] != L or G.shape[0] not in (3, 6) or not np.isfinite(G).all():
        raise ModelError(f"must be a finite (3 or 6, {L}) matrix, got {G.shape}", field="G")
    for k, c in enumerate(layouts):
        if c.tangential and not (np.isfinite(mu[k]) and mu[k] > 0.0):
            raise ModelError(
                f"friction μ must be > 0 for a {c.kind} contact (use frictionless for "
                f"μ = 0), got {mu[k]}",
                field=f"{names[k]}.friction",
            )
        if c.torsion >= 0 and not (np.isfinite(gam[k]) and gam[k] > 0.0):
            raise ModelError(
                f"the torsional coefficient (m) must be > 0 for a soft finger, got {gam[k]}",
                field=f"{names[k]}.torsional_friction",
            )
    return GraspForceProblem(tuple(layouts), mu, gam, G, names)


class Decomposition(NamedTuple):
    """:math:`f = G^+(-w) + E z`.

    Attributes:
        G_pinv: :math:`G^+` ``(L, l)``.
        E: Orthonormal basis of the null space of G, the internal forces ``(L, d)``.
        rank: rank G (l for a grasp that can balance every load).
    """

    G_pinv: Matrix
    E: Matrix
    rank: int


def decompose(G: Matrix, rtol: float = RANK_RTOL) -> Decomposition:
    """The load-balancing and internal parts of the contact forces, from one SVD of G
    (singular values below ``rtol`` times the largest count as zero)."""
    u, s, vt = np.linalg.svd(G, full_matrices=True)
    r = numerical_rank(s, rtol)
    G_pinv = (vt[:r].T / s[:r]) @ u[:, :r].T
    return Decomposition(G_pinv, vt[r:].T.copy(), r)


def load_part(problem: GraspForceProblem, dec: Decomposition, w: Vector) -> Vector:
    """:math:`G^+(-w)` ``(L,)``, after checking that the contacts can balance ``w``.

    Raises:
        ModelError: ``w`` has a component outside the range of G (e.g. a moment about the
            line through two point contacts).
    """
    w = np.asarray(w, dtype=float)
    if w.shape != (problem.G.shape[0],) or not np.isfinite(w).all():
        raise ModelError(f"must be a finite ({problem.G.shape[0]},) wrench, got {w}", field="load")
    f = dec.G_pinv @ (-w)
    miss = problem.G @ f + w
    if np.linalg.norm(miss) > 1e-9 * max(1.0, float(np.linalg.norm(w))):
        raise ModelError(
            f"the contacts cannot balance this load at any force (rank G = {dec.rank} < "
            f"{w.size}; unbalanced wrench {np.round(miss, 6).tolist()})",
            field="load",
        )
    return np.asarray(f)


class ContactQuantities(NamedTuple):
    """Per contact ``(n,)``: normal force (N, pressing positive; NaN for rigid), the
    tangential force's magnitude (N), the moment about the normal (N m), and the friction
    usage :math:`\\|(f_t/\\mu, m_n/\\gamma)\\| / f_n` (0 for frictionless, NaN for rigid,
    inf for a frictional contact that does not press)."""

    normal: Vector
    tangential: Vector
    torsion: Vector
    usage: Vector


def friction_rows(problem: GraspForceProblem, k: int) -> tuple[list[int], Vector]:
    """Contact ``k``'s friction components (indices into its force) and their
    coefficients: :math:`v = f_k[\\text{idx}] / \\text{scale} = (f_t/\\mu, m_n/\\gamma)`,
    the vector whose norm the cone bounds by :math:`f_n` (empty without friction)."""
    c = problem.layouts[k]
    idx = [*c.tangential, *([c.torsion] if c.torsion >= 0 else [])]
    scale = [problem.friction[k]] * len(c.tangential) + [problem.torsion[k]] * (c.torsion >= 0)
    return idx, np.asarray(scale, dtype=float)


def contact_quantities(problem: GraspForceProblem, f: Vector) -> ContactQuantities:
    """The :class:`ContactQuantities` of the stacked contact force ``f`` ``(L,)``."""
    n = len(problem.layouts)
    out = np.full((4, n), np.nan)
    for k, c in enumerate(problem.layouts):
        fk = f[problem.rows(k)]
        if not c.has_cone:
            continue
        fn = fk[c.normal]
        idx, scale = friction_rows(problem, k)
        norm_v = float(np.linalg.norm(fk[idx] / scale))
        usage = 0.0 if norm_v == 0.0 else (norm_v / fn if fn > 0 else np.inf)
        ft = fk[list(c.tangential)]
        out[:, k] = fn, np.linalg.norm(ft), fk[c.torsion] if c.torsion >= 0 else 0.0, usage
    return ContactQuantities(*out)
