"""Small sweep specs shared by the sweep tests."""

from __future__ import annotations

from typing import Any


def small_spec(chunk_size: int = 7, **extra: Any) -> dict[str, Any]:
    """24 reachable poses (4 x, 3 y, 2 angles) and 2 C* scales of planar-collision-avoidance;
    y = +0.4 m puts the box out of reach (closure fails)."""
    return {
        "name": "small",
        "scenario": "planar-collision-avoidance",
        "methods": ["exact", "paper"],
        "vary": {
            "pose": {
                "grid": {
                    "x": {"start": -0.15, "stop": 0.15, "num": 4},
                    "y": {"start": -0.2, "stop": 0.4, "num": 3},
                    "angle": {"start": -0.3, "stop": 0.3, "num": 2},
                }
            },
            "compliance_scale": [0.5, 2.0],
        },
        "chunk_size": chunk_size,
        **extra,
    }
