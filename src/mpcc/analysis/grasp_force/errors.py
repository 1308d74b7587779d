"""The errors of grasp-force optimisation."""

from __future__ import annotations

from mpcc.errors import MethodError


class GraspForceError(MethodError):
    """The grasp-force problem has no solution, or a solver failed on it."""


class GraspInfeasibleError(GraspForceError):
    """No internal force keeps every contact inside its scaled friction cone under the load.

    Attributes:
        common_factor: The smallest factor on every μ and γ with which the grasp holds
            (None: no friction would do, a contact would have to pull).
        required_friction: Per contact name, the μ it would need with the others kept
            (None: no μ at that contact alone would do, or it has no friction).
        pulling: The contacts that would have to pull whatever the friction.
    """

    def __init__(
        self,
        message: str,
        *,
        common_factor: float | None,
        required_friction: dict[str, float | None],
        pulling: tuple[str, ...] = (),
    ) -> None:
        super().__init__(message, field="grasp_force")
        self.common_factor = common_factor
        self.required_friction = required_friction
        self.pulling = pulling
