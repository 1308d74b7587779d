"""Pydantic schema of a scenario file (the contract: ``docs/scenario.md``).

All quantities are SI: metres, radians, kilograms, kg·m², m/N and rad/(N·m).
Validation here is structural and per field; relations between fields (an arm named by a
grasp exists, a link index is in range, ...) are checked in :meth:`Scenario._cross_check`,
so every message can name the field at fault.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from mpcc.contacts import FrictionCone, contact_names, contact_type
from mpcc.scenario.damping import DampingSpec, damping_problem
from mpcc.scenario.options import LoadSpec, StiffnessSpec
from mpcc.scenario.schema_types import (
    Finite,
    Integer,
    NonNegative,
    Pose2,
    Positive,
    Vec2,
    _as_list,
)

KINDS = ("planar", "spatial")
"""Scenario kinds (``spatial`` is validated by :mod:`mpcc.scenario.spatial`)."""


def _one_of(
    valid: tuple[str, ...] | Callable[[], tuple[str, ...]], noun: str, note: str = ""
) -> Any:
    """A validator of a name among ``valid`` (or among what ``valid()`` returns then)."""

    def check(v: Any) -> Any:
        names = valid() if callable(valid) else valid
        if v not in names:
            raise ValueError(f"unknown {noun} {v!r}; {noun}s are {', '.join(names)}{note}")
        return v

    return BeforeValidator(check)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class LinkSpec(_Strict):
    """One rigid link of a planar arm; link i follows joint i."""

    length: Positive
    """Distance from joint i to joint i+1 (or to the tip), m."""
    mass: Positive
    """Mass, kg."""
    com: NonNegative
    """Distance of the centre of mass from joint i along the link, m."""
    inertia: Positive
    """Moment of inertia about the centre of mass (z axis), kg·m²."""
    effort_limit: Positive | None = None
    """Largest |torque| of joint i, N·m (optional; the controller clips τ to it)."""

    @model_validator(mode="after")
    def _com_on_link(self) -> LinkSpec:
        if self.com > self.length:
            raise _FieldError("com", f"{self.com} m lies beyond the link's length {self.length} m")
        return self


class ArmSpec(_Strict):
    """A planar serial arm of revolute joints."""

    name: Annotated[str, Field(min_length=1)]
    base: Pose2
    """[x, y, angle]: joint 1 position (m) and the direction of link 1 at q1 = 0 (rad)."""
    links: Annotated[list[LinkSpec], Field(min_length=1)]
    q: list[Finite]
    """Joint angles, rad; absolute angle of link i = angle + q1 + ... + qi."""

    @model_validator(mode="after")
    def _q_matches_links(self) -> ArmSpec:
        if len(self.q) != len(self.links):
            raise _FieldError(
                "q", f"has {len(self.q)} angles but the arm has {len(self.links)} links"
            )
        return self


class ObjectSpec(_Strict):
    """The grasped rigid object; its frame origin is its centre of mass."""

    pose: Pose2
    """[x, y, angle] of the object frame in the world, (m, m, rad)."""
    mass: Positive
    """kg."""
    inertia: Positive
    """About the object frame origin, kg·m²."""
    shape: dict[str, Any] | None = None
    """Optional, for drawing: ``{box: [width, height]}`` or ``{circle: radius}`` (m)."""

    @field_validator("shape")
    @classmethod
    def _known_shape(cls, v: dict[str, Any] | None) -> dict[str, Any] | None:
        if v is None:
            return v
        if len(v) != 1:
            raise ValueError(
                f"must name exactly one shape, got {', '.join(map(str, v)) or 'none'}; "
                "shapes are box, circle"
            )
        if set(v) == {"box"}:
            size = v["box"]
            if (
                not isinstance(size, list | tuple)
                or len(size) != 2
                or not all(_positive_number(s) for s in size)
            ):
                raise ValueError("box must be [width, height] with two positive numbers (m)")
        elif set(v) == {"circle"}:
            if not _positive_number(v["circle"]):
                raise ValueError("circle must be a positive radius (m)")
        else:
            raise ValueError(f"unknown shape {next(iter(v))!r}; shapes are box, circle")
        return v


PlanarContact = Annotated[str, _one_of(lambda: contact_names("planar"), "contact type")]
"""The name of a contact type available in the plane (:mod:`mpcc.contacts`)."""


def check_friction(contact: str, friction: float | None, torsional: float | None, dim: int) -> None:
    """Refuse friction coefficients a contact type has no use for (``dim``: 3 or 6).

    Raises:
        _FieldError: ``friction`` on a type without tangential friction,
            ``torsional_friction`` on one without torsion; the message lists the types
            that take it.
    """
    space: Literal["planar", "spatial"] = "planar" if dim == 3 else "spatial"

    def cone(name: str) -> FrictionCone | None:
        t = contact_type(name).transmission(dim)
        return None if t is None else t.cone

    for field, given, has in (
        ("friction", friction, lambda c: bool(c.tangential)),
        ("torsional_friction", torsional, lambda c: c.torsional is not None),
    ):
        c = cone(contact)
        if given is not None and (c is None or not has(c)):
            takes = [n for n in contact_names(space) if (k := cone(n)) is not None and has(k)]
            raise _FieldError(
                field, f"applies to {', '.join(takes) or 'no contact type'}, not {contact}"
            )


class GraspSpec(_Strict):
    """Where an arm's tip touches the object, and how."""

    arm: str
    point: Vec2
    """Contact point in the object frame, m."""
    normal: Vec2
    """Inward surface normal at the contact, object frame (normalised on load)."""
    contact: PlanarContact
    friction: Positive | None = None
    """Friction coefficient μ, dimensionless (|f_t| ≤ μ f_n); default: the type's."""

    @model_validator(mode="after")
    def _friction_applies(self) -> GraspSpec:
        check_friction(self.contact, self.friction, None, 3)
        return self

    @field_validator("normal")
    @classmethod
    def _unit_normal(cls, v: Vec2) -> Vec2:
        n = math.hypot(*v)
        if n < 1e-9:
            raise ValueError("must be a non-zero vector")
        return (v[0] / n, v[1] / n)


class VirtualObjectSpec(_Strict):
    """A point on a link whose compliance is controlled (the paper's section 2.2).

    Its frame has its origin at the point, x along the link towards the tip, y = z × x.
    """

    name: Annotated[str, Field(min_length=1)]
    arm: str
    link: Annotated[Integer, Field(ge=1)]
    """1-based link index."""
    offset: NonNegative
    """Distance from joint ``link`` along the link, m."""


def _block(v: Any) -> list[float] | list[list[float]]:
    """A compliance block as given: a list of numbers, or a list of rows of numbers."""
    shape = "must be a list of numbers (the diagonal) or a matrix (a list of rows)"
    v = _as_list(v)
    if not isinstance(v, list | tuple) or not v:
        raise ValueError(f"{shape}, got {v!r}")
    if all(isinstance(x, list | tuple) for x in v):
        return [[_finite_entry(x) for x in row] for row in v]
    if any(isinstance(x, list | tuple) for x in v):
        raise ValueError(f"{shape}, not a mixture of numbers and lists")
    return [_finite_entry(x) for x in v]


def _finite_entry(x: Any) -> float:
    if isinstance(x, bool) or not isinstance(x, numbers.Real) or not math.isfinite(x):
        raise ValueError(f"entries must be finite numbers, got {x!r}")
    return float(x)


def _positive_number(x: Any) -> bool:
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        return False
    return math.isfinite(x) and float(x) > 0


Block = Annotated[list[float] | list[list[float]], BeforeValidator(_block)]
"""A compliance block: l numbers (the diagonal) or an l×l symmetric PSD matrix."""


class ComplianceSpec(_Strict):
    """Desired multi-object compliance C* (block diagonal)."""

    object: Block
    virtual_objects: dict[str, Block] = Field(default_factory=dict)


class ArmsMixin:
    """What every scenario kind offers about its arms (``arms`` with ``name`` and ``q``)
    and its declared load (``load``, ``simulation``).

    A plain mixin (no annotations, so it adds no pydantic field nor changes their order).
    """

    if TYPE_CHECKING:
        arms: list[Any]
        load: LoadSpec | None
        simulation: dict[str, Any]

    @property
    def declared_load(self) -> LoadSpec:
        """The declared load: ``load``, else ``simulation.load`` (same keys), else none."""
        if self.load is not None:
            return self.load
        sim = self.simulation.get("load")
        if isinstance(sim, dict):
            return LoadSpec.model_validate(sim)
        return LoadSpec()

    @property
    def arm_names(self) -> list[str]:
        return [a.name for a in self.arms]

    @property
    def q(self) -> np.ndarray:
        """Joint values of all arms concatenated in scenario order, (m,) (rad, or m for
        prismatic joints)."""
        return np.array([x for a in self.arms for x in a.q], dtype=float)

    def arm_index(self, name: str, field: str) -> int:
        """Index of the arm called ``name``; a :class:`ValueError` naming the valid arms."""
        names = self.arm_names
        if name not in names:
            raise _FieldError(field, f"unknown arm {name!r}; arms are {', '.join(names)}")
        return names.index(name)


class Scenario(ArmsMixin, _Strict):
    """A planar dual-arm multi-point compliance scenario."""

    name: str = "scenario"
    description: str = ""
    kind: Annotated[
        Literal["planar", "spatial"],
        _one_of(KINDS, "kind"),
    ] = "planar"
    arms: list[ArmSpec]
    object: ObjectSpec
    grasps: list[GraspSpec]
    virtual_objects: list[VirtualObjectSpec] = Field(default_factory=list)
    compliance: ComplianceSpec
    damping: DampingSpec | None = None
    weights: dict[str, Positive] = Field(default_factory=dict)
    stiffness: StiffnessSpec = Field(default_factory=StiffnessSpec)
    load: LoadSpec | None = None
    obstacles: list[dict[str, Any]] = Field(default_factory=list)
    simulation: dict[str, Any] = Field(default_factory=dict)

    @property
    def task_dim(self) -> int:
        """Task dimension l = 3."""
        return 3

    @property
    def n_joints(self) -> int:
        """m = m1 + m2."""
        return sum(len(a.links) for a in self.arms)

    @model_validator(mode="after")
    def _cross_check(self) -> Scenario:
        if self.kind != "planar":
            raise _FieldError(
                "kind", "a spatial scenario validates as SpatialScenario (see scenario_from_dict)"
            )
        vo_names = check_common(self, self.task_dim)
        for i, vo in enumerate(self.virtual_objects):
            f = f"virtual_objects[{i}]"
            arm = self.arms[self.arm_index(vo.arm, f"{f}.arm")]
            if vo.link > len(arm.links):
                raise _FieldError(
                    f"{f}.link", f"arm {arm.name!r} has links 1..{len(arm.links)}, got {vo.link}"
                )
            length = arm.links[vo.link - 1].length
            if vo.offset > length:
                raise _FieldError(
                    f"{f}.offset",
                    f"{vo.offset} m lies beyond link {vo.link}'s length {length} m",
                )
        check_loads(self, vo_names)
        return self


def check_common(sc: Any, l: int) -> list[str]:
    """The cross-field checks every scenario kind shares; returns the virtual objects' names.

    Two arms with distinct names, one grasp per arm, virtual objects with distinct names on
    existing arms, compliance blocks for exactly the virtual objects and the object, and
    per-joint stiffness bounds for every joint. ``sc`` is a planar or spatial scenario.
    """
    if len(sc.arms) != 2:
        raise _FieldError("arms", f"a dual-arm scenario needs 2 arms, got {len(sc.arms)}")
    names = sc.arm_names
    for i, name in enumerate(names):
        if name in names[:i]:
            raise _FieldError(
                f"arms[{i}].name",
                f"duplicate arm name {name!r} (also arms[{names.index(name)}].name)",
            )
    seen: dict[int, int] = {}
    for k, g in enumerate(sc.grasps):
        idx = sc.arm_index(g.arm, f"grasps[{k}].arm")
        if idx in seen:
            raise _FieldError(
                f"grasps[{k}].arm", f"arm {g.arm!r} already grasps in grasps[{seen[idx]}]"
            )
        seen[idx] = k
    if len(sc.grasps) != 2:
        raise _FieldError("grasps", f"need one grasp per arm (2), got {len(sc.grasps)}")
    vo_names = [v.name for v in sc.virtual_objects]
    for i, vo in enumerate(sc.virtual_objects):
        f = f"virtual_objects[{i}]"
        if vo.name == "object":
            raise _FieldError(f"{f}.name", "'object' is reserved for the grasped object")
        if vo.name in vo_names[:i]:
            raise _FieldError(
                f"{f}.name",
                f"duplicate virtual object name {vo.name!r} "
                f"(also virtual_objects[{vo_names.index(vo.name)}].name)",
            )
        sc.arm_index(vo.arm, f"{f}.arm")
    _check_block(sc.compliance.object, l, "compliance.object")
    for name, block in sc.compliance.virtual_objects.items():
        if name not in vo_names:
            raise _FieldError(
                f"compliance.virtual_objects.{name}",
                f"no virtual object named {name!r}; virtual objects are "
                f"{', '.join(vo_names) or '(none)'}",
            )
        _check_block(block, l, f"compliance.virtual_objects.{name}")
    for name in vo_names:
        if name not in sc.compliance.virtual_objects:
            raise _FieldError("compliance.virtual_objects", f"missing the compliance of {name!r}")
    bounds = sc.stiffness.bounds
    if isinstance(bounds, list) and len(bounds) != sc.n_joints:
        raise _FieldError(
            "stiffness.bounds",
            f"needs one [k_min, k_max] pair per joint ({sc.n_joints}), got {len(bounds)}",
        )
    for lo, hi in sc.stiffness.bounds_for(sc.n_joints) or []:
        if lo > hi:
            raise _FieldError("stiffness.bounds", f"k_min = {lo} exceeds k_max = {hi}")
    for name in sc.weights:
        if name != "object" and name not in vo_names:
            raise _FieldError(
                f"weights.{name}",
                f"unknown block {name!r}; blocks are {', '.join([*vo_names, 'object'])}",
            )
    damping = damping_problem(sc, vo_names, l)
    if damping is not None:
        raise _FieldError(*damping)
    return vo_names


def check_loads(sc: Any, vo_names: list[str]) -> None:
    """Check ``load`` and ``simulation.load``: l numbers per wrench, known virtual objects."""
    l = sc.task_dim
    what = "[fx, fy, m]" if l == 3 else "[fx, fy, fz, mx, my, mz]"
    for key, load in (("load", sc.load), ("simulation.load", sc.simulation.get("load"))):
        if load is None:
            continue
        if key == "simulation.load":
            try:
                load = LoadSpec.model_validate(load)
            except ValidationError as exc:
                err = exc.errors()[0]
                where = ".".join(str(p) for p in err["loc"])
                raise _FieldError(f"{key}.{where}" if where else key, err["msg"]) from None
        if not isinstance(load, LoadSpec):
            raise _FieldError(key, "must be a mapping with keys object, virtual_objects, squeeze")
        if load.object is not None and len(load.object) != l:
            raise _FieldError(
                f"{key}.object", f"must be {l} numbers {what}, got {len(load.object)}"
            )
        for name, w in load.virtual_objects.items():
            if name not in vo_names:
                raise _FieldError(
                    f"{key}.virtual_objects.{name}",
                    f"no virtual object named {name!r}; virtual objects are "
                    f"{', '.join(vo_names) or '(none)'}",
                )
            if len(w) != l:
                raise _FieldError(
                    f"{key}.virtual_objects.{name}", f"must be {l} numbers {what}, got {len(w)}"
                )


class _FieldError(ValueError):
    """A cross-field validation error that knows its field path (see ``load``)."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


def block_matrix(block: Block, l: int) -> np.ndarray:
    """A compliance block as an (l, l) array (a list of l numbers is its diagonal)."""
    a = np.asarray(block, dtype=float)
    return np.diag(a) if a.ndim == 1 else a


def _check_block(block: Block, l: int, field: str) -> None:
    shape = _shape(block)
    if shape not in ((l,), (l, l)):
        raise _FieldError(
            field, f"must be {l} numbers (a diagonal) or a {l}×{l} matrix, got {_describe(block)}"
        )
    c = block_matrix(block, l)
    if not np.allclose(c, c.T, rtol=1e-9, atol=1e-15):
        raise _FieldError(field, "compliance matrix must be symmetric")
    eig = np.linalg.eigvalsh(c)
    if eig.max() <= 0.0 or eig.min() < -1e-12 * eig.max():
        raise _FieldError(
            field,
            f"compliance must be positive semi-definite and non-zero (eigenvalues "
            f"{np.array2string(eig, precision=3)})",
        )


def _shape(block: Block) -> tuple[int, ...] | None:
    """(n,) for n numbers, (r, c) for r rows of c numbers, None for ragged rows."""
    if all(not isinstance(x, list | tuple) for x in block):
        return (len(block),)
    lengths = {len(r) for r in block}  # type: ignore[arg-type]
    return (len(block), lengths.pop()) if len(lengths) == 1 else None


def _describe(block: Block) -> str:
    shape = _shape(block)
    if shape is None:
        return "rows of lengths " + ", ".join(str(len(r)) for r in block)  # type: ignore[arg-type]
    if len(shape) == 1:
        return f"{shape[0]} number{'s' if shape[0] != 1 else ''}"
    return f"a {shape[0]}×{shape[1]} matrix"
