"""Joint limits and effort on the spatial path.

* a ``q`` or a locked value outside the URDF's position limits is refused with one line
  naming the arm, joint, value and limits; ``allow_outside_limits: true`` turns it into a
  warning of ``solve``;
* a joint between an arm's base and its tip in neither ``joints`` nor ``locked`` is
  refused, and so are joints shared by both arms (Talos' torso), naming them;
* each joint's torque under load and gravity: at the loaded equilibrium it is the servo's
  torque at MuJoCo's steady state; with the weight alone the equilibrium (exact) and the
  reference-posture route (paper's singular K_j) agree; a joint over its effort limit is
  warned about;
* ``mpcc robots`` lists every built-in robot, as a table and as JSON.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import mpcc
from mpcc.cli import main
from mpcc.models.gravity import arm_gravity
from mpcc.report.json import solution_to_dict
from mpcc.scenario.robots import BUILTIN_ROBOTS, read_model, resolve_urdf
from mpcc.solve import prepare
from tests.test_spatial import baxter_data
from tests.test_urdf_arms import dual_panda


def _refused(data: dict[str, Any], field: str, *words: str) -> mpcc.ScenarioError:
    with pytest.raises(mpcc.ScenarioError) as info:
        mpcc.scenario_from_dict(data)
    assert info.value.field == field, info.value
    for w in words:
        assert w in info.value.message, info.value
    return info.value


def test_q_outside_the_limits_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = baxter_data()
    d["arms"][0]["q"][3] = 3.05  # left_e1's limits are [-0.05, 2.618]
    _refused(
        d,
        "arms[0].q[3]",
        "arm 'left'",
        "'left_e1'",
        "3.05",
        "[-0.05, 2.618] rad",
        "allow_outside_limits",
    )
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d))
    assert main(["solve", str(path), "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and len(out.err.strip().splitlines()) == 1 and "arms[0].q[3]" in out.err


def test_a_locked_value_outside_the_limits_is_refused() -> None:
    d = baxter_data()
    d["robot"]["locked"]["l_gripper_l_finger_joint"] = 0.05
    _refused(d, "robot.locked.l_gripper_l_finger_joint", "0.05", "[0, 0.020833] m")


def _narrow_panda(tmp_path: Path) -> Path:
    """The Panda URDF with panda_joint1's lower limit raised to 0 (the test posture of
    arm 1 has q1 = -0.077)."""
    text = resolve_urdf("panda").read_text()
    head, tail = text.split('name="panda_joint1"', 1)
    tail = tail.replace('lower="-2.8973"', 'lower="0.0"', 1)
    path = tmp_path / "narrow_panda.urdf"
    path.write_text(head + 'name="panda_joint1"' + tail)
    return path


def test_allow_outside_limits_turns_the_error_into_a_warning(tmp_path: Path) -> None:
    d = dual_panda()
    d["arms"][0]["robot"]["urdf"] = str(_narrow_panda(tmp_path))
    _refused(copy.deepcopy(d), "arms[0].q[0]", "arm 'arm1'", "'panda_joint1'", "[0, 2.8973] rad")
    d["allow_outside_limits"] = True
    sol = mpcc.solve(mpcc.scenario_from_dict(d), "exact")
    hits = [w for w in sol.warnings if "arm1/panda_joint1" in w and "outside its limits" in w]
    assert len(hits) == 1 and "[0, 2.8973] rad" in hits[0]
    assert not any("arm2/" in w and "outside" in w for w in sol.warnings)


def test_a_joint_between_base_and_tip_must_be_a_chain_joint_or_locked() -> None:
    d = baxter_data()
    del d["robot"]["locked"]["l_gripper_l_finger_joint"]
    _refused(
        d, "arms[0].joints", "l_gripper_l_finger_joint", "neither in joints nor in robot.locked"
    )


TALOS_Q = ([0.0, 0.3, 0.0, -0.5, 0.0, 0.0, 0.0], [0.0, -0.3, 0.0, -0.5, 0.0, 0.0, 0.0])


def _talos(lock_torso: bool) -> dict[str, Any]:
    arms = [
        {
            "name": side,
            "joints": list(BUILTIN_ROBOTS["talos"].arms[k].joints),
            "tip": {"frame": BUILTIN_ROBOTS["talos"].arms[k].tip},
            "q": TALOS_Q[k],
        }
        for k, side in enumerate(("left", "right"))
    ]
    locked = {"torso_1_joint": 0.0, "torso_2_joint": 0.0} if lock_torso else {}
    d = dual_panda()
    d.pop("gravity")
    grasps = [{**g, "arm": s} for g, s in zip(d["grasps"], ("left", "right"), strict=True)]
    return {**d, "robot": {"urdf": "talos", "locked": locked}, "arms": arms, "grasps": grasps}


def test_arms_sharing_joints_are_refused_naming_them() -> None:
    _refused(_talos(False), "arms", "torso_1_joint, torso_2_joint", "share joints")
    sc = mpcc.scenario_from_dict(_talos(True))  # a locked torso makes two chains
    assert len(sc.arms[0].joints) == 7


def test_continuous_joints_read_as_revolute_without_limits() -> None:
    model = read_model(str(resolve_urdf("kinova")))
    jid = model.getJointId("j2s6s200_joint_1")
    assert model.joints[jid].nq == 1
    assert model.upperPositionLimit[model.joints[jid].idx_q] > 1e300


# -- torques -----------------------------------------------------------------------------


def test_weight_alone_gives_the_same_torques_by_both_routes() -> None:
    """θ_r is the equilibrium under the weight alone (the servo's feed-forward), so the
    equilibrium route (exact: K_j positive definite) and the reference route (paper: free
    modes) give g(θ_r) + β_oᵀλ_o; and the torques balance the arms' and box's weight."""
    a, b = mpcc.solve("baxter-wall", "exact"), mpcc.solve("baxter-wall", "paper")
    assert a.joint_torques is not None and b.joint_torques is not None
    assert a.joint_torques.where == "loaded equilibrium"
    assert b.joint_torques.where == "reference posture" and b.joint_torques.why_reference
    scale = float(np.abs(a.joint_torques.torque).max())
    assert scale > 10.0  # N·m: the shoulders hold the arms and the 2 kg box
    np.testing.assert_allclose(
        b.joint_torques.torque, a.joint_torques.torque, rtol=0, atol=1e-9 * scale
    )
    np.testing.assert_allclose(a.joint_torques.q, a.q, rtol=0, atol=1e-9)


def test_equilibrium_torques_are_the_servos_at_mujocos_steady_state() -> None:
    from mpcc.simulation.spatial import simulate_spatial

    d = baxter_data()
    d["load"] = {"object": [8.0, 0.0, -15.0, 0.0, 0.5, 0.0]}
    sc = mpcc.scenario_from_dict(d)
    sol = mpcc.solve(sc, "exact")
    jt = sol.joint_torques
    assert jt is not None and jt.where == "loaded equilibrium"
    res = simulate_spatial(sc, "exact", settings={"steady_tolerance": 1e-6})
    assert not res.diverged
    q_sim = sol.q + np.asarray(res.to_dict()["joint_displacement"])
    assert float(np.abs(q_sim - sol.q).max()) > 1e-3  # the load moves the chain
    np.testing.assert_allclose(jt.q, q_sim, rtol=0, atol=2e-5)  # measured 1e-6 rad
    system, closure, _ = prepare(sc)
    from mpcc.analysis.spatial_statics import SpatialStatics
    from mpcc.solve import declared_load

    st = SpatialStatics(system, closure.q, sol.K_j, declared_load(sc))  # type: ignore[arg-type]
    tau_sim = sol.K_j @ (closure.q - q_sim) + arm_gravity(system.robot, q_sim) + st.tau_ff
    scale = float(np.abs(jt.torque).max())
    np.testing.assert_allclose(jt.torque, tau_sim, rtol=0, atol=1e-4 * scale)  # 1.7e-6
    row = solution_to_dict(sol)["joint_torques"]["joints"][1]
    assert row["joint"] == "left_s1" and row["torque"] == float(jt.torque[1])


def test_a_joint_over_its_effort_limit_is_warned_about(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    d = baxter_data()
    d["object"]["mass"] = 6.0  # kg: with the 2 kg box the most loaded joint is at 78 %
    path = tmp_path / "heavy.yaml"
    path.write_text(yaml.safe_dump(d))
    assert main(["solve", str(path), "-m", "exact", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {r["joint"]: r for r in out["joint_torques"]["joints"]}
    over = [j for j, r in rows.items() if r["ratio"] is not None and r["ratio"] > 1.0]
    assert over
    for j in over:
        assert abs(rows[j]["torque"]) > rows[j]["limit"] > 0
    for j in over:
        assert any(
            f"joint {j} needs" in w and "over its effort limit" in w for w in out["warnings"]
        )
    assert out["locked_joints"]["l_gripper_l_finger_joint"] == 0.020833
    assert main(["solve", str(path), "-m", "exact"]) == 0
    text = capsys.readouterr().out
    assert "Joint torques under the load and gravity" in text and "over" in text


# -- mpcc robots -------------------------------------------------------------------------


def test_robots_command_lists_every_builtin(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots", "--json"]) == 0
    entries = json.loads(capsys.readouterr().out)
    assert [e["name"] for e in entries] == list(BUILTIN_ROBOTS)
    for e in entries:
        assert e["available"], e["problem"]
        assert Path(e["urdf"]).is_file()
        assert all(a["n_joints"] == len(a["joints"]) >= 6 for a in e["arms"])
    assert main(["robots"]) == 0
    text = capsys.readouterr().out
    for name in BUILTIN_ROBOTS:
        assert name in text
    assert "panda_hand_tcp" in text and "torso_1_joint" in text


def test_a_joint_of_several_coordinates_cannot_be_locked_at_one_value(tmp_path: Path) -> None:
    link = '<link name="{}"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'  # noqa: E501
    urdf = "".join(
        [
            '<robot name="r">',
            link.format("base"),
            link.format("body"),
            link.format("l1"),
            '<joint name="float" type="floating"><parent link="base"/><child link="body"/></joint>',
            '<joint name="j1" type="revolute"><parent link="body"/><child link="l1"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>',
            "</robot>",
        ]
    )
    (tmp_path / "r.urdf").write_text(urdf)
    d = dual_panda()
    d["arms"][0]["robot"] = {"urdf": str(tmp_path / "r.urdf"), "locked": {"float": 0.0}}
    d["arms"][0]["joints"], d["arms"][0]["tip"], d["arms"][0]["q"] = ["j1"], {"frame": "l1"}, [0.0]
    _refused(d, "arms[0].robot.locked.float", "7 coordinates")
