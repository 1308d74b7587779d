"""The simulation's errors (re-exported by :mod:`mpcc.simulation.config`)."""

from __future__ import annotations

from mpcc.errors import MpccError


class SimulationError(MpccError):
    """Bad simulation settings, or a simulation that cannot run."""


class SimulationDivergedError(SimulationError):
    """A run diverged (the command line's exit status 3, after printing the result)."""

    exit_code = 3
