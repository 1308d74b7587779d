"""Pydantic schema of a spatial scenario (``kind: spatial``, task dimension l = 6).

The arms come from URDFs through Pinocchio: either one robot model for both arms (the
top-level ``robot``: a file path or a built-in name such as ``baxter``) or one per arm
(``arms[k].robot``, with its base pose: two Pandas), each arm's joint chain (joint names,
base to tip) and its tip frame; every other joint is locked at the value ``locked`` gives
(0 by default). See ``docs/scenario.md`` (spatial scenarios).

Checks that need the robot model (joint and frame names exist, a chain moves its tip...)
run here too, so every message names the field at fault; the model itself is read by
:mod:`mpcc.models.urdf`. Units: metres, radians, kilograms, kg·m², m/N and rad/(N·m).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BeforeValidator, Field, ValidationInfo, field_validator, model_validator

from mpcc.contacts import contact_names
from mpcc.scenario.damping import DampingSpec
from mpcc.scenario.options import LoadSpec, StiffnessSpec
from mpcc.scenario.schema import (
    ArmsMixin,
    ComplianceSpec,
    Scenario,
    _FieldError,
    _one_of,
    _positive_number,
    _Strict,
    check_common,
    check_friction,
    check_loads,
)
from mpcc.scenario.schema_types import Finite, Positive, _as_list, _sized

SpatialContact = Annotated[str, _one_of(lambda: contact_names("spatial"), "contact type")]
"""The name of a contact type available in space (:mod:`mpcc.contacts`)."""

Vec3 = Annotated[tuple[Finite, Finite, Finite], _sized(3, "[x, y, z]")]
Rpy = Annotated[tuple[Finite, Finite, Finite], _sized(3, "[roll, pitch, yaw]")]
Pose6 = Annotated[
    tuple[Finite, Finite, Finite, Finite, Finite, Finite], _sized(6, "[x, y, z, rx, ry, rz]")
]


def _inertia(v: Any) -> Any:
    """3 numbers (principal moments) or a 3×3 symmetric positive-definite matrix."""
    v = _as_list(v)
    bad = "must be 3 numbers (principal moments) or a 3×3 matrix, kg·m²"
    if not isinstance(v, list | tuple) or len(v) != 3:
        raise ValueError(f"{bad}, got {v!r}")
    if all(isinstance(r, list | tuple) for r in v):
        if any(len(r) != 3 for r in v) or not all(_is_finite(x) for r in v for x in r):
            raise ValueError(f"{bad}, got {v!r}")
        a = np.asarray(v, dtype=float)
    elif all(_is_finite(x) for x in v):
        a = np.diag(np.asarray(v, dtype=float))
    else:
        raise ValueError(f"{bad}, got {v!r}")
    if not np.allclose(a, a.T) or np.linalg.eigvalsh(a).min() <= 0:
        raise ValueError("must be symmetric positive definite")
    return a.tolist()


def _is_finite(x: Any) -> bool:
    return not isinstance(x, bool) and isinstance(x, int | float) and math.isfinite(x)


class RobotSpec(_Strict):
    """The robot model both arms come from (the top-level ``robot``)."""

    urdf: Annotated[str, Field(min_length=1)]
    """A built-in robot's name (``mpcc robots``) or a URDF file path (relative to the
    scenario file's folder); rewritten to the absolute path once found."""
    locked: dict[str, Finite] = Field(default_factory=dict)
    """Joints outside the two chains and the value they are locked at (rad or m); joints
    not listed are locked at 0 (the nearest limit when 0 is outside them). Joints between
    the robot's root and a tip must be listed."""


class ArmRobotSpec(RobotSpec):
    """An arm's own robot (``arms[k].robot``): a URDF, where it stands, its locked joints."""

    base: Pose6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    """[x, y, z, rx, ry, rz]: the URDF root's placement in the world, position (m) and
    rotation vector (rad), as ``object.pose``."""


class TipSpec(_Strict):
    """An arm's tip frame: a frame of the model, moved by ``offset`` and turned by ``rpy``."""

    frame: Annotated[str, Field(min_length=1)]
    """A frame (link or joint) name of the model."""
    offset: Vec3 = (0.0, 0.0, 0.0)
    """Origin of the tip in ``frame``'s axes, m."""
    rpy: Rpy = (0.0, 0.0, 0.0)
    """Roll, pitch, yaw of the tip's axes relative to ``frame`` (URDF convention), rad."""


class SpatialArmSpec(_Strict):
    """One arm: a chain of one-degree-of-freedom joints of the model, base to tip."""

    name: Annotated[str, Field(min_length=1)]
    joints: Annotated[list[Annotated[str, Field(min_length=1)]], Field(min_length=1)]
    """Joint names, base to tip; their order is the arm's joint order everywhere."""
    tip: TipSpec
    q: list[Finite] | None = None
    """Joint values, rad (m for prismatic joints), one per entry of ``joints``; omitted:
    the posture finder chooses them (:mod:`mpcc.models.posture`)."""
    q_init: list[Finite] | None = None
    """Without ``q``: the posture finder's first start, one value per joint."""
    robot: ArmRobotSpec | None = None
    """The arm's own robot (then ``joints``, ``tip`` and links are that URDF's names);
    every arm has one, or the scenario has the top-level ``robot``."""

    @model_validator(mode="after")
    def _q_matches_joints(self) -> SpatialArmSpec:
        if self.q is not None and self.q_init is not None:
            raise _FieldError("q_init", "is the posture finder's start: give q or q_init, not both")
        for key in ("q", "q_init"):
            v = getattr(self, key)
            if v is not None and len(v) != len(self.joints):
                raise _FieldError(
                    key, f"has {len(v)} values but the arm has {len(self.joints)} joints"
                )
        return self


class SpatialObjectSpec(_Strict):
    """The grasped rigid object; its frame origin is its centre of mass."""

    pose: Pose6
    """[x, y, z, rx, ry, rz]: position (m) and rotation vector (rad, axis times angle) of the
    object frame in the world."""
    mass: Positive
    """kg."""
    inertia: Annotated[list[list[float]], BeforeValidator(_inertia)]
    """About the object frame origin, object axes: 3 numbers (the diagonal) or 3×3, kg·m²."""
    shape: dict[str, Any] | None = None
    """Optional, for drawing: ``{box: [a, b, c]}`` (edge lengths along x, y, z) or
    ``{sphere: radius}`` (m)."""

    @field_validator("shape")
    @classmethod
    def _known_shape(cls, v: dict[str, Any] | None) -> dict[str, Any] | None:
        if v is None:
            return v
        if len(v) != 1:
            raise ValueError("must name exactly one shape; shapes are box, sphere")
        if set(v) == {"box"}:
            size = v["box"]
            if not isinstance(size, list | tuple) or len(size) != 3:
                raise ValueError("box must be [a, b, c] with three positive numbers (m)")
            if not all(_positive_number(s) for s in size):
                raise ValueError("box must be [a, b, c] with three positive numbers (m)")
        elif set(v) == {"sphere"}:
            if not _positive_number(v["sphere"]):
                raise ValueError("sphere must be a positive radius (m)")
        else:
            raise ValueError(f"unknown shape {next(iter(v))!r}; shapes are box, sphere")
        return v


class SpatialGraspSpec(_Strict):
    """Where an arm's tip touches the object, and how."""

    arm: str
    point: Vec3
    """Contact point in the object frame, m."""
    normal: Vec3
    """Inward surface normal at the contact, object frame (normalised on load); the
    transmission frame's z axis."""
    contact: SpatialContact
    friction: Positive | None = None
    """Friction coefficient μ, dimensionless (|f_t| ≤ μ f_n); default: the type's."""
    torsional_friction: Positive | None = None
    """Torsional coefficient μ_τ, m (|m_n| ≤ μ_τ f_n; soft_finger); default: the type's."""

    @model_validator(mode="after")
    def _friction_applies(self) -> SpatialGraspSpec:
        check_friction(self.contact, self.friction, self.torsional_friction, 6)
        return self

    @field_validator("normal")
    @classmethod
    def _unit_normal(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        n = math.sqrt(sum(x * x for x in v))
        if n < 1e-9:
            raise ValueError("must be a non-zero vector")
        return (v[0] / n, v[1] / n, v[2] / n)


class SpatialVirtualObjectSpec(_Strict):
    """A point on a link whose compliance is controlled (the paper's section 2.2)."""

    name: Annotated[str, Field(min_length=1)]
    arm: str
    link: Annotated[str, Field(min_length=1)]
    """A frame (link) of the model moved by the arm's joints."""
    point: Vec3 = (0.0, 0.0, 0.0)
    """The virtual object's origin in ``link``'s frame, m."""
    rpy: Rpy = (0.0, 0.0, 0.0)
    """Roll, pitch, yaw of its axes relative to ``link``'s axes, rad."""


class SpatialScenario(ArmsMixin, _Strict):
    """A spatial dual-arm multi-point compliance scenario on a URDF robot."""

    name: str = "scenario"
    description: str = ""
    kind: Literal["spatial"]
    robot: RobotSpec | None = None
    """One URDF holding both arms (as Baxter); or ``arms[k].robot`` per arm."""
    arms: list[SpatialArmSpec]
    object: SpatialObjectSpec
    grasps: list[SpatialGraspSpec]
    virtual_objects: list[SpatialVirtualObjectSpec] = Field(default_factory=list)
    compliance: ComplianceSpec
    damping: DampingSpec | None = None
    weights: dict[str, Positive] = Field(default_factory=dict)
    stiffness: StiffnessSpec = Field(default_factory=StiffnessSpec)
    obstacles: list[dict[str, Any]] = Field(default_factory=list)
    """Free-form geometry (e.g. a wall with holes), for drawing and clearance checks."""
    load: LoadSpec | None = None
    """Declared wrenches [fx, fy, fz, mx, my, mz] (N, N·m), world axes, at each body's
    frame origin (the object's is its centre of mass)."""
    gravity: Vec3 = (0.0, 0.0, -9.81)
    """Gravitational acceleration in world axes, m/s² (Baxter's base frame: z up)."""
    simulation: dict[str, Any] = Field(default_factory=dict)
    allow_outside_limits: bool = False
    """Accept joint values (``q``, ``locked``) outside the URDF's position limits with a
    warning instead of refusing them."""

    @property
    def task_dim(self) -> int:
        """Task dimension l = 6."""
        return 6

    @property
    def n_joints(self) -> int:
        """m = m1 + m2."""
        return sum(len(a.joints) for a in self.arms)

    @model_validator(mode="before")
    @classmethod
    def _some_robot(cls, data: Any) -> Any:
        """Without any robot key the rest cannot be checked: say that first."""
        arms = data.get("arms") if isinstance(data, dict) else None
        own = isinstance(arms, list) and any(isinstance(a, dict) and "robot" in a for a in arms)
        if isinstance(data, dict) and "robot" not in data and not own:
            raise _FieldError(
                "robot",
                "required field is missing: give robot (one URDF holding both arms) or "
                "arms[k].robot (each arm's own URDF and base pose)",
            )
        return data

    @model_validator(mode="after")
    def _cross_check(self, info: ValidationInfo) -> SpatialScenario:
        check_loads(self, check_common(self, 6))
        from mpcc.scenario.robot_file import check_robot

        folder = (info.context or {}).get("folder")
        check_robot(self, None if folder is None else Path(folder))
        return self


AnyScenario = Scenario | SpatialScenario
"""A validated scenario of either kind."""
