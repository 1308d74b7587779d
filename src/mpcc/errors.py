"""The exception tree of mpcc.

Every error that a user's input can cause is an :class:`MpccError`. The command-line
interface prints ``str(error)`` as one line on standard error and exits non-zero, so each
message names the offending field and the problem, e.g.
``arms[0].links[2].length: must be greater than 0, got -0.2``.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np


class MpccError(Exception):
    """Base class of every error mpcc raises on purpose.

    Args:
        message: What is wrong, in one line.
        field: Dotted path of the scenario field (or option) at fault, when there is one,
            e.g. ``"grasps[1].normal"``. It prefixes the message.
    """

    exit_code: int = 2

    def __init__(self, message: str, *, field: str | None = None) -> None:
        self.message = message
        self.field = field
        super().__init__(f"{field}: {message}" if field else message)


class ScenarioError(MpccError):
    """The scenario file is malformed, incomplete or holds impossible values."""


class ModelError(MpccError):
    """The scenario is well formed but the mechanism it describes violates an assumption
    of the method (e.g. the grasp cannot control every object coordinate)."""


class ClosureError(ModelError):
    """The arms' tips do not reach the grasp points and inverse kinematics cannot close
    the chain."""


class MethodError(MpccError):
    """A synthesis method is unknown, or cannot be applied to this scenario."""


class MeasurementError(MethodError):
    """A controller's measurement (joint angles q, velocities dq) is unusable: the wrong
    size, or a NaN or an infinity (the message names the input and the joint)."""


class NumericalError(MpccError):
    """A numerical computation failed on input that passed every check: a singular or
    non-converging factorisation, an overflow. The message says what was being computed."""


NUMERICAL_FAILURES = (np.linalg.LinAlgError, FloatingPointError, OverflowError, ZeroDivisionError)
"""Exceptions that mean "the arithmetic broke down", not "the code is wrong"."""


@contextmanager
def computing(what: str) -> Iterator[None]:
    """Turn a numerical failure inside the block into a :class:`NumericalError`.

    Args:
        what: What the block computes, e.g. ``"closing the chain"``; the message reads
            ``numerical failure while closing the chain (LinAlgError: Singular matrix)``.
    """
    try:
        yield
    except MpccError:
        raise
    except NUMERICAL_FAILURES as exc:
        detail = " ".join(str(exc).split()) or "no detail"
        raise NumericalError(
            f"numerical failure while {what} ({type(exc).__name__}: {detail}); "
            "check the scenario's magnitudes"
        ) from exc


__all__ = [
    "ClosureError",
    "MeasurementError",
    "MethodError",
    "ModelError",
    "MpccError",
    "NumericalError",
    "ScenarioError",
    "computing",
]
