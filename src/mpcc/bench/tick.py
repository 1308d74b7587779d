"""The control tick: ``Controller.update`` per backend against one Pinocchio frame-Jacobian
call on the same model, side by side; and the stiffness algebra alone per flavour.

Every callable cycles through the same closed postures of the scenario (so nothing can
be cached between calls): the built-in's closed posture and closed postures along a
random path of object poses around it.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pinocchio as pin

from mpcc.batch import BatchAnalysis, closed_postures
from mpcc.bench.timing import side_by_side
from mpcc.control import Controller
from mpcc.control import algebra as al
from mpcc.control import kernels as kn
from mpcc.methods import Problem, get_method
from mpcc.scenario.schema import Scenario
from mpcc.solve import desired_compliance, prepare

BUILTIN = "planar-collision-avoidance"
FLAVORS = ("numba", "lapack", "numpy")


def postures(scenario: Scenario | str, n: int = 32, seed: int = 0) -> np.ndarray:
    """``n`` closed postures ``(n, m)``: the scenario's, then along a path of object poses."""
    ba = BatchAnalysis(scenario)
    rng = np.random.default_rng(seed)
    pose0 = ba.chain.object_pose(ba.q0)
    path = pose0 + np.cumsum(rng.normal(scale=[0.002, 0.002, 0.004], size=(n - 1, 3)), axis=0)
    return np.vstack([ba.q0, closed_postures(ba, path)])


def tick_benchmarks(quick: bool = False) -> dict[str, Any]:
    """Median µs per call of: the Pinocchio frame Jacobian, ``update`` for exact and paper on
    every backend, and the algebra of each flavour (matrices given)."""
    Q = postures(BUILTIN, 8 if quick else 32)
    dq = np.zeros(Q.shape[1])
    system, _closure, _mats = prepare(_builtin())
    model = system.robot.model
    data = model.createData()
    fid = system.robot.frame_id("arm1/tip")
    fns: dict[str, Any] = {}
    cyc = itertools.cycle(list(Q))
    fns["jacobian"] = lambda: pin.computeFrameJacobian(model, data, next(cyc), fid, pin.LOCAL)
    reps: dict[str, int] = {"jacobian": 3000}
    for method in ("exact", "paper"):
        for backend in (*FLAVORS, "reference"):
            ctl = Controller.from_scenario(BUILTIN, method, backend=backend)
            it = itertools.cycle(list(Q))
            name = f"tick_{method}_{backend}"
            fns[name] = lambda ctl=ctl, it=it: ctl.update(next(it), dq)
            reps[name] = 3000 if backend == "numba" else 100
    fns.update(_algebra_fns(Q))
    for name in fns:
        reps.setdefault(name, 3000 if "numba" in name else 200)
    if quick:
        reps = {k: max(10, v // 30) for k, v in reps.items()}
    res = side_by_side(fns, rounds=3 if quick else 7, reps=reps, warmup=5 if quick else 50)
    return {k: v for k, v in res.items()}


def _builtin() -> Scenario:
    from mpcc.scenario.load import load_planar_scenario

    sc = load_planar_scenario(BUILTIN)
    assert isinstance(sc, Scenario)
    return sc


def _algebra_fns(Q: np.ndarray) -> dict[str, Any]:
    """The stiffness algebra alone (kinematics done once), per flavour, and the library's
    method on its own matrices (``synthesize``: SVDs, pseudo-inverses)."""
    ba = BatchAnalysis(BUILTIN)
    ch, pk = ba.chain, ba.pack
    C = desired_compliance(ba.scenario, ch.points)
    C_inv = np.asarray(np.linalg.inv(C), dtype=np.float64)
    logdet = float(np.linalg.slogdet(C)[1])
    q = Q[1]
    pose = ch.object_pose(q)
    beta_o, J_vo, J_v = ch.matrices(q, pose)
    M = ch.point_map(beta_o, J_vo)
    beta = ch.beta(beta_o, J_v)
    w = np.ones(beta.shape[0])
    pk.kinematics(q, True)
    K = np.empty((ch.n_joints, ch.n_joints))
    ip, fp, ws = pk.ip, pk.fp, pk.ws
    out: dict[str, Any] = {
        "kinematics_numba": lambda: kn.kinematics(ip, fp, ws, q, True),
        "kinematics_numpy": lambda: ch.matrices(q, ch.object_pose(q)),
        "kinematics_pinocchio": _library_matrices(ba, Q),
        "exact_algebra_numba": lambda: kn.exact_stiffness(ip, fp, ws, K),
        "paper_algebra_numba": lambda: kn.paper_stiffness(ip, fp, ws, K),
    }
    _system, _c, mats = prepare(ba.scenario)
    problem = Problem(mats, C, (1.0,) * len(ch.points))
    for method in ("exact", "paper"):
        solver = get_method(method)
        out[f"{method}_algebra_library"] = lambda solver=solver: solver.synthesize(problem)
    for fl in ("lapack", "numpy"):
        out[f"exact_algebra_{fl}"] = lambda fl=fl: al.exact_stiffness(
            M, beta_o, ch.V_int, C_inv, logdet, flavor=fl
        )
        out[f"paper_algebra_{fl}"] = lambda fl=fl: al.paper_stiffness(beta, ch.G, C, w, flavor=fl)
    return out


def _library_matrices(ba: BatchAnalysis, Q: np.ndarray) -> Any:
    """A callable evaluating the library's matrices (Pinocchio) at the next posture (the
    object placements precomputed; distinct postures defeat the kinematics cache)."""
    from mpcc.models.system import DualArmSystem
    from mpcc.models.task_space import planar_placement

    system, _c, _m = prepare(ba.scenario)
    posed = [
        DualArmSystem(
            system.robot,
            planar_placement(*ba.chain.object_pose(q)),
            system.grasps,
            system.virtual_objects,
        )
        for q in Q
    ]
    cyc = itertools.cycle(list(zip(posed, Q, strict=True)))

    def call() -> object:
        s, q = next(cyc)
        return s.matrices(q)

    return call
