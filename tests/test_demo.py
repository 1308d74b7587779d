"""``mpcc demo --out DIR``: results.json of the required form, the plots and report.md."""

from __future__ import annotations

import json
from pathlib import Path

from mpcc.cli import main


def test_demo_writes_results_plots_and_report(tmp_path: Path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--duration", "0.3"]) == 0
    printed = capsys.readouterr().out
    assert "Demo summary" in printed
    data = json.loads((out / "results.json").read_text())
    runs = data["runs"]
    assert len(runs) == 4
    assert {(r["method"], r["object_only"]) for r in runs} == {
        (m, oo) for m in data["methods"] for oo in (False, True)
    }
    assert "paper" in data["methods"]
    for r in runs:
        assert {
            "method",
            "object_only",
            "object_displacement",
            "virtual_object_displacements",
            "linear_prediction",
            "min_clearance",
            "steady",
            "diverged",
            "duration",
            "timestep",
        } <= set(r)
        assert r["diverged"] is False
        if r["method"] == "paper":
            assert r["linear_prediction"] is None
    for m in data["methods"]:
        assert set(data["claims"][m]["simulated"]) >= {"a_object_same", "b_vo_moves_less"}
    report = (out / "report.md").read_text()
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert len(pngs) >= 7
    for name in pngs:
        assert f"]({name})" in report, name
        assert (out / name).stat().st_size > 10_000
    assert "## The paper's claims" in report and "| (a)" in report
