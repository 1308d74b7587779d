"""The contact-type registry (mpcc.contacts): every type complete, the layers reading it.

Each registered type is checked against what the other layers make of it (the constraint
matrices of the models, the names the schema accepts, the MuJoCo realisation), and a type
registered from a test alone (one declaration, no other file) reaches the schema, the
models, the synthesis and the planar MuJoCo model.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from typing import Literal

import numpy as np
import pytest

import mpcc
import mpcc.contacts as registry
from mpcc.contacts import (
    ContactType,
    FrictionCone,
    MujocoGrasp,
    Transmission,
    contact_names,
    contact_type,
    register,
)
from mpcc.contacts.check import check_contact_type
from mpcc.models import PLANAR, SPATIAL, contact_model, contact_types
from mpcc.simulation.mjcf import build_mjcf
from tests.scenarios import builtin_dict

TASKS = {"planar": PLANAR, "spatial": SPATIAL}


@pytest.mark.parametrize("name", contact_names())
def test_every_registered_type_is_complete(name: str) -> None:
    kind = contact_type(name)
    check_contact_type(kind)  # consistent (register checked it too)
    assert kind.mujoco.equality in ("weld", "connect")
    for space, task in TASKS.items():
        t = kind.transmission(task.dim)
        if t is None:
            assert name not in contact_types(task)
            with pytest.raises(
                mpcc.ModelError, match=f"types are {', '.join(contact_types(task))}"
            ):
                contact_model(task, name)
            continue
        c = contact_model(task, name)
        assert c.kind is kind and c.name == name
        assert c.H.shape == (len(t.rows), task.dim)
        np.testing.assert_array_equal(c.H, np.eye(task.dim)[list(t.rows)])
        assert c.cone == t.cone
        # the cone bounds the transmitted components; a contact without one holds the
        # orientation: its H passes every moment
        moments = np.eye(task.dim)[task.dim // 2 :] if space == "spatial" else np.eye(3)[2:]
        passes_every_moment = np.linalg.matrix_rank(c.H @ moments.T) == moments.shape[0]
        assert passes_every_moment == kind.holds_orientation == (t.cone is None)


def test_the_builtin_types_transmit_the_documented_components() -> None:
    """The paper's table (models/contacts.py): l_c planar / spatial, MuJoCo's condim."""
    got = {
        n: (
            None if (k := contact_type(n)).planar is None else len(k.planar.rows),
            None if k.spatial is None else len(k.spatial.rows),
            k.condim,
        )
        for n in contact_names()
    }
    assert got == {
        "frictionless": (1, 1, 1),
        "point_with_friction": (2, 3, 3),
        "soft_finger": (None, 4, 4),
        "rigid": (3, 6, None),
    }


@pytest.mark.parametrize(
    "broken",
    [
        dataclasses.replace(contact_type("point_with_friction"), condim=4),
        dataclasses.replace(contact_type("rigid"), holds_orientation=False),
        dataclasses.replace(contact_type("soft_finger"), torsional_friction=None),
        dataclasses.replace(contact_type("frictionless"), friction=0.5),
        dataclasses.replace(
            contact_type("frictionless"),
            planar=Transmission(rows=(0,), cone=FrictionCone(normal=1)),
        ),
        dataclasses.replace(contact_type("rigid"), planar=None, spatial=None),
    ],
    ids=["condim", "orientation", "torsion", "friction", "no-normal", "nowhere"],
)
def test_an_inconsistent_declaration_is_refused(broken: ContactType) -> None:
    with pytest.raises(mpcc.ModelError, match=repr(broken.name)):
        check_contact_type(broken)


def test_a_name_is_registered_once() -> None:
    with pytest.raises(mpcc.ModelError, match="already registered"):
        register(contact_type("rigid"))


def _planar(contact: str) -> dict:
    data = builtin_dict()
    data["grasps"][0]["contact"] = contact
    return data


def _spatial(contact: str) -> dict:
    data = builtin_dict("dual-panda-box")
    data["grasps"][0]["contact"] = contact
    return data


@pytest.mark.parametrize("space", ["planar", "spatial"])
def test_the_schema_accepts_exactly_the_registered_names(
    space: Literal["planar", "spatial"],
) -> None:
    make = _planar if space == "planar" else _spatial
    for name in contact_names():
        if name in contact_names(space):
            assert mpcc.scenario_from_dict(make(name)).grasps[0].contact == name
        else:
            with pytest.raises(mpcc.ScenarioError, match="unknown contact type"):
                mpcc.scenario_from_dict(make(name))
    valid = ", ".join(contact_names(space))
    with pytest.raises(mpcc.ScenarioError, match=f"contact types are {valid}$"):
        mpcc.scenario_from_dict(make("glued"))


TEST_POINT = ContactType(
    name="test_point",
    summary="a planar point contact with friction under another name",
    planar=Transmission(rows=(0, 1), cone=FrictionCone(normal=1, tangential=(0,))),
    spatial=None,
    mujoco=MujocoGrasp(equality="connect"),
    holds_orientation=False,
    condim=None,
    friction=0.3,
)


def test_a_type_declared_in_one_place_reaches_every_layer(monkeypatch: pytest.MonkeyPatch) -> None:
    """Registering one declaration is all it takes: the schema accepts the name, the
    models build its H, the synthesis and the MuJoCo model treat it as the point contact
    with friction whose rows and realisation it copies, and space still refuses it."""
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    register(TEST_POINT)
    assert contact_names("planar")[-1] == "test_point"
    assert "test_point" not in contact_names("spatial")
    np.testing.assert_array_equal(contact_model(PLANAR, "test_point").H, np.eye(3)[:2])
    sc = mpcc.scenario_from_dict(_planar("test_point"))
    ref = mpcc.scenario_from_dict(_planar("point_with_friction"))
    for method in ("exact", "paper"):
        np.testing.assert_array_equal(mpcc.solve(sc, method).K_j, mpcc.solve(ref, method).K_j)
    q0 = np.asarray(mpcc.solve(ref, "exact").closure.q)
    xml = build_mjcf(sc, q0, timestep=1e-3, solref_time=4e-3)
    assert xml == build_mjcf(ref, q0, timestep=1e-3, solref_time=4e-3)
    assert ET.fromstring(xml).find("equality/connect") is not None
    with pytest.raises(mpcc.ScenarioError, match="unknown contact type 'test_point'"):
        mpcc.scenario_from_dict(_spatial("test_point"))
