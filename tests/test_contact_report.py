"""The contacts of `mpcc solve`: forces at the loaded equilibrium, friction, internal force.

The report is checked against the object's own equilibrium, summed in world axes from
the contact points and transmission frames (not from the grasp matrix): the contact forces
balance the declared load (and the weight), and the internal part has no resultant. The
friction coefficients come from the scenario or, by default, from the contact type.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import mpcc
from mpcc.analysis.spatial_statics import statics_for
from mpcc.contacts import contact_type
from mpcc.report.json import solution_to_dict
from mpcc.solve import declared_load, prepare
from tests.scenarios import builtin_dict


def _world_wrenches(system: mpcc.DualArmSystem, pose, forces: list[np.ndarray]) -> np.ndarray:
    """Resultant force and moment about the object's origin, world axes, of per-contact
    forces given in transmission axes (spatial: ``(6,)``; planar ``(3,)`` as [fx, fy, m])."""
    total = np.zeros(6)
    for g, f in zip(system.grasps, forces, strict=True):
        frame = pose * g.placement
        R, p = np.asarray(frame.rotation), np.asarray(frame.translation - pose.translation)
        f6 = np.r_[f[:2], 0.0, 0.0, 0.0, f[2]] if f.size == 3 else f
        force, moment = R @ f6[:3], R @ f6[3:]
        total += np.r_[force, moment + np.cross(p, force)]
    return total


def _per_contact(system: mpcc.DualArmSystem, entries: list[dict], key: str) -> list[np.ndarray]:
    """An entry's transmitted components back in full transmission axes."""
    return [g.contact.H.T @ np.asarray(e[key]) for g, e in zip(system.grasps, entries, strict=True)]


def _planar(**changes: object) -> mpcc.Scenario:
    data = builtin_dict()
    for k, v in changes.items():
        data[k] = v
    sc = mpcc.scenario_from_dict(data)
    assert isinstance(sc, mpcc.Scenario)
    return sc


@pytest.fixture(scope="module")
def paper_load_aware() -> mpcc.Solution:
    return mpcc.solve("planar-collision-avoidance", "load-aware")


def test_load_aware_reports_its_contacts_at_the_top_level(
    paper_load_aware: mpcc.Solution,
) -> None:
    out = json.loads(json.dumps(solution_to_dict(paper_load_aware), allow_nan=False))
    assert "contacts" not in out["details"]
    contacts = out["contacts"]
    assert [c["arm"] for c in contacts] == ["arm1", "arm2"]
    mu = contact_type("point_with_friction").friction
    for c in contacts:
        assert c["friction"] == mu
        assert c["required_friction"] == pytest.approx(c["tangential_force"] / c["normal_force"])
        assert c["friction_usage"] == pytest.approx(c["required_friction"] / mu)
        assert c["torsional_moment"] is None and c["torsional_usage"] is None
    # the paper's 50 N needs more friction than any plausible mu without more squeeze
    np.testing.assert_allclose(
        [c["required_friction"] for c in contacts], [1.236, 1.616], atol=5e-4
    )


def test_planar_contact_forces_balance_the_load_and_the_internal_part_none() -> None:
    sc = _planar()
    sol = mpcc.solve(sc, "load-aware")
    system, closure, _ = prepare(sc)
    load = declared_load(sc, system, closure.q)
    eq = statics_for(system, closure.q, sol.K_j, load).solve()
    assert sol.contacts.entries is not None
    f = _per_contact(system, sol.contacts.entries, "internal_force")
    lam = np.asarray(eq.contact_forces)
    full = [g.contact.H.T @ x for g, x in zip(system.grasps, np.split(lam, [2]), strict=True)]
    w = _world_wrenches(system, eq.object_pose, full)
    F = np.asarray(load.object)  # [fx, fy, m] on the object, world axes
    np.testing.assert_allclose(w[[0, 1, 5]], -F, rtol=0, atol=1e-6 * np.abs(F).max())
    scale = np.abs(lam).max()
    np.testing.assert_allclose(_world_wrenches(system, eq.object_pose, f), 0.0, atol=1e-9 * scale)
    assert min(x[1] for x in f) > 0  # the squeeze presses at both contacts


def test_a_pure_squeeze_is_all_internal() -> None:
    """A squeeze alone holds the chain at its reference (the feed-forward torque balances
    it there): the contact forces are the squeeze, all of them internal. (`exact`'s K_j
    holds 2 N; at 10 N the squeeze's geometric stiffness buckles it.)"""
    sc = _planar(load={"squeeze": 2.0})
    sol = mpcc.solve(sc, "exact")
    assert sol.contacts.entries is not None
    for c in sol.contacts.entries:
        assert c["tangential_force"] == pytest.approx(0.0, abs=1e-9)
        np.testing.assert_allclose(c["internal_force"], [0.0, c["normal_force"]], atol=1e-9)
        assert c["friction_usage"] == pytest.approx(0.0, abs=1e-9)
    assert max(float(c["normal_force"]) for c in sol.contacts.entries) == pytest.approx(
        2.0, rel=1e-9
    )


def test_declared_friction_replaces_the_default() -> None:
    data = builtin_dict()
    data["grasps"][0]["friction"] = 1.5
    sol = mpcc.solve(mpcc.scenario_from_dict(data), "load-aware")
    assert sol.contacts.entries is not None
    first, second = sol.contacts.entries
    assert first["friction"] == 1.5 and second["friction"] == 0.5
    assert first["friction_usage"] == pytest.approx(first["required_friction"] / 1.5)


@pytest.mark.parametrize(
    ("contact", "key", "message"),
    [
        (
            "rigid",
            "friction",
            "grasps[0].friction: applies to point_with_friction, soft_finger, not rigid",
        ),
        (
            "frictionless",
            "friction",
            "applies to point_with_friction, soft_finger, not frictionless",
        ),
        (
            "point_with_friction",
            "torsional_friction",
            "grasps[0].torsional_friction: applies to soft_finger, not point_with_friction",
        ),
    ],
)
def test_friction_a_contact_cannot_use_is_refused(contact: str, key: str, message: str) -> None:
    data = builtin_dict("dual-panda-box")
    data["grasps"][0].update({"contact": contact, key: 0.3})
    with pytest.raises(mpcc.ScenarioError, match=re.escape(message)):
        mpcc.scenario_from_dict(data)


def test_spatial_contacts_carry_the_weight_with_torsion_for_a_soft_finger() -> None:
    """dual-panda-box with the left fingertip a soft finger: the contact forces at the
    equilibrium under the box's weight sum to −m g, the internal part to nothing, and the
    soft finger's torsion is reported against its torsional friction."""
    data = builtin_dict("dual-panda-box")
    data["grasps"][0].update({"contact": "soft_finger", "torsional_friction": 0.01})
    sc = mpcc.scenario_from_dict(data)
    sol = mpcc.solve(sc, "exact")
    assert sol.contacts.entries is not None
    system, closure, _ = prepare(sc)
    load = declared_load(sc, system, closure.q)
    eq = statics_for(system, closure.q, sol.K_j, load).solve()
    lam = np.asarray(eq.contact_forces)
    full = [g.contact.H.T @ x for g, x in zip(system.grasps, np.split(lam, [4]), strict=True)]
    weight = sc.object.mass * np.asarray(sc.gravity)
    w = _world_wrenches(system, eq.object_pose, full)
    np.testing.assert_allclose(w[:3], -weight, rtol=0, atol=1e-6 * np.linalg.norm(weight))
    internal = _per_contact(system, sol.contacts.entries, "internal_force")
    np.testing.assert_allclose(
        _world_wrenches(system, eq.object_pose, internal), 0.0, atol=1e-9 * np.abs(lam).max()
    )
    soft, rigid = sol.contacts.entries
    assert soft["torsional_moment"] == pytest.approx(full[0][5])
    if soft["normal_force"] > 0:
        assert soft["torsional_usage"] == pytest.approx(
            abs(full[0][5]) / soft["normal_force"] / 0.01
        )
    assert rigid["friction"] is None and rigid["friction_usage"] is None
    assert len(rigid["internal_force"]) == 6
