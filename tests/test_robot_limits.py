"""Joint limits on the models: ``Robot.position_limits`` and ``Robot.effort_limits``.

Checked against the URDF's ``<limit>`` elements read independently (``xml.etree``), in
the robot's joint order, also with the arms listed the other way round (a permuted model
order); planar arms have none (±inf).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import mpcc
from mpcc.models.build import build_system
from mpcc.scenario.robot_file import resolve_urdf
from mpcc.scenario.spatial import SpatialScenario
from tests.test_spatial import baxter_data, swapped


def _urdf_limits(path: str) -> dict[str, tuple[float, float, float]]:
    """joint name → (lower, upper, effort) from the file's ``<limit>`` elements."""
    out = {}
    for joint in ET.parse(path).getroot().iter("joint"):
        lim = joint.find("limit")
        if lim is not None:
            out[joint.get("name", "")] = tuple(
                float(lim.get(k, "nan")) for k in ("lower", "upper", "effort")
            )
    return out


@pytest.mark.parametrize("arms", ["scenario", "swapped"])
def test_limits_are_the_urdfs_in_joint_order(arms: str) -> None:
    data = baxter_data() if arms == "scenario" else swapped(baxter_data())
    sc = mpcc.scenario_from_dict(data)
    assert isinstance(sc, SpatialScenario)
    robot = build_system(sc).robot
    ref = _urdf_limits(str(resolve_urdf("baxter")))
    names = [j for a in sc.arms for j in a.joints]
    lo, hi = robot.position_limits()
    np.testing.assert_array_equal(lo, [ref[j][0] for j in names])
    np.testing.assert_array_equal(hi, [ref[j][1] for j in names])
    np.testing.assert_array_equal(robot.effort_limits(), [ref[j][2] for j in names])


def test_planar_arms_have_no_limits() -> None:
    robot = build_system(mpcc.load_scenario("planar-collision-avoidance")).robot
    lo, hi = robot.position_limits()
    assert np.all(np.isneginf(lo)) and np.all(np.isposinf(hi))
    assert np.all(np.isposinf(robot.effort_limits()))
