"""The interface every synthesis method implements.

A method turns a :class:`Problem` (the chain's matrices at the working posture, the
desired compliance C* and the priority weights) into a :class:`Synthesis` (a joint
stiffness K_j and what the method learned on the way). Adding a method is one new file
with a :class:`Method` subclass, registered in :mod:`mpcc.methods`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from mpcc.analysis.statics_base import PlanarLoad
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.types import Matrix, Vector


@dataclass(frozen=True)
class Problem:
    """What a method is asked to realise.

    Attributes:
        mats: The closed chain's matrices at the working posture.
        C_star: Desired multi-object compliance, ``(nl, nl)``, blocks in ``mats.points``
            order.
        weights: Priority weight of each block (the paper's W), same order, positive.
        system: The system the matrices come from (for methods that need more than the
            linearisation, e.g. load-aware synthesis).
        q: The closed posture ``(m,)``, rad.
        load: The declared load, if any.
    """

    mats: ChainMatrices
    C_star: Matrix
    weights: tuple[float, ...]
    system: DualArmSystem | None = None
    q: Vector | None = None
    load: PlanarLoad | None = None

    def transmission_weights(self) -> Matrix:
        """The paper's W ``(T, T)``: each block's weight on its rows of β (eq. 34)."""
        w = np.concatenate(
            [
                np.full(size, wt)
                for size, wt in zip(self.mats.transmission_sizes, self.weights, strict=True)
            ]
        )
        return np.diag(w)


@dataclass(frozen=True)
class Synthesis:
    """A method's answer.

    Attributes:
        method: The method's name.
        K_j: Joint stiffness ``(m, m)``, N·m/rad, symmetric.
        C_j: The joint compliance the method built K_j from, if it did, ``(m, m)``.
        details: Method-specific facts (ranks, branches taken, tolerances), JSON-ready.
        warnings: What the user must know about this answer (e.g. C* not realisable).
    """

    method: str
    K_j: Matrix
    C_j: Matrix | None = None
    details: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


class Method(ABC):
    """A joint-stiffness synthesis method."""

    name: ClassVar[str]
    summary: ClassVar[str]

    @abstractmethod
    def synthesize(self, problem: Problem) -> Synthesis:
        """Compute K_j for ``problem``."""
