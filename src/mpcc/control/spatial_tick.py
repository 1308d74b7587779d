r"""The compiled path behind :meth:`mpcc.SpatialController.update` (``exact``, ``paper``).

:class:`CompiledTick` holds a :class:`~mpcc.control.spatial_pack.SpatialPack` and runs
:func:`~mpcc.control.spatial_kernels.spatial_tick`: one compiled call from (q, dq) to
:math:`\tau = K_j(q)(q_{ref} - q) - B_j\dot q + g(q) + \tau_o`, with the kinematics,
g(q), the object's pose, the chain's matrices and K_j in it. The controller keeps the
pack's settings current (C*, B_j, q_ref, τ_o).

**The reference** is the library: :meth:`mpcc.SpatialController.stiffness` (one
Pinocchio pass, :meth:`DualArmSystem.matrices`' blocks, the method's ``synthesize`` or
exact's LAPACK closed form) and :func:`mpcc.models.gravity.arm_gravity`.
tests/test_spatial_tick.py holds the compiled K_j and τ equal to it at seeded postures
(1e-10 relative for ``exact``, 1e-7 for ``paper`` whose C_j has condition ~1e8), for a
rigid grasp and for the Kabsch fit.

It applies to ``exact`` and ``paper`` with the options the compiled kernels implement
(exact: posture and internal stiffness, rtol; paper: rtol, no Z) on a robot whose joints
all turn about a fixed axis (URDF revolute joints); everything else keeps the library's
path (:meth:`CompiledTick.build` returns None).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mpcc.control.kernel_slots import (
    I_METHOD,
    O_KI,
    O_KP,
    O_RANK,
    O_STATUS,
    O_ZERO,
    Method,
    Status,
)
from mpcc.control.spatial_chain import SpatialChain
from mpcc.control.spatial_pack import PoseFit, SpatialPack
from mpcc.errors import ModelError
from mpcc.methods import ExactMethod
from mpcc.methods.paper import PaperMethod
from mpcc.models.robot import Robot
from mpcc.types import Matrix, Vector


class CompiledTick:
    """The compiled spatial servo tick (module docstring).

    Args:
        pack: The packed chain and settings.
        code: The kernel's method code (0 exact, 1 paper).

    """

    def __init__(self, pack: SpatialPack, code: int) -> None:
        self.pack = pack
        self.code = code
        pack.ip[I_METHOD] = code

    @property
    def last_status(self) -> Status:
        """The status code of the last tick that computed K_j (OK, or NOT_REALISABLE
        where ``exact`` could not realise C* and K_j is its least squares)."""
        return Status(int(self.pack.out[O_STATUS]))

    @classmethod
    def build(
        cls,
        solver: Any,
        chain: SpatialChain,
        robot: Robot,
        fit: PoseFit,
        C_star: Matrix,
        weights: tuple[float, ...],
        B_j: Matrix,
        q_ref: Vector,
    ) -> CompiledTick | None:
        """The compiled tick for ``solver`` (a method instance), or None where it does not
        apply (module docstring)."""
        if type(solver) is ExactMethod:
            code = Method.EXACT
            options = (solver.posture_stiffness, solver.internal_stiffness, solver.rtol)
        elif type(solver) is PaperMethod and solver.Z is None:
            code, options = Method.PAPER, (None, None, solver.rtol)
        else:
            return None
        try:
            pack = SpatialPack(chain, robot, fit, C_star, weights, B_j, q_ref, *options)
        except ModelError:
            return None
        return cls(pack, code)

    def torque(self, q: Vector, dq: Vector) -> Vector:
        """τ ``(m,)`` N·m at the measured ``q`` (rad) and ``dq`` (rad/s), both float64
        ``(m,)``. Where ``exact`` cannot realise C* at q, K_j is its weighted least squares
        in closed form (:mod:`mpcc.control.kernel_lsq`; :attr:`last_status` says so)."""
        tau = np.empty(self.pack.m)
        self.pack.tick(q, dq, tau, self.code)
        return tau

    def facts(self) -> dict[str, float]:
        """What the last tick decided, as :meth:`SpatialController.facts`: k_p, k_int and
        ``realisable`` (exact; NaN for paper), the rank (exact: of the point map, its
        least squares' where C* is not realisable; paper: of Wβ) and paper's zero
        stiffness eigenvalues (NaN for exact)."""
        out, nan, exact = self.pack.out, float("nan"), self.code == 0
        realisable = float(self.last_status != Status.NOT_REALISABLE) if exact else nan
        return {
            "posture_stiffness": float(out[O_KP]) if exact else nan,
            "internal_stiffness": float(out[O_KI]) if exact else nan,
            "rank": float(out[O_RANK]),
            "zero_stiffness_eigenvalues": nan if exact else float(out[O_ZERO]),
            "realisable": realisable,
        }

    @property
    def K(self) -> Matrix:
        """K_j of the last tick ``(m, m)`` N·m/rad (the pack's buffer, not a copy)."""
        return self.pack.K


__all__ = ["CompiledTick"]
