"""Models: arms (Pinocchio), contacts, the grasped object, virtual objects."""

from mpcc.models.build import build_system
from mpcc.models.closure import CLOSURE_TOL, Closure, close_chain
from mpcc.models.contacts import ContactModel, contact_model, contact_types, transmission_placement
from mpcc.models.grasp import Grasp, grasp_jacobian, grasp_matrix
from mpcc.models.planar import build_planar_robot
from mpcc.models.posture import PostureOptions, close_system
from mpcc.models.robot import ArmChain, Robot
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.models.task_space import PLANAR, SPATIAL, TaskSpace, planar_placement
from mpcc.models.virtual_object import VirtualObject

__all__ = [
    "CLOSURE_TOL",
    "PLANAR",
    "SPATIAL",
    "ArmChain",
    "ChainMatrices",
    "Closure",
    "ContactModel",
    "DualArmSystem",
    "Grasp",
    "PostureOptions",
    "Robot",
    "TaskSpace",
    "VirtualObject",
    "build_planar_robot",
    "build_system",
    "close_chain",
    "close_system",
    "contact_model",
    "contact_types",
    "grasp_jacobian",
    "grasp_matrix",
    "planar_placement",
    "transmission_placement",
]
