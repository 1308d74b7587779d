"""The kernels' memory layout: declared once, allocated without overlap, and numba's
on-disk cache keyed on it (a kernel compiled for another layout is never run)."""

from __future__ import annotations

import ast
import importlib
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from numba.core.caching import Cache
from numba.core.dispatcher import Dispatcher

from mpcc.control import kernel_slots as ks
from mpcc.control import spatial_slots as sl
from mpcc.control.layout import allocate, fingerprint, shape_of

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "mpcc"
LAYOUT_READERS = ("kernel_slots", "spatial_slots", "kernels", "spatial_kernels", "kernel_")


def test_slots_are_the_declaration() -> None:
    """Every declared name is a module constant equal to its number; the numbers are
    distinct, the ints take their width, and N_SLOTS is one past the last."""
    for mod, slots in ((ks, ks.SLOTS), (sl, sl.SPATIAL_SLOTS)):
        for name, n in slots.items():
            assert getattr(mod, name) == n
    numbers = sorted([*ks.SLOTS.values(), *sl.SPATIAL_SLOTS.values()])
    assert len(set(numbers)) == len(numbers)
    assert ks.I_ROWS - ks.I_LC == 2 and ks.I_METHOD - ks.I_ROWS == 6
    assert max(ks.SLOTS.values()) == ks.N_SLOTS - 1
    assert min(sl.SPATIAL_SLOTS.values()) == ks.N_SLOTS
    assert max(sl.SPATIAL_SLOTS.values()) == sl.N_SPATIAL_SLOTS - 1
    with pytest.raises(AttributeError, match="W_K"):
        ks.W_NOT_A_SLOT  # noqa: B018


@pytest.mark.parametrize(
    "sizes",
    [ks.sizes(6, 6, 1, 5), ks.sizes(4, 3, 0, 4), sl.spatial_sizes(14, 1, 12, 14)],
)
def test_blocks_are_disjoint_and_large_enough(sizes: dict[str, int]) -> None:
    """Each block has its shape's entries, within its array, overlapping none."""
    layout = sl.SPATIAL if "nj" in sizes else ks.PLANAR
    slots = {**ks.SLOTS, **sl.SPATIAL_SLOTS}
    head = sl.N_SPATIAL_SLOTS if layout is sl.SPATIAL else ks.N_SLOTS
    blocks, ip = allocate(slots, head, layout.lists, layout.consts, layout.work, sizes)
    for entries, size, start in (
        (layout.lists, blocks.ip_size, head),
        ((*layout.consts, *layout.work), blocks.fp_size, 0),
    ):
        spans = []
        for e in entries:
            off, n = blocks.offsets[slots[e.name]]
            assert ip[slots[e.name]] == off and n == math.prod(shape_of(e, sizes))
            spans.append((off, off + max(n, 1)))
        spans.sort()
        assert spans[0][0] == start and spans[-1][1] == size
        assert all(a[1] == b[0] for a, b in itertools.pairwise(spans))
    assert len(ip) == blocks.ip_size


def test_fingerprint_sees_every_number() -> None:
    """Changing, adding or renaming one integer constant changes the fingerprint."""
    base = {"__name__": "m", "A": 1, "B": 2, "doc": "x"}
    ref = fingerprint([SimpleNamespace(**base)])  # type: ignore[list-item]
    for change in ({"A": 3}, {"C": 0}, {"B": 1, "A": 2}):
        assert fingerprint([SimpleNamespace(**{**base, **change})]) != ref  # type: ignore[list-item]
    assert fingerprint([SimpleNamespace(**{**base, "doc": "y"})]) == ref  # type: ignore[list-item]


def _reads_layout(path: Path) -> bool:
    src = path.read_text()
    if "cache=True" not in src:
        return False
    mods = [
        n.module
        for n in ast.walk(ast.parse(src))
        if isinstance(n, ast.ImportFrom) and n.module and n.module.startswith("mpcc.control")
    ]
    mods += [
        f"mpcc.control.{a.name}"
        for n in ast.walk(ast.parse(src))
        if isinstance(n, ast.ImportFrom) and n.module == "mpcc.control"
        for a in n.names
    ]
    return any(m.rsplit(".", 1)[-1].startswith(LAYOUT_READERS) for m in mods)


def test_every_kernel_reading_the_layout_keys_its_cache_on_it() -> None:
    """Each module with cached kernels that read the slots (or call kernels that do) has
    every cached kernel keyed on the current fingerprint."""
    fp = fingerprint()
    readers = [p for p in sorted(SRC.rglob("*.py")) if _reads_layout(p)]
    assert len(readers) >= 8
    for path in readers:
        name = ".".join(("mpcc", *path.relative_to(SRC).with_suffix("").parts))
        mod = importlib.import_module(name)
        kernels = [
            d
            for d in vars(mod).values()
            if isinstance(d, Dispatcher)
            and d.py_func.__module__ == name
            and isinstance(d._cache, Cache)
        ]
        assert kernels, name
        for d in kernels:
            assert getattr(d._cache, "_mpcc_layout", None) == fp, (name, d.py_func.__name__)


def test_statuses_by_name() -> None:
    """The statuses keep their values; describe names the code and the flags."""
    assert [int(s) for s in ks.Status] == [0, 1, 2, 3]
    assert [int(f) for f in ks.Flag] == [8, 16, 32, 64, 128]
    assert ks.CODE & min(ks.Flag) == 0 and max(ks.Status) <= ks.CODE
    assert tuple(ks.Status) == (ks.OK, ks.NOT_REALISABLE, ks.BAD_SIZE, ks.BAD_INPUT)
    assert ks.describe(ks.NOT_REALISABLE | ks.RANK_DROP | ks.SATURATED) == (
        "NOT_REALISABLE|SATURATED|RANK_DROP"
    )
    assert ks.describe(0) == "OK"


# -- a changed layout does not run a stale kernel ------------------------------------------
INSERT = '    ints=(\n        Entry("I_PROBE", "()", "a slot the test inserts"),\n'


def _copy(tmp: Path, keyed: bool) -> Path:
    root = tmp / ("keyed" if keyed else "unkeyed")
    shutil.copytree(SRC, root / "mpcc", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "tests" / "layout_probe.py", root / "layout_probe.py")
    if not keyed:  # the control: numba's own cache key only
        lay = root / "mpcc" / "control" / "layout.py"
        text = lay.read_text()
        line = "    fp = fingerprint() if key is None else key\n"
        assert line in text
        lay.write_text(text.replace(line, "    return 0\n" + line))
    return root


def _insert_slot(root: Path) -> None:
    path = root / "mpcc" / "control" / "kernel_slots.py"
    text = path.read_text()
    assert text.count("    ints=(\n") == 1
    path.write_text(text.replace("    ints=(\n", INSERT))


def _probe(root: Path) -> dict[str, Any] | None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = str(root)
    run = subprocess.run(
        [sys.executable, str(root / "layout_probe.py")],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if run.returncode != 0:  # a stale kernel may crash the process
        return None
    out: dict[str, Any] = json.loads(run.stdout.strip().splitlines()[-1])
    return out


def test_a_changed_layout_recompiles_and_a_stale_kernel_would_be_wrong(tmp_path: Path) -> None:
    """In a copy of the package with its own in-tree cache: run a kernel, insert a slot
    at the front of the planar layout (every slot renumbered), run again. Keyed on the
    layout, the second run compiles afresh and equals NumPy's τ; a third run loads it
    from the cache. Without the key (the control), the second run loads the kernel
    compiled for the old layout and its τ is wrong (or the process crashes)."""
    keyed, unkeyed = _copy(tmp_path, True), _copy(tmp_path, False)
    for root in (keyed, unkeyed):
        first = _probe(root)
        assert first is not None and first["misses"] >= 1 and first["clipped"]
        np.testing.assert_allclose(first["tau"], first["expected"], rtol=1e-12, atol=1e-12)
        _insert_slot(root)
    second = _probe(keyed)
    assert second is not None and second["slot_m1"] == first["slot_m1"] + 1
    assert second["hits"] == 0 and second["misses"] >= 1
    np.testing.assert_allclose(second["tau"], second["expected"], rtol=1e-12, atol=1e-12)
    third = _probe(keyed)
    assert third is not None and third["hits"] >= 1 and third["misses"] == 0
    np.testing.assert_array_equal(third["tau"], second["tau"])
    stale = _probe(unkeyed)
    assert stale is None or (
        stale["hits"] >= 1 and not np.allclose(stale["tau"], stale["expected"])
    )
