r"""Geometric stiffness of forces on the arms (Chen & Kao's conservative congruence term).

A wrench :math:`w` fixed in world axes, applied at a frame's origin on the robot, needs the
joint torques :math:`\tau = J(\theta)^T w` (J in world axes at the frame, ``local_world_aligned``).
As the posture changes, so does :math:`\tau`:

.. math:: K_g(w) = \frac{\partial (J^T w)}{\partial \theta}, \qquad
   K_g[j, i] = \sum_a w_a \frac{\partial J_{aj}}{\partial \theta_i},

the term :math:`\partial J^T/\partial\theta \cdot F` of the conservative congruence
transformation :math:`K_\theta = J^T K_x J + \partial J^T/\partial\theta \cdot F`
(Chen & Kao 2000). In the plane it is the Hessian of :math:`w \cdot [p; \varphi](\theta)`,
hence symmetric; in space a constant moment is not conservative and it need not be.
"""

from __future__ import annotations

import numpy as np

from mpcc.models.robot import Robot
from mpcc.types import Matrix, Vector


def wrench_hessian(wrench: Vector, dJ: np.ndarray) -> Matrix:
    """:math:`K_g[j, i] = \\sum_a w_a\\,\\partial J_{aj}/\\partial\\theta_i` ``(m, m)`` from a
    wrench ``w`` ``(r,)`` and the derivative of the matching Jacobian rows ``(r, m, m)``
    (``dJ[a, j, i]`` = ∂J_aj/∂θ_i), N·m/rad."""
    return np.asarray(np.einsum("a,aji->ji", np.asarray(wrench, dtype=float), dJ))


def geometric_stiffness(robot: Robot, q: Vector, frame: str, wrench: Vector) -> Matrix:
    """:math:`\\partial (J^T w)/\\partial\\theta` ``(m, m)`` for a world-axis wrench ``w`` ``(l,)``
    at ``frame``'s origin (N and N·m → N·m/rad)."""
    return wrench_hessian(wrench, robot.jacobian_derivative(q, frame, "local_world_aligned"))
