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
from typing import NamedTuple

from mpcc.sweep.chunk import compute_chunk
from mpcc.sweep.context import context
from mpcc.sweep.spatial import spatial_context
from mpcc.sweep.spec import SweepError, SweepSpec, load_sweep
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
