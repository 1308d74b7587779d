r"""Joint damping B_j from the desired damping D* at the controlled points.

The point mobility of a joint damping, :math:`Y = P N (N^T B N)^{-1} N^T P^T` with
B = blkdiag(B_j, 0) (:mod:`mpcc.analysis.impedance`), has the structure of the true
compliance with K_j → B_j. So B_j is ``exact``'s synthesis (:mod:`mpcc.methods.exact`)
with the desired compliance C* replaced by the desired mobility :math:`D^{*-1}`: the closed
form when the points are independent and nl ≤ d (then the realised damping is D*
exactly), the weighted least squares over a positive-definite cone otherwise. The
self-motions that no point sees get the posture damping and the squeeze directions the
internal damping, both the geometric mean of the task damping's eigenvalues
(N·m·s/rad), so B_j is symmetric positive definite and every free motion is damped.

``{ratio: ζ}`` blocks become matrices first (:func:`desired_damping`), from the point's
apparent inertia Λ (:mod:`mpcc.analysis.apparent_inertia`) and its desired stiffness
:math:`K^* = C^{*-1}`.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from mpcc.analysis.apparent_inertia import ApparentInertia
from mpcc.analysis.impedance import PointDamping, inverse, point_damping, ratio_damping
from mpcc.errors import MethodError
from mpcc.linalg import block_diag, sym
from mpcc.methods.base import Problem
from mpcc.methods.exact import ExactMethod
from mpcc.models.system import ChainMatrices
from mpcc.scenario.damping import DampingSpec, damping_matrix, ratio_of
from mpcc.types import Matrix


class DampingSynthesis(NamedTuple):
    """The joint damping synthesised for D* and what it realises.

    Attributes:
        B_j: Joint damping ``(m, m)``, N·m·s/rad, symmetric positive definite.
        D_star: Desired point damping ``(nl, nl)``, N·s/m and N·m·s/rad.
        realised: The mobility and damping B_j realises at the points.
        details: ``exact``'s facts (rank, solver) and the posture and internal damping.
        warnings: What the user must know (D* not realisable).
    """

    B_j: Matrix
    D_star: Matrix
    realised: PointDamping
    details: dict[str, Any]
    warnings: list[str]


def desired_damping(spec: DampingSpec, C_star: Matrix, inertia: ApparentInertia, l: int) -> Matrix:
    """D* ``(nl, nl)``: the blocks of ``spec`` in ``inertia.points`` order, ratio blocks
    from the point's apparent inertia and desired stiffness (block i of C* ``(nl, nl)``)."""
    blocks = []
    for i, name in enumerate(inertia.points):
        block = spec.block(name)
        zeta = ratio_of(block)
        if zeta is None:
            blocks.append(damping_matrix(block, l))
            continue
        Lambda = inertia.Lambda[name]
        if Lambda is None:
            field = "damping.object" if name == "object" else f"damping.virtual_objects.{name}"
            raise MethodError(
                f"ratio needs a point that moves in every direction, and the chain cannot "
                f"move {name} in some (its apparent inertia is infinite there)",
                field=field,
            )
        rows = slice(i * l, (i + 1) * l)
        K_star = inverse(C_star[rows, rows])
        blocks.append(ratio_damping(Lambda, K_star, zeta))
    return block_diag(*blocks)


def synthesize_damping(
    mats: ChainMatrices, D_star: Matrix, weights: tuple[float, ...]
) -> DampingSynthesis:
    """B_j whose point damping is D* ``(nl, nl)`` (``exact`` with C* → D*⁻¹).

    Args:
        mats: The chain's matrices at the posture.
        D_star: Desired point damping, symmetric positive definite.
        weights: Per point the weight of its residual when D* cannot be realised.
    """
    mobility = sym(inverse(D_star))
    syn = ExactMethod().synthesize(Problem(mats, mobility, weights))
    info = dict(syn.details)
    info["posture_damping"] = info.pop("posture_stiffness")
    info["internal_damping"] = info.pop("internal_stiffness")
    if "reason" in info:
        info["reason"] = str(info["reason"]).replace("C*", "D*")
    warnings = [w.replace("C*", "the desired damping D*") for w in syn.warnings]
    return DampingSynthesis(syn.K_j, D_star, point_damping(mats, syn.K_j), info, warnings)
