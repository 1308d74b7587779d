"""MuJoCo simulation against the linear closed-chain prediction and its own checks.

Small loads: the steady state must equal C_true·F (2 %); the grasp constraints' softness
must be negligible; divergence must be detected and reported as a failure.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import mpcc
from mpcc.simulation import SimulationError, simulate
from mpcc.simulation.clearance import link_clearances, parse_obstacles
from mpcc.simulation.dynamics import (
    GEOMETRY_TOL,
    STEP_RADIUS_TOL,
    STIFFNESS_RTOL,
    TIMESTEP_SAFETY,
    ModalDamping,
    modal_damping,
    modes,
    step_spectral_radius,
)
from mpcc.simulation.impedance import ServoTendons, set_servo_tendons
from mpcc.simulation.mjcf import build_model
from mpcc.simulation.run import SAMPLES
from tests.scenarios import builtin_dict, random_scenario, random_spd

BUILTIN = "planar-collision-avoidance"


def _rot(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def independent_prediction(sc: mpcc.Scenario, K: np.ndarray, f_world: np.ndarray):
    """dX = C_true F for a world-axis load on the object, written out here: object in world
    axes, virtual objects in their frames (the prediction module is not used)."""
    _, _, mats = mpcc.prepare(sc)
    tc = mpcc.true_compliance(mats, K)
    assert tc.C is not None
    a = sc.object.pose[2]
    F = np.zeros(tc.C.shape[0])
    F[-3:-1] = _rot(a).T @ f_world[:2]
    F[-1] = f_world[2]
    dX = tc.C @ F
    obj = np.concatenate([_rot(a) @ dX[-3:-1], dX[-1:]])
    vos = {p: dX[3 * i : 3 * i + 3] for i, p in enumerate(mats.points[:-1])}
    return obj, vos


def small_load(sc: mpcc.Scenario, K: np.ndarray, direction, size: float = 1e-5) -> np.ndarray:
    """A load along ``direction`` whose predicted displacement is about ``size`` (m, rad)."""
    d = np.asarray(direction, dtype=float)
    obj, vos = independent_prediction(sc, K, d)
    top = max(np.abs(obj).max(), *(np.abs(v).max() for v in vos.values()))
    return d * size / top


def check_small_load(sc: mpcc.Scenario, K: np.ndarray, direction, tol: float = 0.02):
    f = small_load(sc, K, direction)
    r = simulate(sc, K_j=K, settings={"load": {"object": f.tolist()}})
    assert not r.diverged and r.steady, r.failure
    obj, vos = independent_prediction(sc, K, f)
    scale_t = max(np.abs(obj[:2]).max(), *(np.abs(v[:2]).max() for v in vos.values()))
    scale_r = max(abs(obj[2]), *(abs(v[2]) for v in vos.values()), scale_t / 1.0)  # 1 m lever
    world = r.object_displacement_world  # the independent prediction is in world axes
    assert np.abs(world[:2] - obj[:2]).max() <= tol * scale_t
    assert abs(world[2] - obj[2]) <= tol * scale_r
    R = _rot(sc.object.pose[2])  # object_displacement: the object's frame at t = 0
    np.testing.assert_allclose(r.object_displacement[:2], R.T @ world[:2], rtol=0, atol=1e-15)
    for name, v in vos.items():
        sim = r.virtual_object_displacements[name]
        assert np.abs(sim[:2] - v[:2]).max() <= tol * scale_t, name
        assert abs(sim[2] - v[2]) <= tol * scale_r, name
    return r


@pytest.mark.parametrize("method,object_only", [("exact", False), ("exact", True)])
def test_builtin_small_load_matches_linear_prediction(method, object_only):
    if method not in mpcc.METHODS:
        pytest.skip(f"method {method} not registered")
    sc = mpcc.load_scenario(BUILTIN)
    K = mpcc.solve(sc, method, object_only=object_only).K_j
    r = check_small_load(sc, K, [-5.0, -50.0, 0.0], tol=0.01)
    assert r.min_clearance is not None and r.min_clearance > 0.029


def test_builtin_random_stiffness_and_load_on_rotation(rng):
    sc = mpcc.load_scenario(BUILTIN)
    check_small_load(sc, random_spd(rng, 10, 5.0, 200.0), [1.0, 0.5, 0.2])


@pytest.mark.parametrize(
    "contacts", [("rigid", "point_with_friction"), ("frictionless", "rigid"), ("rigid", "rigid")]
)
def test_random_scenarios_small_load(contacts):
    rng = np.random.default_rng(abs(hash(contacts)) % 2**32)
    for _ in range(20):  # a scenario whose grasp is not singular
        raw = random_scenario(rng, n_links=(4, 3), contacts=contacts, n_vos=1)
        try:
            sc = mpcc.scenario_from_dict(raw)
            mpcc.prepare(sc)
            break
        except mpcc.MpccError:
            continue
    K = random_spd(rng, sc.n_joints, 5.0, 50.0)
    check_small_load(sc, K, rng.normal(size=3))


def test_constraint_softness_is_negligible():
    sc = mpcc.load_scenario(BUILTIN)
    K = 20.0 * np.eye(10)
    f = small_load(sc, K, [-1.0, -10.0, 0.0], size=1e-4)
    r = simulate(sc, K_j=K, settings={"load": {"object": f.tolist()}})
    soft = r.info["constraint_softness"]
    _, _, mats = mpcc.prepare(sc)
    C = mpcc.true_compliance(mats, K).C
    # the compliance the soft constraints add, against the smallest compliance asked for
    assert soft["compliance"] < 1e-5 * np.diag(C).min()
    # and their violation against the displacements they would falsify
    assert soft["max_violation_m"] < 1e-5 * np.abs(r.object_displacement).max()


def test_tendons_reproduce_the_servo_exactly(rng):
    sc = mpcc.load_scenario(BUILTIN)
    _, closure, _ = mpcc.prepare(sc)
    model, layout = build_model(sc, closure.q, timestep=1e-4, solref_time=2e-4)
    data = mujoco.MjData(model)
    K = random_spd(rng, 10, 0.1, 1e4)
    K[0, 0] -= 5e3  # indefinite too: the mapping does not care
    B = random_spd(rng, 10, 0.01, 10.0)
    set_servo_tendons(model, layout, K, B, closure.q)
    dq = rng.normal(scale=1e-3, size=10)
    v = rng.normal(size=10)
    data.qpos[layout.arm_qpos] = closure.q + dq
    data.qvel[layout.arm_dof] = v
    mujoco.mj_forward(model, data)
    tau = data.qfrc_passive[layout.arm_dof]
    expected = -K @ dq - B @ v
    assert np.allclose(tau, expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())


def test_servo_tendon_updates_equal_a_fresh_setting(rng):
    """ServoTendons.set, called again with a new K_j and the same B_j (B_j's terms are then
    kept), then with a new B_j, writes what a fresh set_servo_tendons writes: the passive
    torque is -K dθ - B θ̇ of the latest pair to 1e-10."""
    sc = mpcc.load_scenario(BUILTIN)
    _, closure, _ = mpcc.prepare(sc)
    model, layout = build_model(sc, closure.q, timestep=1e-4, solref_time=2e-4)
    data = mujoco.MjData(model)
    tendons = ServoTendons(model, layout, closure.q)
    B0 = random_spd(rng, 10, 0.01, 10.0)
    tendons.set(random_spd(rng, 10, 0.1, 1e4), B0)
    dq, v = rng.normal(scale=1e-3, size=10), rng.normal(size=10)
    for K, B in [(random_spd(rng, 10, 0.1, 1e4), B0), (random_spd(rng, 10, 1.0, 1e3), 2.0 * B0)]:
        tendons.set(K, B)
        data.qpos[layout.arm_qpos] = closure.q + dq
        data.qvel[layout.arm_dof] = v
        mujoco.mj_forward(model, data)
        expected = -K @ dq - B @ v
        np.testing.assert_allclose(
            data.qfrc_passive[layout.arm_dof], expected, rtol=0, atol=1e-10 * np.abs(expected).max()
        )


@pytest.mark.parametrize("definite", [True, False])
def test_servo_tendons_cholesky_and_eigen_terms_give_the_servo_torque(rng, definite):
    """A positive-definite K_j goes into the tendons as its Cholesky factor (unit
    stiffnesses), an indefinite one as its eigen split; either way MuJoCo's passive torque
    is K_j(θ(0) − θ) − B_j θ̇ to 1e-12 of its size."""
    sc = mpcc.load_scenario(BUILTIN)
    _, closure, _ = mpcc.prepare(sc)
    model, layout = build_model(sc, closure.q, timestep=1e-4, solref_time=2e-4)
    data = mujoco.MjData(model)
    tendons = ServoTendons(model, layout, closure.q)
    for _ in range(5):
        K = random_spd(rng, 10, 0.1, 1e4)
        if not definite:
            K[0, 0] -= 2e4  # a negative eigenvalue: Cholesky fails
        B = random_spd(rng, 10, 0.01, 10.0)
        tendons.set(K, B)
        unit = np.allclose(model.tendon_stiffness[:10], 1.0, rtol=0, atol=0)
        assert unit == definite
        dq, v = rng.normal(scale=1e-3, size=10), rng.normal(size=10)
        data.qpos[layout.arm_qpos] = closure.q + dq
        data.qvel[layout.arm_dof] = v
        mujoco.mj_forward(model, data)
        for vel in (np.zeros(10), v):  # the spring alone, then with the damping
            data.qvel[layout.arm_dof] = vel
            mujoco.mj_forward(model, data)
            expected = K @ (closure.q - data.qpos[layout.arm_qpos]) - B @ vel
            np.testing.assert_allclose(
                data.qfrc_passive[layout.arm_dof],
                expected,
                rtol=0,
                atol=1e-12 * np.abs(expected).max(),
            )


def test_divergence_is_detected_and_reported_as_failure():
    sc = mpcc.load_scenario(BUILTIN)
    K = mpcc.solve(sc, "paper").K_j  # stiff: ω_max ~ 1e3 rad/s
    r = simulate(
        sc, K_j=K, settings={"timestep": 0.02, "duration": 2.0, "load": {"object": [0, -0.1, 0]}}
    )
    assert r.diverged and r.failure
    assert not r.steady
    assert r.object_displacement is None and r.virtual_object_displacements is None
    d = r.to_dict()
    assert d["diverged"] is True and d["object_displacement"] is None
    assert any("stability limit" in w for w in r.warnings)


def test_failure_watch_reports_mujoco_bad_states():
    """FailureWatch reads MuJoCo's warning counters through a view fetched once: nothing
    while the state is good, the bad-state warning's name once MuJoCo has reset a NaN."""
    from mpcc.simulation.monitor import FailureWatch

    sc = mpcc.load_scenario(BUILTIN)
    _, closure, _ = mpcc.prepare(sc)
    model, layout = build_model(sc, closure.q, timestep=1e-3, solref_time=2e-3)
    data = mujoco.MjData(model)
    watch = FailureWatch(data)
    mujoco.mj_step(model, data, nstep=5)
    assert watch() is None
    data.qvel[layout.arm_dof[0]] = np.nan
    mujoco.mj_step(model, data)  # MuJoCo warns and resets the state
    message = watch()
    assert message is not None and "mjWARN_BADQVEL" in message


def test_automatic_time_step_is_stable_for_stiff_paper_gains():
    sc = mpcc.load_scenario(BUILTIN)
    r = simulate(sc, "paper", settings={"duration": 0.5, "load": {"object": [0, -0.1, 0]}})
    assert not r.diverged
    md = r.info["frequencies"]
    assert r.timestep * max(md) <= TIMESTEP_SAFETY + 1e-12
    assert r.info["step_spectral_radius"] <= 1.0 + STEP_RADIUS_TOL
    assert r.prediction is None  # singular K_j: no linear prediction
    assert r.info["free_modes"] == 3


def test_unstable_automatic_time_step_is_halved(monkeypatch):
    """paper's K_j is linearly unstable from ω_max·dt ≈ 0.45: a rule asking for 0.6 must be
    caught by the step map's spectral radius and halved."""
    import mpcc.simulation.dynamics as dyn

    sc = mpcc.load_scenario(BUILTIN)
    K = mpcc.solve(sc, "paper").K_j
    settings = {"duration": 0.05, "load": {"object": [0.0, 0.0, 0.0]}}
    w_max = max(simulate(sc, K_j=K, settings=settings).info["frequencies"])
    _, closure, _ = mpcc.prepare(sc)
    model, layout = build_model(sc, closure.q, timestep=0.6 / w_max, solref_time=1.2 / w_max)
    md = modes(model, mujoco.MjData(model), layout, K)
    set_servo_tendons(model, layout, K, modal_damping(md, layout), closure.q)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert step_spectral_radius(model, data) > 1.0 + 1e-3  # really unstable at 0.6
    monkeypatch.setattr(dyn, "TIMESTEP_SAFETY", 0.6)
    r = simulate(sc, K_j=K, settings=settings)
    np.testing.assert_allclose(r.timestep * w_max, 0.3, rtol=1e-12)
    assert r.info["step_spectral_radius"] <= 1.0 + STEP_RADIUS_TOL


def test_modal_damping_update_equals_full_recomputation(rng):
    """The cached factorisation gives the B_j of modes() + modal_damping() at the posture."""
    sc = mpcc.load_scenario(BUILTIN)
    _, closure, _ = mpcc.prepare(sc)
    model, layout = build_model(sc, closure.q, timestep=1e-3, solref_time=2e-3)
    data = mujoco.MjData(model)
    data.qpos[layout.arm_qpos] = closure.q + rng.normal(scale=0.003, size=10)
    mujoco.mj_forward(model, data)
    update = ModalDamping(model, data, layout, ratio=0.7)
    for K in (random_spd(rng, 10, 5.0, 500.0), mpcc.solve(sc, "paper").K_j):
        expected = modal_damping(modes(model, data, layout, K), layout, 0.7)
        got = update(K)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    assert update.factorisations == 1 and update.evaluations == 2
    K2 = K * (1.0 + 0.5 * STIFFNESS_RTOL)  # a small change keeps B_j
    assert update(K2) is got and update.evaluations == 2
    data.qpos[layout.arm_qpos] += 2 * GEOMETRY_TOL  # a posture change refactors
    expected = modal_damping(modes(model, data, layout, K2), layout, 0.7)
    np.testing.assert_allclose(update(K2), expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    assert update.factorisations == 2


@pytest.mark.parametrize("method", ["paper", "exact", "load-aware"])
@pytest.mark.parametrize("object_only", [False, True])
def test_simulated_stiffness_is_the_solved_one(method, object_only):
    if method not in mpcc.METHODS:
        pytest.skip(f"method {method} not registered")
    sc = mpcc.load_scenario(BUILTIN)
    r = simulate(sc, method, object_only=object_only, settings={"duration": 1e-3})
    sol = mpcc.solve(sc, method, object_only=object_only)
    assert r.method == sol.method
    np.testing.assert_allclose(r.K_j, sol.K_j, rtol=1e-12, atol=1e-12 * np.abs(sol.K_j).max())


def test_history_samples_and_clearances_match_the_final_state():
    """Recorded samples: count, time spacing, and the clearance of the last sample equals
    link_clearances of the recorded positions (vectorised path against the reference)."""
    sc = mpcc.load_scenario(BUILTIN)
    r = simulate(
        sc,
        K_j=40.0 * np.eye(10),
        settings={"duration": 2.0, "stop_when_steady": False, "load": {"object": [0, -1, 0]}},
    )
    h = r.history
    t = h.array("t")
    assert len(t) == SAMPLES + 1
    np.testing.assert_allclose(np.diff(t), np.diff(t)[0], rtol=1e-9)
    discs, _ = parse_obstacles(list(sc.obstacles))
    for k in (0, len(t) // 2, len(t) - 1):
        np.testing.assert_allclose(
            h.clearance[k], link_clearances(h.positions[k], discs, 0.0), rtol=0, atol=1e-15
        )
    np.testing.assert_allclose(h.object[-1], r.object_displacement_world, rtol=0, atol=0)


def test_sample_refresh_reads_what_mj_forward_gives_and_keeps_the_trajectory(rng):
    """state.refresh (kinematics, inertia, kinetic energy only) after mj_step: a sample
    reads the same positions, angles and energy as after a full mj_forward, and stepping
    on gives the same trajectory bit for bit."""
    from mpcc.simulation.state import Sampler, refresh

    sc = mpcc.load_scenario(BUILTIN)
    _, closure, _ = mpcc.prepare(sc)
    runs = []
    for full in (True, False):
        model, layout = build_model(sc, closure.q, timestep=1e-3, solref_time=2e-3)
        data = mujoco.MjData(model)
        set_servo_tendons(model, layout, 50.0 * np.eye(10), 2.0 * np.eye(10), closure.q)
        mujoco.mj_forward(model, data)
        data.xfrc_applied[layout.object_body] = [-2.0, -20.0, 0.0, 0.0, 0.0, 0.5]
        sampler = Sampler(model, data, layout, 11, None)
        for _ in range(10):
            mujoco.mj_step(model, data, nstep=37)
            if full:
                mujoco.mj_forward(model, data)
            else:
                refresh(model, data)
            sampler.record(50.0 * np.eye(10))
        runs.append((sampler, np.concatenate([data.qpos, data.qvel])))
    (a, state_a), (b, state_b) = runs
    np.testing.assert_array_equal(state_a, state_b)
    for name in ("joints", "object", "vos", "points", "energy"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert np.abs(a.points[9] - a.points[0]).max() > 1e-4  # the chain did move


def test_compiled_sample_equals_a_direct_read_out(rng):
    """record_sample (one numba call) against the quantities read off MuJoCo's arrays
    here: joints θ − θ(0), the object's joints, the chain points, each virtual object's
    displacement in its frame at t = 0 (its angle continued past ±π over the samples),
    the energy with the spring term ½ dθᵀ K dθ."""
    from mpcc.simulation.state import Sampler

    sc = mpcc.load_scenario(BUILTIN)
    _, closure, _ = mpcc.prepare(sc)
    model, layout = build_model(sc, closure.q, timestep=1e-3, solref_time=2e-3)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    sampler = Sampler(model, data, layout, 40, None)
    vo = list(layout.vo_bodies.values())
    p0 = data.xpos[vo, :2].copy()
    a0 = np.arctan2(data.xmat[vo, 3], data.xmat[vo, 0])
    K = random_spd(rng, 10, 50.0)
    q = data.qpos.copy()
    for k in range(40):
        # a random walk of the joints, turning the chain by 0.3 rad a sample (several turns)
        data.qpos[:] = q + rng.normal(scale=0.05, size=q.size)
        data.qpos[layout.arm_qpos[0]] += 0.3 * k
        data.qvel[:] = rng.normal(size=model.nv)
        mujoco.mj_forward(model, data)
        data.time = 0.01 * k
        energy, spring = sampler.record(K)
        dq = data.qpos[layout.arm_qpos] - closure.q
        np.testing.assert_allclose(spring, 0.5 * dq @ K @ dq, rtol=1e-13)
        np.testing.assert_allclose(energy, data.energy[1] + spring, rtol=1e-13)
        assert sampler.t[k] == data.time
        np.testing.assert_allclose(sampler.joints[k], dq, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(sampler.object[k], data.qpos[layout.object_qpos])
        pts = np.concatenate(
            [
                np.vstack([data.xpos[links, :2], data.site_xpos[tip, :2]])
                for links, tip in zip(layout.link_bodies, layout.tip_sites, strict=True)
            ]
        )
        np.testing.assert_array_equal(sampler.points[k], pts)
        a = np.arctan2(data.xmat[vo, 3], data.xmat[vo, 0])
        for i in range(len(vo)):
            d = _rot(a0[i]).T @ (data.xpos[vo[i], :2] - p0[i])
            np.testing.assert_allclose(sampler.vos[k, i, :2], d, rtol=0, atol=1e-14)
            # the continued angle: the wrapped angle, and a step < π from the last sample
            turned = sampler.vos[k, i, 2]
            np.testing.assert_allclose(
                np.angle(np.exp(1j * turned)), np.angle(np.exp(1j * (a[i] - a0[i]))), atol=1e-12
            )
            if k:
                assert abs(turned - sampler.vos[k - 1, i, 2]) < np.pi
        np.testing.assert_array_equal(
            sampler.flat(),
            np.concatenate([sampler.object[k], sampler.joints[k], sampler.vos[k].ravel()]),
        )
    assert np.abs(sampler.vos[:, :, 2]).max() > 2 * np.pi  # the angles did go round
    with pytest.raises(IndexError, match="40 samples"):  # no write past the buffer
        sampler.record(K)


def test_callback_controller_agrees_with_tendons():
    sc = mpcc.load_scenario(BUILTIN)
    K = 30.0 * np.eye(10)
    runs = [
        simulate(
            sc,
            K_j=K,
            settings={"controller": c, "load": {"object": [0.0, -0.02, 0.0]}, "duration": 4.0},
        )
        for c in ("tendon", "callback")
    ]
    a, b = (r.object_displacement for r in runs)
    assert np.allclose(a, b, rtol=1e-3, atol=1e-3 * np.abs(a).max())


def test_steady_state_matches_independent_nonlinear_statics():
    """Beyond the linear range MuJoCo must still settle on the static equilibrium."""
    from tests.planar_statics_reference import static_equilibrium

    sc = mpcc.load_scenario(BUILTIN)
    _, closure, _ = mpcc.prepare(sc)
    K = 20.0 * np.eye(10)
    load = (-0.5, -2.0, 0.0)
    z = static_equilibrium(sc, closure.q, K, {"object": load})
    r = simulate(sc, K_j=K, settings={"load": {"object": list(load)}, "steady_tolerance": 1e-4})
    expected = z[-3:] - np.array(sc.object.pose)
    linear = independent_prediction(sc, K, np.array(load))[0]
    assert np.abs(expected - linear).max() > 0.05 * np.abs(linear).max()  # really nonlinear
    assert np.allclose(r.object_displacement, expected, atol=2e-3 * np.abs(expected).max())
    assert np.allclose(r.info["joint_displacement"], z[:10] - closure.q, atol=1e-5)


def test_load_on_a_virtual_object_and_ramp_profile(rng):
    sc = mpcc.load_scenario(BUILTIN)
    K = random_spd(rng, 10, 10.0, 100.0)
    system, closure, mats = mpcc.prepare(sc)
    C = mpcc.true_compliance(mats, K).C
    f_world = np.array([0.002, -0.001, 0.0005])
    R = system.robot.placement(closure.q, "vo/vo1").rotation[:2, :2]
    F = np.zeros(6)
    F[:2], F[2] = R.T @ f_world[:2], f_world[2]
    dX = C @ F
    r = simulate(
        sc,
        K_j=K,
        settings={
            "load": {"object": [0.0, 0.0, 0.0], "virtual_objects": {"vo1": f_world.tolist()}},
            "profile": {"ramp": 0.5},
        },
    )
    assert r.steady
    assert np.allclose(r.virtual_object_displacements["vo1"], dX[:3], atol=0.01 * np.abs(dX).max())
    obj = np.concatenate([dX[3:5], dX[5:]])  # object frame = world axes here
    assert np.allclose(r.object_displacement, obj, atol=0.01 * np.abs(dX).max())


def test_recomputed_stiffness_runs():
    if "exact" not in mpcc.METHODS:
        pytest.skip("exact not registered")
    r = simulate(
        BUILTIN,
        "exact",
        settings={
            "recompute_stiffness": 0.1,
            "duration": 0.5,
            "load": {"object": [-0.05, -0.5, 0]},
        },
    )
    assert not r.diverged and r.info["stiffness_recomputed"] == 0.1


def test_recomputed_stiffness_keeps_or_recomputes_the_damping():
    """recompute_stiffness keeps B_j at its t = 0 modal value by default (the Controller's
    law); recompute_damping: true re-derives it per K_j. Damping does not change statics:
    both end in the same steady state (1e-8 of the displacement after 12 s; the demo's
    20 s runs agree to 1e-14), through different transients."""
    if "exact" not in mpcc.METHODS:
        pytest.skip("exact not registered")
    base = {
        "recompute_stiffness": 0.05,
        "duration": 12.0,
        "stop_when_steady": False,
        "load": {"object": [-5.0, -50.0, 0.0]},
    }
    runs = {
        flag: simulate(
            BUILTIN, "exact", settings=base if flag is None else {**base, "recompute_damping": flag}
        )
        for flag in (None, False, True)
    }
    default, fixed, recomputed = runs[None], runs[False], runs[True]
    assert not any(r.diverged for r in runs.values())
    assert default.info["damping_recomputed"] is False
    assert recomputed.info["damping_recomputed"] is True
    assert default.object_displacement is not None and fixed.object_displacement is not None
    np.testing.assert_array_equal(default.object_displacement, fixed.object_displacement)
    assert recomputed.object_displacement is not None
    scale = np.abs(fixed.object_displacement).max()
    np.testing.assert_allclose(
        fixed.object_displacement, recomputed.object_displacement, rtol=0, atol=1e-8 * scale
    )
    np.testing.assert_allclose(
        fixed.history.joints[-1], recomputed.history.joints[-1], rtol=0, atol=1e-8
    )
    transient = np.abs(np.array(fixed.history.object) - np.array(recomputed.history.object))
    assert transient.max() > 1e-4 * scale  # the setting does change the motion
    with pytest.raises(SimulationError, match=r"simulation\.recompute_damping"):
        simulate(BUILTIN, "exact", settings={**base, "recompute_damping": "yes"})


def test_blas_runs_on_one_thread_during_simulate_only():
    """simulate limits BLAS/LAPACK to one thread while it runs (read from inside the run
    through the progress callback) and restores the process's setting afterwards."""
    threadpoolctl = pytest.importorskip("threadpoolctl")

    def blas_threads() -> list[int]:
        info = threadpoolctl.threadpool_info()
        return [i["num_threads"] for i in info if i["user_api"] == "blas"]

    inside: list[list[int]] = []

    def progress(_: float) -> None:
        if not inside:
            inside.append(blas_threads())

    with threadpoolctl.threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        simulate(BUILTIN, K_j=np.eye(10), settings={"duration": 0.05}, progress=progress)
        after = blas_threads()
    assert before and all(n == 1 for n in inside[0])
    assert after == before


def test_bad_settings_are_refused():
    raw = builtin_dict()
    with pytest.raises(SimulationError, match=r"simulation\.tiemstep"):
        simulate(mpcc.scenario_from_dict({**raw, "simulation": {"tiemstep": 1e-3}}), K_j=np.eye(10))
    with pytest.raises(SimulationError, match="controller"):
        simulate(BUILTIN, K_j=np.eye(10), settings={"controller": "pid"})
    with pytest.raises(SimulationError, match=r"simulation\.load\.object"):
        simulate(BUILTIN, K_j=np.eye(10), settings={"load": {"object": [1, 2]}})


def test_modes_of_singular_stiffness_are_free():
    sc = mpcc.load_scenario(BUILTIN)
    sol = mpcc.solve(sc, "paper")
    model, layout = build_model(sc, sol.q, timestep=1e-3, solref_time=2e-3)
    md = modes(model, mujoco.MjData(model), layout, sol.K_j)
    assert md.free.sum() == sol.true.zero_stiffness_modes == 3


def test_load_parser_takes_the_task_dimension():
    """One load parser for both task spaces: wrenches of l = 3 or 6 numbers, the squeeze
    checked the same way."""
    from mpcc.simulation.loads import parse_loads

    names = ["object", "vo1"]
    spec = {"object": [1, 2, 3], "virtual_objects": {"vo1": [0, 0, 1]}, "squeeze": 4}
    loads, squeeze = parse_loads(spec, names, dim=3)
    assert loads == {"object": (1.0, 2.0, 3.0), "vo1": (0.0, 0.0, 1.0)} and squeeze == 4.0
    six, _ = parse_loads({"object": np.arange(6.0)}, names, dim=6)
    assert six["object"] == (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
    with pytest.raises(SimulationError, match=r"\[fx, fy, m\]"):
        parse_loads({"object": [1, 2, 3, 4, 5, 6]}, names, dim=3)
    with pytest.raises(SimulationError, match=r"\[fx, fy, fz, mx, my, mz\]"):
        parse_loads({"object": [1, 2, 3]}, names, dim=6)
    with pytest.raises(SimulationError, match="≥ 0"):
        parse_loads({"squeeze": -1.0}, names, dim=3)


def test_relative_error_splits_translations_and_rotations_by_the_task_dimension():
    from mpcc.simulation.prediction import Prediction
    from mpcc.simulation.result import History, SimulationResult
    from mpcc.simulation.spatial import SpatialSimulationResult

    def result(cls, sim, lin):  # type: ignore[no-untyped-def]
        return cls(
            scenario="s",
            method="m",
            object_only=False,
            K_j=np.eye(1),
            B_j=np.eye(1),
            loads={},
            timestep=1e-3,
            duration=1.0,
            steady=True,
            diverged=False,
            failure=None,
            object_displacement=np.asarray(sim, dtype=float),
            virtual_object_displacements={},
            prediction=Prediction(np.asarray(lin, dtype=float), {}, "C_true"),
            min_clearance=None,
            history=History(),
        )

    # planar: [dx, dy | dphi]; the rotation error over max(rotation, translation) scale
    planar = result(SimulationResult, [1.1, 0.0, 0.5], [1.0, 0.0, 0.4])
    assert planar.relative_error() == pytest.approx({"object": 0.1})
    # spatial: [dx, dy, dz | rx, ry, rz]; a z error counts as a translation
    spatial = result(SpatialSimulationResult, [0, 0, 2.0, 0, 0, 0], [0, 0, 1.0, 0, 0, 0])
    assert spatial.relative_error() == pytest.approx({"object": 1.0})
    rot = result(SpatialSimulationResult, [1.0, 0, 0, 0, 0, 0.3], [1.0, 0, 0, 0, 0, 0.1])
    assert rot.relative_error() == pytest.approx({"object": 0.2})


def test_both_task_spaces_share_the_mjcf_options():
    from mpcc.simulation.spatial.layout import build_spatial_model
    from mpcc.solve import prepare

    sc = mpcc.load_any_scenario(BUILTIN)
    _, closure, _ = prepare(sc)
    planar, _ = build_model(sc, closure.q, timestep=1e-3, solref_time=2e-3)
    ssc = mpcc.load_any_scenario("baxter-wall")
    ssys, sclosure, _ = prepare(ssc)
    spatial, _ = build_spatial_model(ssc, ssys, sclosure.q, gravity=np.array([0, 0, -9.81]))
    for m in (planar, spatial):
        assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        assert m.opt.tolerance == 1e-13 and m.opt.iterations == 200
        assert np.all(m.eq_solimp[:, 0] == 0.9999) and np.all(m.eq_solref[:, 0] == 2e-3)
        assert m.ntendon == 2 * len(closure.q if m is planar else sclosure.q)
    assert np.all(planar.opt.gravity == 0.0) and spatial.opt.gravity[2] == -9.81
