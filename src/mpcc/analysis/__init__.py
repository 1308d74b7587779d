"""Analysis of a joint stiffness: the paper's model compliance and the true compliance."""

from mpcc.analysis.compliance import (
    TrueCompliance,
    allowed_motions,
    grasp_stiffness,
    joint_compliance,
    model_compliance,
    true_compliance,
)
from mpcc.analysis.errors import BlockError, block_errors, relative_error
from mpcc.analysis.motions import JointMotions, joint_motions

__all__ = [
    "BlockError",
    "JointMotions",
    "TrueCompliance",
    "allowed_motions",
    "block_errors",
    "grasp_stiffness",
    "joint_compliance",
    "joint_motions",
    "model_compliance",
    "relative_error",
    "true_compliance",
]
