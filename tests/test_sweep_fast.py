"""The sweep's compiled per-sample figures (extreme eigenvalues by Householder + QL, free
modes by Jacobi) against LAPACK and the library, on one chunk of the built-in sweep."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import mpcc
from mpcc.control import kernels as kn
from mpcc.sweep import load_sweep
from mpcc.sweep.runner import compute_chunk
from mpcc.sweep.spec import SweepSpec


@pytest.fixture(scope="module")
def chunk() -> pd.DataFrame:
    data = load_sweep("planar-workspace").model_dump()
    data["chunk_size"] = 300
    spec = SweepSpec.model_validate(data)
    return compute_chunk(spec, int(np.random.default_rng(11).integers(spec.n_chunks)))


@pytest.mark.parametrize("method", ["exact", "paper"])
def test_eigenvalue_range_equals_lapack(chunk: pd.DataFrame, method: str) -> None:
    rows = chunk[chunk["closed"]]
    assert len(rows) > 200
    Q = rows[[f"q_{j}" for j in range(10)]].to_numpy()
    ba = mpcc.BatchAnalysis("planar-collision-avoidance")
    K = ba.stiffness(Q, method).K
    w = np.linalg.eigvalsh(0.5 * (K + K.transpose(0, 2, 1)))
    k_max = rows[f"{method}_k_max"].to_numpy()
    # exact's K_j is well conditioned: round-off; paper's has three exact zeros and
    # entries to 1e7 N·m/rad, its own round-off is ~1e-8 relative
    rtol = 1e-12 if method == "exact" else 1e-7
    np.testing.assert_allclose(k_max, w[:, -1], rtol=rtol)
    np.testing.assert_allclose(rows[f"{method}_k_min"], w[:, 0], rtol=0, atol=rtol * k_max.max())


def test_exact_error_and_realisable_equal_the_batch_analysis(chunk: pd.DataFrame) -> None:
    rows = chunk[chunk["closed"]]
    Q = rows[[f"q_{j}" for j in range(10)]].to_numpy()
    ba = mpcc.BatchAnalysis("planar-collision-avoidance")
    st = ba.stiffness(Q, "exact")
    tc = ba.true_compliance(Q, st.K)
    C_star = ba.pack.fview(kn.F_C, (6, 6))
    err = np.array(
        [
            max(
                np.linalg.norm(C[b : b + 3, b : b + 3] - C_star[b : b + 3, b : b + 3])
                / np.linalg.norm(C_star[b : b + 3, b : b + 3])
                for b in (0, 3)
            )
            for C in tc.C
        ]
    )
    ok = tc.bounded
    assert ok.sum() > 200
    np.testing.assert_array_equal(rows["exact_bounded"].to_numpy()[ok], True)
    np.testing.assert_allclose(
        rows["exact_error_max"].to_numpy()[ok], err[ok], rtol=1e-9, atol=1e-13
    )
    np.testing.assert_array_equal(rows["exact_realisable"].to_numpy(), st.ok)


@pytest.mark.parametrize("pick", [0, 1, 2])
def test_paper_free_modes_equal_the_library(chunk: pd.DataFrame, pick: int) -> None:
    rows = chunk[chunk["closed"]]
    row = rows.iloc[int(np.random.default_rng(pick).integers(len(rows)))]
    data = mpcc.load_scenario("planar-collision-avoidance").model_dump()
    data["object"]["pose"] = [float(row[f"pose_{j}"]) for j in range(3)]
    q = [float(row[f"q_{j}"]) for j in range(10)]
    data["arms"][0]["q"], data["arms"][1]["q"] = q[:5], q[5:]
    sol = mpcc.solve(mpcc.scenario_from_dict(data), "paper")
    assert row["paper_free_modes"] == sol.true.zero_stiffness_modes
    assert row["paper_bounded"] == (sol.C_points is not None)
    if sol.C_points is not None:
        worst = max(e.relative_error for e in sol.true_errors)
        np.testing.assert_allclose(row["paper_error_max"], worst, rtol=1e-6)
