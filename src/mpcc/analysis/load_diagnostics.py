"""Diagnostics of a declared load before a linear compliance is trusted: how large its
geometric stiffness is against K_j, and which free motions it drives away (``solve``'s
warnings; docs/methods.md §6)."""

from __future__ import annotations

import numpy as np

from mpcc.analysis.motions import motions_from_null_space
from mpcc.analysis.statics_base import StaticsBase
from mpcc.linalg import RANK_RTOL, sym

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
    parts = _reference_stiffness(statics)  # once: the geometric Hessian is costly in 3-D
    ratio = _geometric_ratio(*parts)
    if np.isfinite(ratio) and ratio > GEOMETRIC_WARNING:
        out.append(
            f"{statics.geometric_subject} reaches {100 * ratio:.3g} % of the joint "
            "stiffness along some resisted motion: the response to it is far from linear (the "
            "compliance above holds for small loads only; try --method load-aware)"
        )
    unstable = _destabilised_free_modes(*parts)
    if unstable:
        out.append(
            f"{statics.load_name} has negative geometric stiffness along {unstable} motion(s) "
            "that K_j does not resist: under this load the chain runs away along them"
        )
    return out


def _reference_stiffness(statics: StaticsBase) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At the unloaded reference, in the allowed joint motions: the eigen-decomposition
    (w, V) of Q^T K_j Q and the geometric stiffness T^T K_geo T with the contact forces
    that hold the load there."""
    z = statics.z_ref
    motions, T = motions_from_null_space(
        statics.allowed_motions(z), statics.point_map(z), statics.m
    )
    w, V = np.linalg.eigh(sym(motions.generalized_stiffness(statics.K_j)))
    G_s = sym(T.T @ statics.geometric_hessian(z, statics.reference_contact_forces()) @ T)
    return w, V, G_s


def destabilised_free_modes(statics: StaticsBase) -> int:
    """How many of the motions K_j leaves free the declared load pushes away (negative
    geometric stiffness on them at the reference, with the holding contact forces)."""
    return _destabilised_free_modes(*_reference_stiffness(statics))


def _destabilised_free_modes(w: np.ndarray, V: np.ndarray, G_s: np.ndarray) -> int:
    free = w <= RANK_RTOL * max(float(np.abs(w).max()), 1e-300)
    if not free.any():
        return 0
    g = np.linalg.eigvalsh(sym(V[:, free].T @ G_s @ V[:, free]))
    return int(np.count_nonzero(g < -RANK_RTOL * max(float(np.abs(G_s).max()), 1e-300)))


def geometric_ratio(statics: StaticsBase) -> float:
    r"""How large the declared load's geometric stiffness is against the joint stiffness.

    The largest :math:`|\mu|` with :math:`T^T K_{geo} T\, v = \mu\, Q^T K_j Q\, v` over the
    allowed motions at the unloaded reference, with the contact forces that hold the load
    there (:meth:`StaticsBase.reference_contact_forces`). Motions K_j does not resist
    at all are left out (they are reported as free modes). Above ~0.1 the response to the
    load is not linear.
    """
    return _geometric_ratio(*_reference_stiffness(statics))


def _geometric_ratio(w: np.ndarray, V: np.ndarray, G_s: np.ndarray) -> float:
    resisted = w > RANK_RTOL * max(float(w.max()), 1e-300)
    if not resisted.any():
        return float("inf")
    Wh = V[:, resisted] / np.sqrt(w[resisted])
    return float(np.abs(np.linalg.eigvalsh(sym(Wh.T @ G_s @ Wh))).max())
