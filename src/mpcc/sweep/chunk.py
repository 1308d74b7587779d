"""One chunk's rows: its samples' parameters, the closure from their starts, each
method's figures, as one table (columns in docs/sweeps.md).

:func:`compute_chunk` is a pure function of the spec and the chunk number: every sample
is closed from starts that depend on its pose alone and evaluated with its own design,
so a row does not depend on the chunk that holds it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from mpcc.control import kernels as kn
from mpcc.sweep.closure import Closure, close_from_starts, closure_columns
from mpcc.sweep.context import Context, context
from mpcc.sweep.evaluate import FIELDS, evaluate_batch
from mpcc.sweep.seeds import start_postures
from mpcc.sweep.spatial import spatial_rows
from mpcc.sweep.spec import SweepSpec


def _evaluate(
    ctx: Context, method: str, Q: np.ndarray, closed: np.ndarray, params: dict[str, np.ndarray]
) -> np.ndarray:
    """The method's :data:`FIELDS` ``(N, 6)``; per sample C* scaled (:meth:`Context.C_star`)
    by its ``compliance_scale`` and ``compliance_scale_<point>`` and the virtual objects at
    its ``vo_offset_<name>``."""
    out = np.empty((Q.shape[0], len(FIELDS)))
    pack = ctx.batch.pack
    names = [f"vo_offset_{v}" for v in ctx.vo_names]
    swept = [n for n in names if n in params]
    blocks = [p for p in ctx.chain.points if f"compliance_scale_{p}" in params]
    keys = np.stack(
        [
            params["compliance_scale"],
            *(params[f"compliance_scale_{p}"] for p in blocks),
            *(params[n] for n in swept),
        ],
        axis=1,
    )
    combos, which = np.unique(keys, axis=0, return_inverse=True)
    vo_offsets = pack.fview(kn.F_VOOFF, (len(ctx.vo_names),))
    try:
        for g, combo in enumerate(combos):
            sel = np.flatnonzero(which.ravel() == g)
            C = ctx.C_star(combo[0], dict(zip(blocks, combo[1 : 1 + len(blocks)], strict=True)))
            pack.set_compliance(C)
            vo_offsets[:] = ctx.vo_offset0
            for n, value in zip(swept, combo[1 + len(blocks) :], strict=True):
                vo_offsets[names.index(n)] = value
            res = np.empty((sel.size, len(FIELDS)))
            Qs = np.ascontiguousarray(Q[sel])
            paper = method == "paper"
            evaluate_batch(pack.ip, pack.fp, pack.ws, Qs, closed[sel], paper, C, 3, ctx.rtol, res)
            out[sel] = res
    finally:
        pack.set_compliance(ctx.C0)
        vo_offsets[:] = ctx.vo_offset0
    return out


def _close(spec: SweepSpec, ctx: Context, poses: np.ndarray, pose_index: np.ndarray) -> Closure:
    """The kept closure of the samples (``closure.starts`` starts each)."""
    cl = spec.closure
    starts = [start_postures(ctx.q0, pose_index, k, cl.spread, cl.seed) for k in range(cl.starts)]
    return close_from_starts(ctx.chain, ctx.q0, poses, starts, cl)


def compute_chunk(spec: SweepSpec, chunk: int) -> pd.DataFrame:
    """The rows of one chunk (columns in docs/sweeps.md)."""
    spec_json = spec.model_dump_json()
    index = spec.chunk_indices(chunk)
    params = spec.parameters(index)
    if spec.spatial:
        rows = spatial_rows(spec, index, params)
        return _table(spec, {"sample": index, **params, **rows["cols"]}, rows["res"])
    offsets = np.stack([params[f"offset_{a}"] for a in ("x", "y", "angle")], axis=1)
    sets = params["contacts"].astype(np.int64) if spec.vary.contacts else np.zeros(index.size, int)
    ctx = context(spec_json, 0 if spec.vary.contacts else None)
    poses = ctx.pose0 + offsets
    m = ctx.q0.size
    Q, closed = np.empty((index.size, m)), np.zeros(index.size, dtype=bool)
    start, start_q = np.zeros(index.size, np.int64), np.empty((index.size, m))
    n_closed = np.zeros(index.size, np.int64)
    res: dict[str, np.ndarray] = {m: np.empty((index.size, len(FIELDS))) for m in spec.methods}
    for c in np.unique(sets):
        sel = np.flatnonzero(sets == c)
        ctx = context(spec_json, int(c) if spec.vary.contacts else None)
        cl = _close(spec, ctx, poses[sel], index[sel] // spec.n_design)
        Q[sel], closed[sel], start[sel], start_q[sel], n_closed[sel] = cl
        part = {k: v[sel] for k, v in params.items()}
        for method in spec.methods:
            res[method][sel] = _evaluate(ctx, method, cl.Q, cl.closed, part)
    cols: dict[str, Any] = {"sample": index, **params}
    if spec.vary.contacts:
        cols["contacts"] = sets
        for g in range(len(spec.vary.contacts[0])):
            cols[f"contact_{g}"] = np.array([spec.vary.contacts[c][g] for c in sets], dtype=object)
    cols.update(closure_columns(spec.closure.starts, start, n_closed, start_q, Q, poses, closed))
    return _table(spec, cols, res)


def _table(spec: SweepSpec, cols: dict[str, Any], res: dict[str, np.ndarray]) -> pd.DataFrame:
    """The chunk's table: ``cols`` and each method's :data:`FIELDS` columns."""
    for method in spec.methods:
        for k, name in enumerate(FIELDS):
            col = res[method][:, k]
            if name in ("realisable", "bounded"):
                cols[f"{method}_{name}"] = col > 0.5
            elif name == "free_modes":
                cols[f"{method}_{name}"] = col.astype(np.int64)
            else:
                cols[f"{method}_{name}"] = col
    return pd.DataFrame(cols)
