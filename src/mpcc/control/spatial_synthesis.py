r"""The stiffness synthesis of a spatial servo tick: the method's, with a closed form for
``exact``.

:class:`TickSynthesis` turns the chain's matrices at the current posture
(:class:`~mpcc.models.system.ChainMatrices`, from :class:`~mpcc.control.spatial_chain.SpatialChain`)
into the method's :class:`~mpcc.methods.Synthesis`:

* ``exact`` (:class:`~mpcc.methods.ExactMethod` itself, any options): the closed form of
  :func:`mpcc.control.algebra.exact_stiffness` (LAPACK flavour: two thin QRs instead of the
  library's three SVDs), on the point map
  :math:`M_\theta = [J_{vo,1}; \dots; G_o^+\beta_o]` ``(nl, m)`` and the internal-force
  basis :math:`V_{int}` = null(G_oᵀ) ``(L, L − 6)``, both of constant parts computed once.
  It agrees with the library's answer to 5e-13 of max |K_j| (measured at 20 seeded
  postures 0.03 rad around q_ref on baxter-wall); where C* is not realisable at
  the posture (the closed form refuses it) the library's method answers instead (its
  least-squares program);
* any other method: its own ``synthesize``, unchanged (``paper``'s K_j is the eigen
  pseudo-inverse of a C_j of condition ~1e8, so only its own arithmetic reproduces it
  to round-off).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mpcc.control.algebra import NotRealisableError, exact_stiffness
from mpcc.linalg import null_space, pinv
from mpcc.methods import ExactMethod, Problem, Synthesis
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.types import Matrix, Vector


class TickSynthesis:
    """The method's stiffness at one posture, fast for ``exact`` (module docstring).

    Args:
        solver: The method (a :class:`~mpcc.methods.Method`).
        G_o: The constant grasp matrix ``(L, 6)``.
        system: The system, for the library's :class:`~mpcc.methods.Problem`.
    """

    def __init__(self, solver: Any, G_o: Matrix, system: DualArmSystem) -> None:
        self.solver = solver
        self.system = system
        self._closed_form = type(solver) is ExactMethod
        self._G_o_pinv = pinv(G_o)
        self._V_int = null_space(G_o.T)
        self._C: Matrix | None = None
        self._C_inv = np.zeros((0, 0))
        self._logdet_C = 0.0

    def _compliance(self, C_star: Matrix) -> None:
        if self._C is not C_star:
            # not positive definite: the library's method says so (MethodError)
            definite = bool(np.linalg.eigvalsh(C_star).min() > 0)
            self._C_inv = (
                np.asarray(np.linalg.inv(C_star), dtype=np.float64)
                if definite
                else np.zeros((0, 0))
            )
            self._logdet_C = float(np.linalg.slogdet(C_star)[1]) if definite else 0.0
            self._C = C_star

    def synthesize(
        self,
        mats: ChainMatrices,
        C_star: Matrix,
        weights: tuple[float, ...],
        q: Vector,
        load: Any,
    ) -> Synthesis:
        """The method's :class:`Synthesis` for the matrices ``mats`` at ``q`` (rad), C*
        ``(nl, nl)`` and the blocks' priority weights."""
        if self._closed_form:
            self._compliance(C_star)
            if self._C_inv.size:
                solver: ExactMethod = self.solver
                M_theta = np.vstack([*mats.J_vo, self._G_o_pinv @ mats.beta_o])
                try:
                    K, k_p, k_int = exact_stiffness(
                        M_theta,
                        mats.beta_o,
                        self._V_int,
                        self._C_inv,
                        self._logdet_C,
                        solver.posture_stiffness,
                        solver.internal_stiffness,
                        solver.rtol,
                        flavor="lapack",
                    )
                except NotRealisableError:
                    pass
                else:
                    nl = int(M_theta.shape[0])
                    info = {
                        "free_motions": mats.n_joints - int(self._V_int.shape[1]),
                        "controlled_coordinates": nl,
                        "rank_PN": nl,
                        "realisable": True,
                        "rank_rtol": solver.rtol,
                        "solver": "closed form (mpcc.control.algebra)",
                        "posture_stiffness": k_p,
                        "internal_stiffness": k_int,
                    }
                    return Synthesis(solver.name, K, None, info, [])
        problem = Problem(mats, C_star, weights, self.system, q, load)
        result: Synthesis = self.solver.synthesize(problem)
        return result


__all__ = ["TickSynthesis"]
