r"""Task spaces: which components of a 6-D twist a problem keeps.

Pinocchio orders a twist (and a wrench) as :math:`[v; \omega]`: linear part first, then
angular, the same order as the scenario contract. A planar problem keeps
:math:`[v_x, v_y, \omega_z]` (rows 0, 1, 5), a spatial one all six. Because planar motions
form a subalgebra closed under planar rigid transformations, restricting a 6×6 adjoint to
those rows and columns is exact for planar motions, so all algebra is written once for any
task dimension l.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mpcc.types import Matrix

_ALL_ROWS = (0, 1, 2, 3, 4, 5)


@dataclass(frozen=True)
class TaskSpace:
    """A subset of the six twist components.

    Attributes:
        name: ``"planar"`` or ``"spatial"``.
        rows: Indices into Pinocchio's ``[v; ω]`` 6-vector.
        labels: Component names, for tables and plots.
        units: SI unit of each displacement component.
    """

    name: str
    rows: tuple[int, ...]
    labels: tuple[str, ...]
    units: tuple[str, ...]

    @property
    def dim(self) -> int:
        """Task dimension l."""
        return len(self.rows)

    def select(self, m6: Matrix) -> Matrix:
        """Rows of a ``(6, k)`` matrix that belong to this task space, shape ``(l, k)``."""
        return m6[list(self.rows)]

    def adjoint(self, placement: pin.SE3) -> Matrix:
        r"""Twist transform of a placement restricted to the task space, shape ``(l, l)``.

        For :math:`T = (R, p)` mapping frame b to frame a, returns
        :math:`\mathrm{Ad}_T = \begin{bmatrix} R & [p]_\times R \\ 0 & R \end{bmatrix}`
        restricted, which maps a twist expressed in b to the same twist expressed in a.
        """
        if self.rows == _ALL_ROWS:  # nothing to restrict (indexing would cost ~5 µs)
            return np.asarray(placement.action)
        rows = list(self.rows)
        return np.asarray(placement.action)[np.ix_(rows, rows)]


PLANAR = TaskSpace("planar", (0, 1, 5), ("x", "y", "phi"), ("m", "m", "rad"))
SPATIAL = TaskSpace(
    "spatial",
    (0, 1, 2, 3, 4, 5),
    ("x", "y", "z", "rx", "ry", "rz"),
    ("m", "m", "m", "rad", "rad", "rad"),
)


def planar_placement(x: float, y: float, angle: float) -> pin.SE3:
    """The SE(3) placement of a planar pose ``[x, y, angle]`` (m, m, rad)."""
    return pin.SE3(pin.utils.rotate("z", angle), np.array([x, y, 0.0]))


def rot2(angle: float) -> Matrix:
    """The 2-D rotation matrix of ``angle`` (rad), ``(2, 2)``."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def planar_angle(rotation: Matrix) -> float:
    """The angle about z (rad) of a rotation matrix ``(3, 3)`` or ``(2, 2)`` in the plane."""
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


def force_unit(unit: str) -> str:
    """Unit of the generalised force conjugate to a displacement unit."""
    return {"m": "N", "rad": "N·m"}[unit]
