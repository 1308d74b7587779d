"""Data flows one way (README, Layout): no package imports one further down the chain.

scenario → models → analysis → methods → solve/compare → control/batch → simulation → viz →
report → demo → bench → cli. Each import of an ``mpcc`` module is checked against this
order by reading the source (``ast``), so a back-reference fails here, not in review.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "src" / "mpcc"
RANK = {
    "types": 0,
    "errors": 0,
    "linalg": 1,
    "contacts": 1,
    "scenario": 2,
    "models": 3,
    "analysis": 4,
    "methods": 5,
    "solve": 6,
    "compare": 7,
    "control": 7,
    "batch": 8,
    "simulation": 8,
    "viz": 9,
    "sweep": 9,
    "report": 10,
    "demo": 11,
    "demo_spatial": 11,
    "bench": 12,
    "cli": 13,
    "__main__": 14,
}
"""The layer of every top-level unit of the package (``mpcc/__init__`` may use any)."""


def _unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "mpcc"


def _imports(path: Path) -> list[str]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("mpcc"):
            out.append(node.module)
        elif isinstance(node, ast.Import):
            out += [a.name for a in node.names if a.name.startswith("mpcc")]
    return out


FILES = sorted(ROOT.rglob("*.py"))


def test_every_unit_has_a_layer() -> None:
    units = {_unit(".".join(("mpcc", *p.relative_to(ROOT).with_suffix("").parts))) for p in FILES}
    assert units - {"mpcc", "__init__"} <= set(RANK), units - set(RANK)


@pytest.mark.parametrize("path", FILES, ids=[str(p.relative_to(ROOT)) for p in FILES])
def test_no_import_reaches_back_up_the_chain(path: Path) -> None:
    parts = path.relative_to(ROOT).with_suffix("").parts
    unit = parts[0] if len(parts) > 1 or parts[0] != "__init__" else "mpcc"
    if unit == "mpcc":
        return  # the flat public API re-exports from every layer
    bad = [m for m in _imports(path) if _unit(m) != unit and RANK[_unit(m)] > RANK[unit]]
    assert not bad, f"{'/'.join(parts)} ({unit}) imports {bad} from a later layer"
