"""The result of a spatial run: :class:`~mpcc.simulation.result.SimulationResult` in 6-D.

Same fields as a planar run, with 6-vectors: displacements [dx, dy, dz, rx, ry, rz]
(m, rad) of each controlled body in its own frame at t = 0 (the object's too: for an
object whose frame is aligned with the world, as in ``baxter-wall``, these are world axes),
loads [fx, fy, fz, mx, my, mz] (N, N·m, world axes). ``history.clearance`` holds one column
per arm that passes a wall hole (``info["clearance_arms"]``), ``history.positions`` per arm
its joint origins and tip, ``(n_a + 1, 3)`` m.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from mpcc.simulation.result import SimulationResult


@dataclass
class SpatialSimulationResult(SimulationResult):
    """A :class:`SimulationResult` whose vectors are spatial (l = 6)."""

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: the planar keys, spatial units and ``kind: spatial``."""
        out = super().to_dict()
        out["kind"] = "spatial"
        out["units"] = {
            "displacement": ["m", "m", "m", "rad", "rad", "rad"],
            "load": ["N", "N", "N", "N·m", "N·m", "N·m"],
            "clearance": "m",
            "time": "s",
        }
        return out
