"""Compliance atlases: a scenario swept over object poses and C* scalings, every sample
re-closed and analysed, stored as a Parquet dataset, in-process or on Dask
(docs/sweeps.md)."""

import sys
import types
from typing import Any

from mpcc.sweep.runner import SweepSummary, compute_chunk, sweep
from mpcc.sweep.spec import SweepError, SweepSpec, builtin_sweeps, load_sweep
from mpcc.sweep.store import read_samples

__all__ = [
    "SweepError",
    "SweepSpec",
    "SweepSummary",
    "builtin_sweeps",
    "compute_chunk",
    "load_sweep",
    "read_samples",
    "sweep",
]


class _CallableModule(types.ModuleType):
    """``mpcc.sweep(spec, out, ...)`` calls :func:`sweep` even where ``mpcc.sweep`` names
    this package."""

    def __call__(self, *args: Any, **kwargs: Any) -> SweepSummary:
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
