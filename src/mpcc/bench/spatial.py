r"""The spatial control tick: ``SpatialController.update`` against one Pinocchio frame
Jacobian on the same robot model, side by side; and its growth with the virtual objects.

Timed in one :func:`~mpcc.bench.timing.side_by_side` call, each cycling through 32
seeded postures 0.01 rad around q_ref (the servo's input; nothing can be cached):

* ``jacobian``: ``pin.computeFrameJacobian(model, data, q, left tip, LOCAL)`` (forward
  kinematics included) on the controller's Baxter model;
* ``tick_exact`` / ``tick_paper`` on baxter-wall, ``tick_lsq`` on baxter-wall-two-wrists
  (exact's least squares every tick: 13 free motions for 18 coordinates);
* ``panda/jacobian``, ``panda/tick_exact``, ``panda/tick_paper``: the same on the
  two-Panda built-in dual-panda-box, its Jacobian on the controller's Panda model;
* the parts: the compiled call alone (``compiled_tick_exact``: the kernel without
  ``update``'s measurement check and safety finish), ``update`` with the effort limits
  off (no clipping), the compiled kinematics alone (placements, frame Jacobians, g(q)) and the
  Pinocchio calls it replaces (``computeJointJacobians``, ``updateFramePlacements``, one
  ``getFrameJacobian`` per tip and virtual object, ``computeGeneralizedGravity``), and
  the library's K_j + g(q) (``stiffness`` + ``gravity_torque``: the reference path);
* ``vo1`` … ``vo4``: the exact and paper ticks with 1–4 six-dimensional virtual objects
  (left wrist, right wrist, left and right lower elbow), whose growth exponent is the
  slope of the least-squares line through (log k, log t). Beyond one virtual object
  exact runs its least squares (nl = 6 (k + 1) > 13 free motions).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from mpcc.bench.scaling import exponent
from mpcc.bench.timing import side_by_side
from mpcc.control import SpatialController
from mpcc.control.kernel_spatial_kinematics import kinematics
from mpcc.scenario.load import load_any_scenario, scenario_from_dict
from mpcc.scenario.spatial import SpatialScenario

BUILTIN, TWO_WRISTS, PANDA = "baxter-wall", "baxter-wall-two-wrists", "dual-panda-box"
ELBOWS = (("left_elbow", "left", "left_lower_elbow"), ("right_elbow", "right", "right_lower_elbow"))
VOS = (1, 2, 3, 4)


def vo_scenario(k: int) -> SpatialScenario:
    """baxter-wall-two-wrists with its first ``k`` (1–4) virtual objects: the wrists, then
    the lower elbows (the wrists' compliance block)."""
    data = load_any_scenario(TWO_WRISTS).model_dump()
    block = data["compliance"]["virtual_objects"]["left_wrist"]
    for name, arm, link in ELBOWS:
        data["virtual_objects"].append(
            {"name": name, "arm": arm, "link": link, "point": [0.0, 0.0, 0.0], "rpy": [0, 0, 0]}
        )
        data["compliance"]["virtual_objects"][name] = block
    kept = data["virtual_objects"][:k]
    data["virtual_objects"] = kept
    data["compliance"]["virtual_objects"] = {
        v["name"]: data["compliance"]["virtual_objects"][v["name"]] for v in kept
    }
    data["name"] = f"baxter-{k}-virtual-objects"
    sc = scenario_from_dict(data)
    assert isinstance(sc, SpatialScenario)
    return sc


def _jacobian(ctl: SpatialController, n: int) -> Callable[[], object]:
    """One Pinocchio frame Jacobian (the first tip, LOCAL, forward kinematics included) on
    the controller's model, cycling through seeded postures."""
    rng = np.random.default_rng(1)
    Q = itertools.cycle([ctl.q_ref + 0.01 * rng.standard_normal(ctl.n_joints) for _ in range(n)])
    model = ctl.robot.model
    data, fid = model.createData(), ctl.chain.tip_ids[0]
    return lambda: pin.computeFrameJacobian(model, data, next(Q), fid, pin.LOCAL)


def _ticker(ctl: SpatialController, n: int) -> Callable[[], object]:
    rng = np.random.default_rng(0)
    Q = [ctl.q_ref + 0.01 * rng.standard_normal(ctl.n_joints) for _ in range(n)]
    it, dq = itertools.cycle(Q), np.zeros(ctl.n_joints)
    return lambda: ctl.update(next(it), dq)


def _parts(ctl: SpatialController, n: int) -> dict[str, Callable[[], object]]:
    """The Jacobian reference call, the kinematics both ways and the library's K_j + g."""
    rng = np.random.default_rng(1)
    Q = [ctl.q_ref + 0.01 * rng.standard_normal(ctl.n_joints) for _ in range(n)]
    model, ch = ctl.robot.model, ctl.chain
    data = model.createData()
    fid, frames = ch.tip_ids[0], [*ch.tip_ids, *ch.vo_ids]
    cyc = [itertools.cycle(Q) for _ in range(4)]
    assert ctl._tick is not None
    ip, fp = ctl._tick.pack.ip, ctl._tick.pack.fp

    def pinocchio_pass() -> object:
        q = next(cyc[1])
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = [pin.getFrameJacobian(model, data, f, pin.LOCAL) for f in frames]
        return J, pin.computeGeneralizedGravity(model, data, q)

    def library() -> object:
        q = next(cyc[3])
        return ctl.stiffness(q), ctl.gravity_torque(q)

    pack, tau, dq = ctl._tick.pack, np.zeros(ctl.n_joints), np.zeros(ctl.n_joints)
    free = SpatialController.from_scenario(BUILTIN, "exact")
    free.set_safety(effort_limits=np.inf)
    it = [itertools.cycle(Q) for _ in range(2)]
    return {
        "jacobian": lambda: pin.computeFrameJacobian(model, data, next(cyc[0]), fid, pin.LOCAL),
        "compiled_tick_exact": lambda: pack.tick(next(it[0]), dq, tau, 0),
        "tick_exact_no_effort_limits": lambda: free.update(next(it[1]), dq),
        "kinematics_pinocchio": pinocchio_pass,
        "kinematics_numba": lambda: kinematics(ip, fp, fp, next(cyc[2])),
        "library_exact_stiffness_and_gravity": library,
    }


def spatial_benchmarks(quick: bool = False) -> dict[str, Any]:
    """Median µs per call of the spatial ticks, the Jacobian, the parts and the growth with
    1–4 virtual objects, with the fitted exponents."""
    n = 8 if quick else 32
    exact = SpatialController.from_scenario(BUILTIN, "exact")
    fns: dict[str, Callable[[], object]] = {
        "tick_exact": _ticker(exact, n),
        "tick_paper": _ticker(SpatialController.from_scenario(BUILTIN, "paper"), n),
        "tick_lsq": _ticker(SpatialController.from_scenario(TWO_WRISTS, "exact"), n),
        **_parts(exact, n),
    }
    panda = SpatialController.from_scenario(PANDA, "exact")
    fns["panda/jacobian"] = _jacobian(panda, n)
    fns["panda/tick_exact"] = _ticker(panda, n)
    fns["panda/tick_paper"] = _ticker(SpatialController.from_scenario(PANDA, "paper"), n)
    for k in VOS:
        sc = vo_scenario(k)
        for method in ("exact", "paper"):
            fns[f"vo{k}/{method}"] = _ticker(SpatialController.from_scenario(sc, method), n)
    reps = {name: 100 if name.startswith("library") else 1000 for name in fns}
    if quick:
        reps = {k: 20 for k in reps}
    res = side_by_side(fns, rounds=2 if quick else 7, reps=reps, warmup=5 if quick else 50)
    out: dict[str, Any] = {"calls": res}
    med = {k: v["median_us"] for k, v in res.items()}
    out["scenarios"] = {
        name: {
            "jacobian_us": med[f"{pre}jacobian"],
            **{f"tick_{k}_us": med[f"{pre}tick_{k}"] for k in keys},
            **{
                f"tick_{k}_over_jacobian": med[f"{pre}tick_{k}"] / med[f"{pre}jacobian"]
                for k in keys
            },
        }
        for name, pre, keys in (
            (BUILTIN, "", ("exact", "paper")),
            (PANDA, "panda/", ("exact", "paper")),
        )
    }
    for method in ("exact", "paper"):
        t = [med[f"vo{k}/{method}"] for k in VOS]
        out[f"virtual_objects_{method}_us"] = dict(zip(map(str, VOS), t, strict=True))
        out[f"exponent_vo_{method}"] = exponent([float(k) for k in VOS], t)
    return out


__all__ = ["spatial_benchmarks", "vo_scenario"]
