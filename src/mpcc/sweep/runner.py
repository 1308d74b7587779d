"""Running a sweep: chunks computed in this process or as Dask tasks, each written to the
store by whoever computes it (so a chunk is one task: compute, write, report counts).

:func:`compute_chunk` is a pure function of the spec and the chunk number; every sample
is closed from starts that depend on its pose alone (the scenario's posture, then seeded
perturbations), so the table does not depend on the order, the chunking, retries or
resumption. Chunks already on disk are skipped.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from mpcc.control import kernels as kn
from mpcc.sweep.closure import Closure, close_from_starts
from mpcc.sweep.context import Context, context
from mpcc.sweep.evaluate import FIELDS, evaluate_batch
from mpcc.sweep.spatial import spatial_context, spatial_rows
from mpcc.sweep.spec import SweepError, SweepSpec, load_sweep, start_postures
from mpcc.sweep.store import chunk_counts, done_chunks, prepare_store, write_chunk


class SweepSummary(NamedTuple):
    """What a sweep did (``mpcc sweep --json``).

    Attributes:
        samples: Rows in the store (all chunks, this run's and earlier ones).
        failed: Rows whose closure failed (``closed`` false).
        computed: Rows computed by this run.
        skipped_chunks: Chunks found on disk and not recomputed.
        seconds: Wall time of this run's computation, s (from the first worker's connection
            on Dask: a cluster's start-up is not counted, its workers' loading of the kernels is).
        postures_per_s: ``computed / seconds`` (0 when nothing was computed).
        workers: Dask workers used (0: in this process, no Dask).
        store: The Parquet dataset directory.
    """

    samples: int
    failed: int
    computed: int
    skipped_chunks: int
    seconds: float
    postures_per_s: float
    workers: int
    store: str


READY = (-1, 0, 0)
"""Yielded by the Dask route once a worker is connected: the clock starts there."""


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
    if spec.closure.starts > 1:
        cols["start"], cols["starts_closed"] = start, n_closed
    cols.update({f"start_{j}": start_q[:, j] for j in range(m)})
    cols.update({f"q_{j}": Q[:, j] for j in range(m)})
    cols.update({f"pose_{j}": poses[:, j] for j in range(3)})
    cols["closed"] = closed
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


def run_chunk(spec_json: str, out: str, chunk: int) -> tuple[int, int, int]:
    """Compute one chunk and store it: (chunk, rows, rows not closed). A Dask task."""
    spec = SweepSpec.model_validate_json(spec_json)
    table = compute_chunk(spec, chunk)
    write_chunk(table, out, chunk)
    return chunk, len(table), int((~table["closed"]).sum())


def _in_process(spec_json: str, out: str, pending: list[int]) -> Iterator[tuple[int, int, int]]:
    for chunk in pending:
        yield run_chunk(spec_json, out, chunk)


def _on_dask(
    spec_json: str, out: str, pending: list[int], workers: int | None, scheduler: str | None
) -> Iterator[tuple[int, int, int]]:
    """Chunks as Dask tasks, keyed by the spec and the store (two sweeps sharing a cluster
    never share a key), retried on other workers when theirs dies."""
    import hashlib

    from distributed import Client, LocalCluster, as_completed

    tag = hashlib.sha256(f"{spec_json}|{out}".encode()).hexdigest()[:16]

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
    try:
        with Client(cluster if cluster is not None else scheduler) as client:
            client.wait_for_workers(1)
            yield READY
            futures = client.map(
                run_chunk,
                [spec_json] * len(pending),
                [out] * len(pending),
                pending,
                key=[f"mpcc-sweep-{tag}-{c}" for c in pending],
                retries=2,
            )
            for fut in as_completed(futures):
                yield fut.result()
    finally:
        if cluster is not None:
            cluster.close()


def _progress(total: int, show: bool) -> tuple[Callable[[int], None], Callable[[], None]]:
    if not show:
        return (lambda n: None), (lambda: None)
    from rich.console import Console
    from rich.progress import Progress

    bar = Progress(console=Console(stderr=True), transient=True)
    task = bar.add_task("sweep", total=total)
    bar.start()
    return (lambda n: bar.advance(task, n)), bar.stop


def sweep(
    spec: SweepSpec | str | Path | dict,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
) -> SweepSummary:
    """Run a sweep into ``out`` (docs/sweeps.md); chunks already stored are skipped.

    Args:
        spec: A :class:`SweepSpec`, a spec file, a built-in sweep's name or a mapping.
        out: The results directory (``out/samples.parquet``).
        workers: Start a local Dask cluster of this many worker processes.
        scheduler: The address of a running Dask scheduler (``tcp://host:8786``).
        progress: Show a progress bar on standard error.

    Raises:
        SweepError: A bad spec, ``workers`` below 1, both ``workers`` and ``scheduler``,
            or ``out`` holding another sweep.
    """
    spec = spec if isinstance(spec, SweepSpec) else load_sweep(spec)
    if workers is not None and workers < 1:
        raise SweepError(f"must be at least 1, got {workers}", field="--workers")
    if workers is not None and scheduler is not None:
        raise SweepError("give --workers or --scheduler, not both", field="--scheduler")
    spec.check_axes()  # a bad spec or scenario fails before any output
    if spec.extra_columns and not spec.spatial:
        raise SweepError(
            "spatial scenarios only (joint torques under the load)", field="extra_columns"
        )
    if spec.spatial:
        spatial_context(spec.model_dump_json())
    for c in range(max(len(spec.vary.contacts), 1) if not spec.spatial else 0):
        context(spec.model_dump_json(), c if spec.vary.contacts else None)
    out = Path(out).resolve()
    prepare_store(spec, out)
    done = done_chunks(out) & set(range(spec.n_chunks))
    pending = [c for c in range(spec.n_chunks) if c not in done]
    samples = failed = 0
    for c in sorted(done):
        n, f = chunk_counts(out, c)
        samples, failed = samples + n, failed + f
    spec_json = spec.model_dump_json()
    dask = workers is not None or scheduler is not None
    results: Iterable[tuple[int, int, int]] = (
        _on_dask(spec_json, str(out), pending, workers, scheduler)
        if dask and pending
        else _in_process(spec_json, str(out), pending)
    )
    advance, stop = _progress(spec.n_samples, progress)
    advance(samples)
    t0 = time.perf_counter()
    computed = 0
    n_workers = 0
    try:
        for chunk, n, f in results:
            if chunk == READY[0]:
                t0 = time.perf_counter()  # cluster start-up is not computation
                continue
            computed, samples, failed = computed + n, samples + n, failed + f
            advance(n)
    finally:
        stop()
    seconds = time.perf_counter() - t0
    if dask:
        n_workers = workers if workers is not None else _scheduler_workers(scheduler)
    return SweepSummary(
        samples,
        failed,
        computed,
        len(done),
        seconds,
        computed / seconds if computed and seconds > 0 else 0.0,
        n_workers,
        str(out / "samples.parquet"),
    )


def _scheduler_workers(address: str | None) -> int:
    from distributed import Client

    with Client(address) as client:
        return len(client.scheduler_info().get("workers", {}))


def atlas(
    spec: SweepSpec | str | Path | dict,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    plots: bool = True,
) -> tuple[SweepSummary, list[Path]]:
    """:func:`sweep` with a progress bar for a local run, then the maps
    (:mod:`mpcc.sweep.plots`) written into ``out``; the summary and the maps' paths."""
    from mpcc.sweep.plots import write_maps
    from mpcc.sweep.store import read_samples

    spec = spec if isinstance(spec, SweepSpec) else load_sweep(spec)
    summary = sweep(spec, out, workers=workers, scheduler=scheduler, progress=scheduler is None)
    maps = write_maps(read_samples(out), spec.varied(), spec.methods, out) if plots else []
    return summary, maps
