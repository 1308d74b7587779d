"""The sweep spec: which scenario, which methods, and what varies (see docs/sweeps.md).

A sweep is a list of samples, each a deterministic function of its index: the object's
pose offset (from a grid or from a counter-based hash of ``(seed, index)``) and a factor
on C*. Nothing about a sample depends on which chunk, worker or run computes it.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from mpcc.errors import ScenarioError
from mpcc.scenario.schema import PlanarContact
from mpcc.sweep.seeds import uniform

METHODS: tuple[Literal["exact", "paper"], ...] = ("exact", "paper")
"""The methods a sweep evaluates (the compiled ones)."""
POSE_AXES = ("x", "y", "angle")
"""The planar pose offsets, m, m, rad (added to the scenario's ``object.pose``)."""
SPATIAL_AXES = ("x", "y", "z", "rx", "ry", "rz")
"""The spatial pose offsets: a translation (m) added to the object's position and a
rotation vector (rad) composed in world axes with its rotation."""
ALL_AXES = ("x", "y", "z", "angle", "rx", "ry", "rz")


MethodName = Literal["exact", "paper"]


class SweepError(ScenarioError):
    """A sweep spec is malformed or names something that does not exist."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Axis(_Strict):
    """Evenly spaced values ``numpy.linspace(start, stop, num)``."""

    start: float
    stop: float
    num: Annotated[int, Field(ge=1, le=100_000)]

    def values(self) -> np.ndarray:
        return np.linspace(self.start, self.stop, self.num)


class PoseGrid(_Strict):
    """A grid of object pose offsets; an axis left out stays at 0 (``angle`` planar;
    ``z``, ``rx``, ``ry``, ``rz`` spatial)."""

    x: Axis | None = None
    y: Axis | None = None
    z: Axis | None = None
    angle: Axis | None = None
    rx: Axis | None = None
    ry: Axis | None = None
    rz: Axis | None = None


class PoseRandom(_Strict):
    """``samples`` uniform offsets in the given ranges ``[low, high]``, seeded."""

    samples: Annotated[int, Field(ge=1, le=10**10)]
    seed: Annotated[int, Field(ge=0)] = 0
    x: tuple[float, float] = (0.0, 0.0)
    y: tuple[float, float] = (0.0, 0.0)
    z: tuple[float, float] = (0.0, 0.0)
    angle: tuple[float, float] = (0.0, 0.0)
    rx: tuple[float, float] = (0.0, 0.0)
    ry: tuple[float, float] = (0.0, 0.0)
    rz: tuple[float, float] = (0.0, 0.0)


class PoseSpec(_Strict):
    """The object's pose offsets: ``grid`` or ``random`` (neither: the scenario's pose)."""

    grid: PoseGrid | None = None
    random: PoseRandom | None = None

    @model_validator(mode="after")
    def _one(self) -> PoseSpec:
        if self.grid is not None and self.random is not None:
            raise ValueError("give grid or random, not both")
        return self

    @property
    def source(self) -> PoseGrid | PoseRandom:
        return self.random or self.grid or PoseGrid()


class Vary(_Strict):
    """What varies between samples."""

    pose: PoseSpec = Field(default_factory=PoseSpec)
    compliance_scale: list[Annotated[float, Field(gt=0)]] = Field(default_factory=lambda: [1.0])
    compliance_blocks: dict[str, list[Annotated[float, Field(gt=0)]]] = Field(default_factory=dict)
    virtual_object_offsets: dict[str, list[Annotated[float, Field(ge=0)]]] = Field(
        default_factory=dict
    )
    contacts: list[list[PlanarContact]] = Field(default_factory=list)

    @model_validator(mode="after")
    def _not_empty(self) -> Vary:
        if not self.compliance_scale:
            raise ValueError("compliance_scale: give at least one factor")
        for name, values in self.virtual_object_offsets.items():
            if not values:
                raise ValueError(f"virtual_object_offsets.{name}: give at least one offset")
        for name, values in self.compliance_blocks.items():
            if not values:
                raise ValueError(f"compliance_blocks.{name}: give at least one factor")
        return self

    def design(self) -> list[tuple[str, np.ndarray]]:
        """The non-pose factors, each a column name and its values, in index order."""
        out = [("compliance_scale", np.asarray(self.compliance_scale, dtype=float))]
        for name, values in sorted(self.compliance_blocks.items()):
            out.append((f"compliance_scale_{name}", np.asarray(values, dtype=float)))
        for name, values in sorted(self.virtual_object_offsets.items()):
            out.append((f"vo_offset_{name}", np.asarray(values, dtype=float)))
        if self.contacts:
            out.append(("contacts", np.arange(len(self.contacts), dtype=float)))
        return out


class ClosureSpec(_Strict):
    """The closure from ``starts`` postures per pose: the scenario's, then seeded
    perturbations of it (:func:`mpcc.sweep.seeds.start_postures`); of the starts that
    close, ``keep`` picks one. ``max_iterations`` and ``tol``: the planar Newton's."""

    max_iterations: Annotated[int, Field(ge=1, le=10_000)] = 200
    tol: Annotated[float, Field(gt=0)] = 1e-12
    starts: Annotated[int, Field(ge=1, le=64)] = 1
    spread: Annotated[float, Field(gt=0, le=math.pi)] = 0.5
    seed: Annotated[int, Field(ge=0)] = 0
    keep: Literal["nearest", "first"] = "nearest"


class SweepSpec(_Strict):
    """A sweep over a planar scenario (docs/sweeps.md)."""

    name: str = "sweep"
    description: str = ""
    scenario: str
    methods: list[MethodName] = Field(default_factory=lambda: list(METHODS))
    vary: Vary = Field(default_factory=Vary)
    closure: ClosureSpec = Field(default_factory=ClosureSpec)
    extra_columns: list[Literal["torque"]] = Field(default_factory=list)
    chunk_size: Annotated[int, Field(ge=1, le=10**7)] = 4096

    @model_validator(mode="after")
    def _distinct_methods(self) -> SweepSpec:
        if not self.methods or len(set(self.methods)) != len(self.methods):
            raise ValueError("methods: must name each of exact, paper at most once, at least one")
        return self

    # -- the samples --------------------------------------------------------------------
    @property
    def spatial(self) -> bool:
        """Whether the scenario is spatial (its file or built-in is read once per process)."""
        return scenario_kind(self.scenario) == "spatial"

    @property
    def pose_axes(self) -> tuple[str, ...]:
        """:data:`SPATIAL_AXES` or :data:`POSE_AXES` (planar)."""
        return SPATIAL_AXES if self.spatial else POSE_AXES

    def check_axes(self) -> None:
        """Offsets only along the scenario's axes.

        Raises:
            SweepError: An axis of the other kind is given (naming it).
        """
        pose = self.vary.pose.source
        kind = "random" if isinstance(pose, PoseRandom) else "grid"
        for axis in ALL_AXES:
            value = getattr(pose, axis)
            given = value is not None if kind == "grid" else tuple(value) != (0.0, 0.0)
            if given and axis not in self.pose_axes:
                label = "spatial" if self.spatial else "planar"
                raise SweepError(
                    f"the scenario is {label}: its pose axes are {', '.join(self.pose_axes)}",
                    field=f"vary.pose.{kind}.{axis}",
                )

    def _grid_shape(self) -> tuple[int, ...]:
        pose = self.vary.pose.source
        assert isinstance(pose, PoseGrid)
        return tuple(getattr(pose, a).num if getattr(pose, a) else 1 for a in self.pose_axes)

    @property
    def n_poses(self) -> int:
        pose = self.vary.pose.source
        return pose.samples if isinstance(pose, PoseRandom) else int(np.prod(self._grid_shape()))

    @property
    def n_design(self) -> int:
        """Combinations of the non-pose factors per pose."""
        return int(np.prod([v.size for _n, v in self.vary.design()]))

    @property
    def n_samples(self) -> int:
        return self.n_poses * self.n_design

    @property
    def n_chunks(self) -> int:
        return -(-self.n_samples // self.chunk_size)

    def chunk_indices(self, chunk: int) -> np.ndarray:
        """The global sample indices of one chunk."""
        start = chunk * self.chunk_size
        return np.arange(start, min(start + self.chunk_size, self.n_samples), dtype=np.int64)

    def parameters(self, index: np.ndarray) -> dict[str, np.ndarray]:
        """The varied parameters of samples ``index`` ``(N,)``: ``offset_x`` (m),
        ``offset_y`` (m), ``offset_angle`` (rad) (spatial: ``offset_x`` … ``offset_rz``,
        :data:`SPATIAL_AXES`), ``compliance_scale`` (1), ``compliance_scale_<point>`` and
        ``vo_offset_<name>`` (m) per swept virtual object."""
        index = np.asarray(index, dtype=np.int64)
        design = self.vary.design()
        pose_i, design_i = np.divmod(index, self.n_design)
        pose = self.vary.pose.source
        out: dict[str, np.ndarray] = {}
        if isinstance(pose, PoseRandom):
            for d, axis in enumerate(self.pose_axes):
                lo, hi = getattr(pose, axis)
                out[f"offset_{axis}"] = lo + (hi - lo) * uniform(pose.seed, pose_i, d)
        else:
            ijk = np.unravel_index(pose_i, self._grid_shape())
            for axis, k in zip(self.pose_axes, ijk, strict=True):
                ax = getattr(pose, axis)
                out[f"offset_{axis}"] = ax.values()[k] if ax else np.zeros(index.size)
        ijk = np.unravel_index(design_i, tuple(v.size for _n, v in design))
        for (name, values), k in zip(design, ijk, strict=True):
            out[name] = values[k]
        return out

    def varied(self) -> list[str]:
        """Names of the parameter columns that take more than one value."""
        pose = self.vary.pose.source
        if isinstance(pose, PoseRandom):
            axes = self.pose_axes
            names = [f"offset_{a}" for a in axes if getattr(pose, a)[0] != getattr(pose, a)[1]]
        else:
            names = [
                f"offset_{a}"
                for a, n in zip(self.pose_axes, self._grid_shape(), strict=True)
                if n > 1
            ]
        return names + [n for n, v in self.vary.design() if v.size > 1]

    def fingerprint(self) -> str:
        """A hash of everything that decides the results (not name or description)."""
        data = self.model_dump(exclude={"name", "description"})
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=32)
def scenario_kind(scenario: str) -> str:
    """``planar`` or ``spatial``: the kind of a scenario file or built-in.

    Raises:
        ScenarioError: The scenario cannot be read (naming it).
    """
    from mpcc.scenario.load import load_any_scenario

    return str(load_any_scenario(scenario).kind)


def builtin_sweeps() -> dict[str, str]:
    """Names of the built-in sweeps, mapped to their one-line descriptions."""
    folder = resources.files("mpcc.sweep").joinpath("builtins")
    out = {}
    for entry in sorted(folder.iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".yaml"):
            data = yaml.safe_load(entry.read_text(encoding="utf-8"))
            out[entry.name[:-5]] = str(data.get("description", "")).strip()
    return out


def load_sweep(source: str | Path | dict) -> SweepSpec:
    """A sweep spec from a YAML/JSON file, a built-in's name or a mapping.

    Raises:
        SweepError: The file is missing or the spec does not validate (one line naming
            the field).
    """
    if isinstance(source, dict):
        return sweep_from_dict(source, "sweep")
    path = Path(source)
    if path.is_file():
        text, label = path.read_text(encoding="utf-8"), str(path)
    else:
        names = builtin_sweeps()
        if str(source) not in names:
            raise SweepError(
                f"no such file, and no built-in sweep has that name; built-ins are "
                f"{', '.join(names)}",
                field=str(source),
            )
        folder = resources.files("mpcc.sweep").joinpath("builtins")
        text, label = folder.joinpath(f"{source}.yaml").read_text(encoding="utf-8"), str(source)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = (str(exc).strip().splitlines() or ["syntax error"])[0]
        raise SweepError(f"not valid YAML: {first}", field=label) from None
    if not isinstance(data, dict):
        raise SweepError("a sweep spec must be a mapping of keys", field=label)
    return sweep_from_dict(data, label)


def sweep_from_dict(data: dict, label: str) -> SweepSpec:
    """Validate a parsed spec; the first problem as a one-line :class:`SweepError`."""
    try:
        return SweepSpec.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"] if not str(p).startswith(("function-", "Pose")))
        msg = str(err["msg"]).removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        raise SweepError(msg, field=loc or label) from None
