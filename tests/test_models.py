"""Contacts, grasp matrices and the paper's rank assumptions."""

from __future__ import annotations

import numpy as np
import pytest

import mpcc
from mpcc.models import PLANAR, SPATIAL, contact_model, contact_types, transmission_placement
from tests.scenarios import builtin_dict


@pytest.mark.parametrize(
    ("name", "l_c"), [("frictionless", 1), ("point_with_friction", 2), ("rigid", 3)]
)
def test_planar_contacts_transmit_the_documented_components(name: str, l_c: int) -> None:
    c = contact_model(PLANAR, name)
    assert c.n_transmitted == l_c
    np.testing.assert_allclose(c.H @ c.H.T, np.eye(l_c))
    if name == "frictionless":  # the normal force only: y of the transmission frame
        np.testing.assert_allclose(c.H, [[0.0, 1.0, 0.0]])


def test_spatial_contact_set_is_ready() -> None:
    assert contact_types(SPATIAL) == ("frictionless", "point_with_friction", "soft_finger", "rigid")
    assert [contact_model(SPATIAL, n).n_transmitted for n in contact_types(SPATIAL)] == [1, 3, 4, 6]


def test_unknown_contact_lists_the_valid_types() -> None:
    with pytest.raises(mpcc.ModelError, match="frictionless, point_with_friction, rigid"):
        contact_model(PLANAR, "glue")


@pytest.mark.parametrize("angle", [0.0, 0.7, 2.5, -1.9])
def test_transmission_frame_is_orthonormal_with_the_normal_on_its_normal_axis(angle: float) -> None:
    n = np.array([np.cos(angle), np.sin(angle)])
    M = transmission_placement(PLANAR, np.array([0.1, -0.2]), n)
    R = M.rotation
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
    assert np.isclose(np.linalg.det(R), 1.0)
    np.testing.assert_allclose(R[:2, 1], n)
    n3 = np.array([0.3, -0.4, 0.866])
    n3 /= np.linalg.norm(n3)
    M3 = transmission_placement(SPATIAL, np.zeros(3), n3)
    np.testing.assert_allclose(M3.rotation[:, 2], n3)
    np.testing.assert_allclose(M3.rotation.T @ M3.rotation, np.eye(3), atol=1e-15)


def test_S_transpose_moves_the_object_twist_to_the_contact_point() -> None:
    """v_c = Rᵀ (v + ω × p), ω unchanged: the closed form of S_okᵀ for a planar body."""
    system = mpcc.build_system(mpcc.scenario_from_dict(builtin_dict()))
    g = system.grasps[0]
    R = g.placement.rotation[:2, :2]
    p = g.placement.translation[:2]
    twist = np.array([0.3, -0.2, 0.7])
    v = twist[:2] + twist[2] * np.array([-p[1], p[0]])
    np.testing.assert_allclose(g.S_T(system.robot) @ twist, np.r_[R.T @ v, twist[2]], atol=1e-15)


def test_two_frictionless_contacts_cannot_hold_a_planar_object() -> None:
    d = builtin_dict()
    for g in d["grasps"]:
        g["contact"] = "frictionless"
    with pytest.raises(mpcc.ModelError, match=r"two frictionless .* rank G_o = 1 < 3") as info:
        mpcc.prepare(mpcc.scenario_from_dict(d))  # opposite normals: both along x
    assert info.value.field == "grasps"
    d["grasps"][1]["normal"] = [-1.0, -1.0]  # no longer parallel: still no moment balance
    with pytest.raises(mpcc.ModelError, match=r"rank G_o = 2 < 3"):
        mpcc.prepare(mpcc.scenario_from_dict(d))


def test_a_stretched_arm_is_singular_towards_its_contact() -> None:
    """An arm stretched straight at its contact cannot move its tip along its own axis, so
    its tip Jacobian towards the contact has rank 1 < l_c = 2."""
    d = builtin_dict()
    arm = d["arms"][0]
    arm["q"] = [0.0] * 5
    arm["base"] = [-1.2, 0.7, 0.0]  # pointing along +x, tip at (-0.2, 0.7): the grasp point
    with pytest.raises(mpcc.ModelError, match=r"arm 'arm1' is singular towards its contact"):
        mpcc.prepare(mpcc.scenario_from_dict(d))


def test_grasp_of_the_builtin_satisfies_the_seed_assumptions() -> None:
    _, _, mats = mpcc.prepare(mpcc.load_scenario("planar-collision-avoidance"))
    assert np.linalg.matrix_rank(mats.G_o) == 3
    assert np.linalg.matrix_rank(mats.beta_o) == 4
    assert mats.beta.shape == (10, 10)
    assert mats.G.shape == (10, 6)
    assert mats.points == ["vo1", "object"]
