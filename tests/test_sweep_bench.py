"""``mpcc bench --only sweep --json`` runs and reports its keys (structure only: no
timing is asserted)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mpcc.cli import main


def test_bench_sweep_json_reports_its_keys(capfd: pytest.CaptureFixture[str]) -> None:
    """The CLI runs the benchmarks in a child process (one BLAS thread): its output is
    read from the file descriptors."""
    code = main(["bench", "--only", "sweep", "--json", "--quick"])
    out, err = capfd.readouterr()
    assert code == 0, err
    res = json.loads(out)
    for key in ("sweep_samples_per_s", "sweep_dask_efficiency"):
        assert np.isfinite(res[key]) and res[key] > 0
        assert res["targets"][key]["measured"] == res[key]
        assert isinstance(res["targets"][key]["met"], bool)
    w = res["sweep"]
    for key in (
        "samples",
        "samples_per_s",
        "samples_per_cpu_s",
        "dask_samples",
        "in_process_s",
        "one_worker_s",
        "two_workers_s",
        "speedup_2_workers",
        "dask_efficiency",
        "dask_overhead",
    ):
        assert key in w and np.isfinite(w[key]), key
    assert w["samples"] >= 1000 and w["dask_samples"] >= 2000
    np.testing.assert_allclose(w["dask_efficiency"], w["speedup_2_workers"] / 2, rtol=1e-12)
    np.testing.assert_allclose(
        w["speedup_2_workers"], w["one_worker_s"] / w["two_workers_s"], rtol=1e-12
    )
    assert res["sweep_samples_per_s"] == w["samples_per_s"]
    assert set(res) >= {"machine", "command", "quick"} and res["quick"] is True
