"""Physically plausible magnitudes of a scenario's numbers (docs/scenario.md, *Ranges*).

A number can be finite and well typed and still be no robot: a link of 1e20 m, a
compliance of 1e308 m/N. Such values overflow the kinematics and the linear algebra
downstream, so :func:`check_ranges` refuses them while loading, naming the field, before
any other check computes with them. Each rule bounds the magnitude of a field's numbers
(``|x| ≤ hi``) and, for sizes, masses and the like, the smallest non-zero magnitude
(``|x| ≥ lo``); a number that no rule names is bounded by :data:`ANY`.

The rules match a field's path with every list index written ``[]`` (a user-chosen name,
such as a virtual object's, stands for itself).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from mpcc.errors import ScenarioError


@dataclass(frozen=True)
class Range:
    """Allowed magnitudes of one kind of number.

    Attributes:
        hi: Largest allowed ``|x|``.
        lo: Smallest allowed non-zero ``|x|`` (0: any).
        unit: SI unit, for the message.
        what: What the number is, for the message (plural).
        diagonal_only_lo: In a matrix, ``lo`` applies to the diagonal only (off-diagonal
            entries of a compliance or an inertia may be small).
    """

    hi: float
    lo: float = 0.0
    unit: str = ""
    what: str = "numbers"
    diagonal_only_lo: bool = False


POSITION = Range(1e3, 0.0, "m", "positions and offsets")
SIZE = Range(1e3, 1e-6, "m", "lengths and sizes")
ANGLE = Range(1e3, 0.0, "rad", "angles")
POSE = Range(1e3, 0.0, "m or rad", "pose components")
JOINT = Range(1e3, 0.0, "rad or m", "joint values")
MASS = Range(1e6, 1e-6, "kg", "masses")
INERTIA = Range(1e6, 1e-12, "kg·m²", "inertias", diagonal_only_lo=True)
DIRECTION = Range(1e6, 0.0, "", "direction components")
COMPLIANCE = Range(1e6, 1e-12, "m/N, rad/(N·m)", "compliances", diagonal_only_lo=True)
WEIGHT = Range(1e6, 1e-6, "", "priority weights")
STIFFNESS = Range(1e9, 1e-6, "N·m/rad", "joint stiffnesses")
WRENCH = Range(1e6, 0.0, "N, N·m", "load components")
FORCE = Range(1e6, 0.0, "N", "forces")
GRAVITY = Range(1e3, 0.0, "m/s²", "gravity components")
TIME = Range(1e4, 1e-7, "s", "times")
ANY = Range(1e9, 0.0, "", "numbers")

_NAME = r"[^.\[\]]+"
RULES: list[tuple[str, Range]] = [
    (r"arms\[\]\.links\[\]\.length", SIZE),
    (r"arms\[\]\.links\[\]\.com", POSITION),
    (r"arms\[\]\.links\[\]\.mass", MASS),
    (r"arms\[\]\.links\[\]\.inertia", INERTIA),
    (r"arms\[\]\.base\[\]", POSE),
    (r"arms\[\]\.(q|q_init)\[\]", JOINT),
    (r"arms\[\]\.tip\.offset\[\]", POSITION),
    (r"arms\[\]\.tip\.rpy\[\]", ANGLE),
    (rf"(arms\[\]\.)?robot\.locked\.{_NAME}", JOINT),
    (r"arms\[\]\.robot\.base\[\]", POSE),
    (r"object\.pose\[\]", POSE),
    (r"object\.mass", MASS),
    (r"object\.inertia(\[\])*", INERTIA),
    (r"object\.shape\.(box\[\]|circle|sphere)", SIZE),
    (r"grasps\[\]\.point\[\]", POSITION),
    (r"grasps\[\]\.normal\[\]", DIRECTION),
    (r"virtual_objects\[\]\.(offset|point\[\])", POSITION),
    (r"virtual_objects\[\]\.rpy\[\]", ANGLE),
    (rf"compliance\.(object|virtual_objects\.{_NAME})(\[\])+", COMPLIANCE),
    (rf"weights\.{_NAME}", WEIGHT),
    (r"stiffness\.(posture|internal|bounds(\[\])+)", STIFFNESS),
    (rf"(simulation\.)?load\.(object\[\]|virtual_objects\.{_NAME}\[\])", WRENCH),
    (r"(simulation\.)?load\.squeeze", FORCE),
    (r"(simulation\.)?gravity\[\]", GRAVITY),
    (r"simulation\.(duration|timestep|record_interval|constraint_timeconst)", TIME),
    (r"simulation\.recompute_stiffness", TIME),
    (r"simulation\.link_radius", POSITION),
]
_COMPILED = [(re.compile(pattern), rule) for pattern, rule in RULES]
_NAMED_MAPS = re.compile(
    r"(compliance\.virtual_objects|weights|load\.virtual_objects|robot\.locked)$"
)


def rule_for(pattern_path: str) -> Range:
    """The range of a field given by its pattern path (indices ``[]``, names ``*``)."""
    for pattern, rule in _COMPILED:
        if pattern.fullmatch(pattern_path):
            return rule
    return ANY


def check_ranges(data: Any) -> None:
    """Refuse a number of implausible magnitude anywhere in a parsed scenario mapping.

    Only real numbers are judged (booleans, strings, NaN and infinity are left to the
    schema, whose messages say what is wrong with them).

    Raises:
        ScenarioError: On the first such number, naming its field, e.g.
            ``arms[0].links[1].length: 1e+20 m is not a plausible length or size; lengths
            and sizes must be within 1e-06 … 1000 m``.
    """
    for path, pattern, indices, x in _numbers(data, "", "", ()):
        rule = rule_for(pattern)
        size = abs(x)
        small = rule.lo > 0 and 0 < size < rule.lo
        if rule.diagonal_only_lo and len(indices) == 2 and indices[0] != indices[1]:
            small = False
        if size > rule.hi or small:
            unit = f" {rule.unit}" if rule.unit else ""
            span = f"{rule.lo:g} … {rule.hi:g}" if rule.lo else f"±{rule.hi:g}"
            raise ScenarioError(
                f"{x:g}{unit} is not physically plausible; {rule.what} must be within {span}{unit}",
                field=path,
            )


def _numbers(value: Any, path: str, pattern: str, indices: tuple[int, ...]) -> Iterator[Any]:
    """(path, pattern path, trailing list indices, number) of every real number."""
    if isinstance(value, bool):
        return
    if isinstance(value, int | float):
        if isinstance(value, float) and not math.isfinite(value):
            return
        yield path, pattern, indices, float(value)
        return
    if isinstance(value, dict):
        named = bool(_NAMED_MAPS.search(pattern))
        for key, item in value.items():
            if not isinstance(key, str):
                continue
            sub = f"{path}.{key}" if path else key
            name = _plain(key) if named else key
            pat = f"{pattern}.{name}" if pattern else name
            yield from _numbers(item, sub, pat, ())
        return
    if isinstance(value, list | tuple):
        for i, item in enumerate(value):
            yield from _numbers(item, f"{path}[{i}]", f"{pattern}[]", (*indices, i))


def _plain(key: str) -> str:
    """A user-chosen name as it may appear in a pattern path (no dots or brackets)."""
    return re.sub(r"[.\[\]]", "_", key) or "_"


def check_stiffness_magnitude(K: Any, field: str = "stiffness") -> None:
    """Refuse a given joint stiffness whose largest entry lies outside :data:`STIFFNESS`
    (an all-zero K_j is allowed: every motion is then free, which the analysis reports).

    Raises:
        ScenarioError: Naming ``field``.
    """
    top = float(np.abs(np.asarray(K, dtype=float)).max(initial=0.0))
    if top == 0.0 or STIFFNESS.lo <= top <= STIFFNESS.hi:
        return
    raise ScenarioError(
        f"largest entry {top:g} N·m/rad is not physically plausible; joint stiffnesses must "
        f"be within {STIFFNESS.lo:g} … {STIFFNESS.hi:g} N·m/rad",
        field=field,
    )
