"""Optional scenario sections for the synthesis methods: ``stiffness`` and ``load``.

```yaml
stiffness:                 # N·m/rad; every key optional
  posture: 12.0            # exact: stiffness of the self-motions no point sees
  internal: 12.0           # exact: stiffness of the internal (squeeze) directions
  bounds: [0.1, 1000.0]    # diagonal: [k_min, k_max] for every joint, or m such pairs
load:                      # the declared load, at each body's frame origin
  frame: world                        # world axes (default), or body: each body's axes at t = 0
  object: [-5.0, -50.0, 0.0]          # [fx, fy, m] on the object, N, N, N·m
  virtual_objects: {vo1: [0, 1, 0]}   # on virtual objects' points
  squeeze: 10.0                       # internal force pressing the contacts, N
```
Defaults of ``posture``/``internal`` are the task's stiffness scale (see
:mod:`mpcc.methods.exact`); the default ``bounds`` span 1e-3 to 1e3 times it.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from mpcc.scenario.schema_types import Finite, NonNegative, Positive


def _pair_or_pairs(v: Any) -> Any:
    if hasattr(v, "tolist"):
        v = v.tolist()
    if v is None:
        return v
    if not isinstance(v, list | tuple) or not v:
        raise ValueError("must be [k_min, k_max] or a list of such pairs, one per joint")
    return v


Pair = tuple[Positive, Positive]


class StiffnessSpec(BaseModel):
    """Options of the synthesis methods, N·m/rad."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    posture: Positive | None = None
    internal: Positive | None = None
    bounds: Annotated[Pair | list[Pair] | None, BeforeValidator(_pair_or_pairs)] = None

    def bounds_for(self, m: int) -> list[tuple[float, float]] | None:
        """Per-joint bounds for m joints, or None when not given."""
        if self.bounds is None:
            return None
        if isinstance(self.bounds, tuple):
            return [self.bounds] * m
        return list(self.bounds)


Wrench = Annotated[list[Finite], Field(min_length=1)]


class LoadSpec(BaseModel):
    """The declared load: wrenches at each body's frame origin, in world axes, or with
    ``frame: body`` in the body's axes at t = 0 (the closed posture; a dead load: the
    wrench keeps its world direction as the body turns, it does not follow the body)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    frame: Literal["world", "body"] = "world"
    object: Wrench | None = None
    virtual_objects: dict[str, Wrench] = Field(default_factory=dict)
    squeeze: NonNegative = 0.0
