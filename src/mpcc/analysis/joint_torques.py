r"""The joints' torques under the declared load and gravity, against their effort limits.

The servo of a spatial scenario (:mod:`mpcc.models.gravity`) is
:math:`\tau = K_j(\theta_r - \theta) + g(\theta) + \tau_{ff}` (:math:`\tau_{ff}`: the
constant feed-forward of the object's weight and the squeeze). The torque a motor must give
is taken

* **at the loaded equilibrium** of the method's K_j when the spatial statics has one
  (:meth:`~mpcc.analysis.statics_base.StaticsBase.solve`: the declared load and the
  object's weight, followed from no load): :math:`\tau = K_j(\theta_r - \theta^*) +
  g(\theta^*) + \tau_{ff}`. The contact forces there are those K_j itself shares out;
* **else at the reference posture** θ_r (K_j leaves a motion of the closed chain free, or
  the load path ends): :math:`\tau = g(\theta_r) + C_\theta^T\lambda_{ref} - \sum_i
  J_i^T w_i`, with :math:`\lambda_{ref}` the minimum-norm contact forces that balance the
  object's weight and declared wrench, plus the squeeze's
  (:meth:`~mpcc.analysis.spatial_statics.SpatialStatics.reference_contact_forces`), and
  :math:`w_i` the declared wrenches on the virtual objects.

Effort limits are the robot model's (:meth:`mpcc.models.robot.Robot.effort_limits`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpcc.analysis.spatial_statics import SpatialLoad, SpatialStatics
from mpcc.errors import MpccError
from mpcc.models.gravity import arm_gravity
from mpcc.models.system import DualArmSystem
from mpcc.types import Matrix, Vector

AT_EQUILIBRIUM = "loaded equilibrium"
AT_REFERENCE = "reference posture"
SPLITS = {
    AT_EQUILIBRIUM: "as K_j shares them out at that equilibrium",
    AT_REFERENCE: (
        "the minimum-norm split balancing the object's weight and declared wrench, plus the squeeze"
    ),
}
"""How the contact forces are split between the arms, per place the torques are taken."""


@dataclass(frozen=True)
class JointTorques:
    """Each joint's torque under the load, and its effort limit.

    Attributes:
        where: :data:`AT_EQUILIBRIUM` or :data:`AT_REFERENCE`.
        split: How the contact forces are shared between the arms (:data:`SPLITS`).
        why_reference: Why no equilibrium was used (empty at the equilibrium).
        joints: Joint names, in joint order.
        q: ``(m,)`` the posture the torques are taken at, rad.
        torque: ``(m,)`` N·m (N for a prismatic joint).
        limit: ``(m,)`` effort limits, ``inf`` where the model declares none.
    """

    where: str
    split: str
    why_reference: str
    joints: list[str]
    q: Vector
    torque: Vector
    limit: Vector

    @property
    def ratio(self) -> Vector:
        """|τ| / limit ``(m,)`` (0 where there is no limit)."""
        return np.abs(self.torque) / self.limit

    def exceeded(self) -> list[int]:
        """Indices of the joints whose torque exceeds their effort limit."""
        return [int(i) for i in np.flatnonzero(self.ratio > 1.0)]

    def warnings(self) -> list[str]:
        """One warning per joint over its effort limit."""
        return [
            f"joint {self.joints[i]} needs {self.torque[i]:.4g} N·m under the load (at the "
            f"{self.where}, gravity included), over its effort limit {self.limit[i]:.4g} N·m "
            f"({100 * self.ratio[i]:.3g} %)"
            for i in self.exceeded()
        ]


def joint_torques(
    system: DualArmSystem, q_ref: Vector, K_j: Matrix, load: SpatialLoad, joints: list[str]
) -> JointTorques:
    """The joints' torques under ``load`` (declared wrenches, squeeze, the object's weight)
    and gravity on the arms, at the loaded equilibrium of K_j or else at θ_r (module doc).

    Args:
        system: The closed spatial system.
        q_ref: θ_r ``(m,)``, rad. K_j: ``(m, m)``, N·m/rad.
        joints: Joint names in joint order (labels only).
    """
    robot = system.robot
    statics = SpatialStatics(system, q_ref, K_j, load)
    limit = robot.effort_limits()
    try:
        eq = statics.solve()
    except (MpccError, np.linalg.LinAlgError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return _at_reference(statics, joints, limit, why)
    q = np.asarray(eq.q, dtype=float)
    tau = K_j @ (statics.q_ref - q) + arm_gravity(robot, q) + statics.tau_ff
    return JointTorques(AT_EQUILIBRIUM, SPLITS[AT_EQUILIBRIUM], "", joints, q, tau, limit)


def _at_reference(
    statics: SpatialStatics, joints: list[str], limit: Vector, why: str
) -> JointTorques:
    z = statics.z_ref
    m = statics.m
    lam = statics.reference_contact_forces()
    q = z[:m]
    tau = (
        arm_gravity(statics.robot, q)
        + statics.constraint_jacobian(z)[:, :m].T @ lam
        - statics.applied_forces(z)[:m]
    )
    return JointTorques(AT_REFERENCE, SPLITS[AT_REFERENCE], why, joints, q.copy(), tau, limit)
