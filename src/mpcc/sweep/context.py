"""A sweep's scenario prepared once per process: the batched analysis (constants packed
for the compiled kernels), the start posture, C* and the virtual objects' offsets; with
``vary.contacts``, one per contact set (the scenario with its grasps' contact types
replaced)."""

from __future__ import annotations

import functools
from typing import cast

import numpy as np

from mpcc.batch import BatchAnalysis
from mpcc.control import kernels as kn
from mpcc.errors import MpccError
from mpcc.scenario.load import load_planar_scenario, scenario_from_dict
from mpcc.scenario.schema import Scenario
from mpcc.sweep.spec import SweepError, SweepSpec


def _scenario(spec: SweepSpec, contacts: int | None) -> Scenario:
    """The spec's scenario, its grasps' contact types set to contact set ``contacts``.

    Raises:
        SweepError: The set does not give one type per grasp, or the grasp it makes
            cannot control the object (naming ``vary.contacts.<i>``).
    """
    sc = load_planar_scenario(spec.scenario, user="sweeps (mpcc sweep)")
    if contacts is None:
        return sc
    field = f"vary.contacts.{contacts}"
    types = spec.vary.contacts[contacts]
    if len(types) != len(sc.grasps):
        raise SweepError(f"give {len(sc.grasps)} contact types, one per grasp", field=field)
    data = sc.model_dump()
    for grasp, kind in zip(data["grasps"], types, strict=True):
        grasp["contact"] = kind
    out = cast(Scenario, scenario_from_dict(data))  # planar: the kind is unchanged
    try:
        BatchAnalysis(out)
    except MpccError as exc:
        raise SweepError(str(exc), field=field) from None
    return out


class Context:
    """A spec's scenario prepared once per process (constants packed for the kernels)."""

    def __init__(self, spec: SweepSpec, contacts: int | None = None) -> None:
        self.batch = BatchAnalysis(_scenario(spec, contacts))
        self.chain = self.batch.chain
        self.q0 = np.asarray(self.batch.q0, dtype=float)
        self.pose0 = self.chain.object_pose(self.q0)
        nl = self.chain.n_points
        self.C0 = self.batch.pack.fview(kn.F_C, (nl, nl)).copy()
        self.rtol = float(self.batch.pack.scal[kn.S_RTOL])
        self.vo_names = [p for p in self.chain.points if p != "object"]
        self.vo_offset0 = np.asarray(self.chain.vo_offset, dtype=float).copy()
        self._check_offsets(spec)
        self._check_blocks(spec)

    def C_star(self, scale: float, blocks: dict[str, float]) -> np.ndarray:
        r"""C* ``(nl, nl)`` scaled: :math:`s\,D C^*_0 D`, D block-diagonal with
        :math:`\sqrt{s_p} I_3` on point p's block (:math:`s_p` from ``blocks``, 1 for the
        others): a block-diagonal C* has block p times :math:`s\,s_p`, a coupling block
        :math:`C^*_{pq}` times :math:`s\sqrt{s_p s_q}` (D C* D stays positive definite)."""
        d = np.ones(self.C0.shape[0])
        for name, factor in blocks.items():
            i = self.chain.points.index(name)
            d[3 * i : 3 * i + 3] = np.sqrt(factor)
        return scale * (d[:, None] * self.C0 * d[None, :])

    def _check_blocks(self, spec: SweepSpec) -> None:
        """Scaled compliance blocks must name controlled points."""
        for name in spec.vary.compliance_blocks:
            if name not in self.chain.points:
                raise SweepError(
                    f"no such point; the points are {', '.join(self.chain.points)}",
                    field=f"vary.compliance_blocks.{name}",
                )

    def _check_offsets(self, spec: SweepSpec) -> None:
        """Swept virtual objects must exist and stay on their links (0 … link length)."""
        ch = self.chain
        for name, values in spec.vary.virtual_object_offsets.items():
            field = f"vary.virtual_object_offsets.{name}"
            if name not in self.vo_names:
                valid = ", ".join(self.vo_names) or "(none)"
                raise SweepError(
                    f"no such virtual object; virtual objects are {valid}", field=field
                )
            i = self.vo_names.index(name)
            start = ch.arm_slice(int(ch.vo_arm[i])).start
            length = float(ch.lengths[start + int(ch.vo_link[i]) - 1])
            bad = [v for v in values if v > length]
            if bad:
                raise SweepError(
                    f"{bad[0]} m lies beyond link {int(ch.vo_link[i])}'s length {length} m",
                    field=field,
                )


@functools.lru_cache(maxsize=16)
def context(spec_json: str, contacts: int | None = None) -> Context:
    """The :class:`Context` of a spec (and of its contact set ``contacts``), once per
    process."""
    return Context(SweepSpec.model_validate_json(spec_json), contacts)
