"""Sweeps on a Dask local cluster (real worker processes): the same table as in-process,
and every sample stored exactly once when a worker process is killed mid-sweep."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from mpcc.sweep import read_samples
from mpcc.sweep.runner import SweepSummary, sweep
from mpcc.sweep.store import done_chunks
from tests.sweep_specs import small_spec

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster() -> Any:
    """One local cluster of 2 worker processes (each behind a nanny that restarts it)."""
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        yield c


def test_local_cluster_gives_the_in_process_table(tmp_path: Path, cluster: Any) -> None:
    sweep(small_spec(), tmp_path / "local")
    summary = sweep(small_spec(), tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert summary.workers == 2 and summary.samples == 48 and summary.computed == 48
    pd.testing.assert_frame_equal(read_samples(tmp_path / "dask"), read_samples(tmp_path / "local"))


def _slow_spec() -> dict[str, Any]:
    """30 chunks of 4 samples, half of them out of reach (10 000 Newton steps each)."""
    spec = small_spec(chunk_size=4, methods=["exact"], closure={"max_iterations": 10000})
    spec["vary"] = {
        "pose": {
            "grid": {
                "x": {"start": -0.15, "stop": 0.15, "num": 30},
                "y": {"start": -0.2, "stop": 0.5, "num": 4},
            }
        }
    }
    return spec


def _kill_a_busy_worker(client: Any) -> None:
    busy = [w for w, keys in client.processing().items() if keys]
    pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
    os.kill(pid, signal.SIGKILL)


def test_a_killed_worker_loses_no_sample_and_duplicates_none(tmp_path: Path, cluster: Any) -> None:
    from distributed import Client

    out = tmp_path / "atlas"
    n_chunks = 30
    with Client(cluster) as client:
        result: list[SweepSummary] = []
        runner = threading.Thread(
            target=lambda: result.append(
                sweep(_slow_spec(), out, scheduler=cluster.scheduler_address)
            )
        )
        runner.start()
        deadline = time.monotonic() + 90
        while not done_chunks(out) and time.monotonic() < deadline:
            time.sleep(0.01)
        _kill_a_busy_worker(client)
        at_kill = len(done_chunks(out))
        runner.join(timeout=120)
    assert 0 < at_kill < n_chunks  # the kill came in the middle of the sweep
    assert result and result[0].samples == 120
    table = read_samples(out)
    np.testing.assert_array_equal(table["sample"], np.arange(120))  # each exactly once
    assert len(list((out / "samples.parquet").glob("chunk-*.parquet"))) == n_chunks
    sweep(_slow_spec(), tmp_path / "local")
    pd.testing.assert_frame_equal(table, read_samples(tmp_path / "local"))
