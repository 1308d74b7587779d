r"""The scenario's ``damping`` key: the desired damping D* at every controlled point.

It has the shape of ``compliance``: ``object`` and ``virtual_objects`` (one block per
virtual object), each block either l numbers (a diagonal) or an l×l symmetric positive
definite matrix, N·s/m on translations and N·m·s/rad on rotations, or ``{ratio: ζ}``:

.. math:: D^* = 2\zeta\,\Lambda^{1/2}\big(\Lambda^{-1/2}K^*\Lambda^{-1/2}\big)^{1/2}\Lambda^{1/2},

with Λ the point's apparent inertia at the posture and :math:`K^* = C^{*-1}` its desired
stiffness (:mod:`mpcc.analysis.impedance`). It is the point-level way to set the joint
damping B_j, an alternative to the joint-level ``simulation.damping`` /
``simulation.damping_ratio``: a scenario gives one or the other.
"""

from __future__ import annotations

import math
import numbers
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

DampingBlock = list[float] | list[list[float]] | dict[str, float]
"""A damping block: a diagonal, a matrix, or ``{"ratio": ζ}``."""


def _number(x: Any, what: str) -> float:
    if isinstance(x, bool) or not isinstance(x, numbers.Real) or not math.isfinite(x):
        raise ValueError(f"{what} must be a finite number, got {x!r}")
    return float(x)


def _damping_block(v: Any) -> DampingBlock:
    """A block as given: ``{ratio: ζ}`` (ζ > 0), numbers, or rows of numbers."""
    shape = "must be a list of numbers (the diagonal), a matrix (a list of rows) or {ratio: ζ}"
    if isinstance(v, dict):
        if set(v) != {"ratio"}:
            raise ValueError(f"a ratio block has the one key 'ratio', got {', '.join(map(str, v))}")
        zeta = _number(v["ratio"], "ratio")
        if zeta <= 0:
            raise ValueError(f"ratio must be positive, got {zeta}")
        return {"ratio": zeta}
    if not isinstance(v, list | tuple) or not v:
        raise ValueError(f"{shape}, got {v!r}")
    if all(isinstance(x, list | tuple) for x in v):
        return [[_number(x, "entries") for x in row] for row in v]
    if any(isinstance(x, list | tuple) for x in v):
        raise ValueError(f"{shape}, not a mixture of numbers and lists")
    return [_number(x, "entries") for x in v]


Block = Annotated[DampingBlock, BeforeValidator(_damping_block)]


class DampingSpec(BaseModel):
    """Desired damping D* at the controlled points (block diagonal)."""

    model_config = ConfigDict(extra="forbid")

    object: Block
    virtual_objects: dict[str, Block] = Field(default_factory=dict)

    def block(self, point: str) -> DampingBlock:
        """The block of ``point`` (``"object"`` or a virtual object's name)."""
        return self.object if point == "object" else self.virtual_objects[point]


def ratio_of(block: DampingBlock) -> float | None:
    """ζ of a ``{ratio: ζ}`` block, else None."""
    return float(block["ratio"]) if isinstance(block, dict) else None


def damping_matrix(block: DampingBlock, l: int) -> np.ndarray:
    """A numeric block as an ``(l, l)`` array, N·s/m and N·m·s/rad."""
    a = np.asarray(block, dtype=float)
    return np.diag(a) if a.ndim == 1 else a


def damping_problem(sc: Any, vo_names: list[str], l: int) -> tuple[str, str] | None:
    """The first thing wrong with ``sc.damping`` as (field, message), or None.

    Checks: no joint-level damping besides it, a block for exactly the object and every
    virtual object, each l numbers or l×l, symmetric positive definite, and a ratio block
    only where the point's desired compliance is positive definite (K* = C*⁻¹).
    """
    spec: DampingSpec | None = sc.damping
    if spec is None:
        return None
    for key in ("damping", "damping_ratio"):
        if key in sc.simulation:
            return (
                "damping",
                f"give the damping at the points (damping) or at the joints "
                f"(simulation.{key}), not both",
            )
    for name in spec.virtual_objects:
        if name not in vo_names:
            valid = ", ".join(vo_names) or "(none)"
            return (
                f"damping.virtual_objects.{name}",
                f"no virtual object named {name!r}; virtual objects are {valid}",
            )
    for name in vo_names:
        if name not in spec.virtual_objects:
            return "damping.virtual_objects", f"missing the damping of {name!r}"
    for name in ["object", *vo_names]:
        field = "damping.object" if name == "object" else f"damping.virtual_objects.{name}"
        compliance = (
            sc.compliance.object if name == "object" else sc.compliance.virtual_objects[name]
        )
        problem = _block_problem(spec.block(name), compliance, l)
        if problem:
            return field, problem
    return None


def _block_problem(block: DampingBlock, compliance: Any, l: int) -> str | None:
    if isinstance(block, dict):
        c = np.asarray(compliance, dtype=float)
        c = np.diag(c) if c.ndim == 1 else c
        if c.shape == (l, l) and np.linalg.eigvalsh(c).min() <= 0:
            return "ratio needs a positive-definite compliance there (K* = C*⁻¹)"
        return None
    a = np.asarray(block, dtype=float) if _rectangular(block) else None
    if a is None or a.shape not in ((l,), (l, l)):
        return f"must be {l} numbers (a diagonal) or a {l}×{l} matrix"
    d = damping_matrix(block, l)
    if not np.allclose(d, d.T, rtol=1e-9, atol=1e-15):
        return "damping matrix must be symmetric"
    eig = np.linalg.eigvalsh(d)
    if eig.min() <= 1e-12 * max(float(eig.max()), 0.0) or eig.max() <= 0:
        return (
            "damping must be positive definite (eigenvalues "
            f"{np.array2string(eig, precision=3)}): a zero damping is an infinite mobility"
        )
    return None


def _rectangular(block: DampingBlock) -> bool:
    if all(not isinstance(x, list) for x in block):
        return True
    return len({len(r) for r in block}) == 1  # type: ignore[arg-type]
