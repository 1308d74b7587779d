"""Sweeps: samples per second of the planar-workspace sweep on one core, and the speed-up
of a 2-worker Dask local cluster over a 1-worker one."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

from mpcc.sweep.runner import compute_chunk, sweep
from mpcc.sweep.spec import SweepSpec, load_sweep


def _exact_only(n: int, chunk_size: int, methods: tuple[str, ...] = ("exact",)) -> SweepSpec:
    """planar-workspace with ``methods`` (default ``exact`` only), its first ``n`` samples
    (x, y, angle grid)."""
    spec = load_sweep("planar-workspace")
    data = spec.model_dump()
    data["methods"] = list(methods)
    data["chunk_size"] = chunk_size
    grid = data["vary"]["pose"]["grid"]
    per_x = grid["y"]["num"] * grid["angle"]["num"]
    grid["x"]["num"] = max(1, min(grid["x"]["num"], -(-n // per_x)))
    return SweepSpec.model_validate(data)


def _samples_per_s(spec: SweepSpec, repeat: int) -> tuple[float, float]:
    """Samples per second of wall time and per second of this process's CPU time (the
    second is what one core does when other processes share it), best of ``repeat``."""
    compute_chunk(spec, 0)  # compile / load the kernels
    wall = cpu = float("inf")
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        for c in range(spec.n_chunks):
            compute_chunk(spec, c)
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return spec.n_samples / wall, spec.n_samples / cpu


def _cluster_seconds(spec: SweepSpec, workers: int, root: Path) -> float:
    """Wall time of the sweep on a warm local cluster (start-up and kernel loading not
    counted: a one-chunk sweep runs first on every worker)."""
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        client.run(lambda: compute_chunk(spec, 0))
        summary = sweep(spec, root / f"w{workers}", scheduler=cluster.scheduler_address)
    return summary.seconds


def sweep_benchmarks(quick: bool = False) -> dict[str, Any]:
    """``sweep_samples_per_s``: planar-workspace (closure + exact + true compliance) in
    this process, no Dask, no store; ``sweep_dask_efficiency``: (1-worker time / 2-worker
    time) / 2 on a local cluster, the store written; ``sweep_dask_overhead``: 1-worker
    cluster time / in-process time − 1."""
    spec = _exact_only(1000 if quick else 18819, 512 if quick else 4096)
    out: dict[str, Any] = {"samples": spec.n_samples}
    out["samples_per_s"], out["samples_per_cpu_s"] = _samples_per_s(spec, 1 if quick else 3)
    # the built-in's methods (exact and paper): ~2 s of work, so that the cluster's fixed
    # costs do not decide the ratios (exact alone is ~1 s)
    dask_spec = _exact_only(2000 if quick else 18819, 256 if quick else 1024, ("exact", "paper"))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        t0 = time.perf_counter()
        sweep(dask_spec, root / "local")
        t_local = time.perf_counter() - t0
        t1 = _cluster_seconds(dask_spec, 1, root)
        t2 = _cluster_seconds(dask_spec, 2, root)
    out.update(
        dask_samples=dask_spec.n_samples,
        in_process_s=t_local,
        one_worker_s=t1,
        two_workers_s=t2,
        speedup_2_workers=t1 / t2,
        dask_efficiency=t1 / t2 / 2,
        dask_overhead=t1 / t_local - 1,
    )
    return out
