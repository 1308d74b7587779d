"""The results on disk: ``DIR/samples.parquet``, a Parquet dataset of one file per chunk.

Each chunk file is written under a temporary name (a leading dot, which Parquet readers
skip) and then renamed with :func:`os.replace`, atomic on POSIX file systems: a reader,
a resumed sweep or a retried task sees a chunk whole or not at all. A chunk computed
twice (a task retried after its worker died) is the same table written to the same name,
so every sample is stored exactly once. ``DIR/sweep.json`` holds the spec; a directory
holding another sweep is refused.
"""

from __future__ import annotations

import json
import os
import re
import uuid
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from mpcc.sweep.spec import SweepError, SweepSpec

DATASET = "samples.parquet"
MANIFEST = "sweep.json"
_CHUNK = re.compile(r"^chunk-(\d{6,})\.parquet$")


def dataset_dir(out: str | Path) -> Path:
    return Path(out) / DATASET


def chunk_path(out: str | Path, chunk: int) -> Path:
    return dataset_dir(out) / f"chunk-{chunk:06d}.parquet"


def _atomic_write(path: Path, write: object) -> None:
    tmp = path.parent / f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp"
    try:
        write(tmp)  # type: ignore[operator]
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_chunk(table: pd.DataFrame, out: str | Path, chunk: int) -> Path:
    """Write one chunk's rows atomically; returns its path."""
    path = chunk_path(out, chunk)
    arrow = pa.Table.from_pandas(table, preserve_index=False)
    _atomic_write(path, lambda tmp: pq.write_table(arrow, tmp))
    return path


def done_chunks(out: str | Path) -> set[int]:
    """The chunks whose files are on disk."""
    folder = dataset_dir(out)
    if not folder.is_dir():
        return set()
    return {int(m.group(1)) for p in folder.iterdir() if (m := _CHUNK.match(p.name))}


def prepare_store(spec: SweepSpec, out: str | Path) -> None:
    """Create ``out`` for ``spec``, or check that it holds the same sweep.

    Raises:
        SweepError: ``out`` holds a different sweep (another spec's chunks).
    """
    root = Path(out)
    if root.exists() and not root.is_dir():
        raise SweepError("exists and is not a directory", field="--out")
    manifest = root / MANIFEST
    if manifest.is_file():
        old = json.loads(manifest.read_text(encoding="utf-8")).get("fingerprint")
        if old != spec.fingerprint():
            raise SweepError(
                f"{root} holds another sweep (fingerprint {old}, this one "
                f"{spec.fingerprint()}); give a new directory",
                field="--out",
            )
    dataset_dir(root).mkdir(parents=True, exist_ok=True)
    data = {"fingerprint": spec.fingerprint(), "spec": spec.model_dump(mode="json")}
    text = json.dumps(data, indent=2)
    _atomic_write(manifest, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def chunk_counts(out: str | Path, chunk: int) -> tuple[int, int]:
    """(rows, rows not closed) of a stored chunk."""
    closed = pq.read_table(chunk_path(out, chunk), columns=["closed"]).column("closed")
    n = len(closed)
    return n, n - int(pc.sum(closed).as_py() or 0)


def read_samples(out: str | Path) -> pd.DataFrame:
    """The stored samples as one table, sorted by ``sample``."""
    table = pd.read_parquet(dataset_dir(out))
    return table.sort_values("sample", kind="stable").reset_index(drop=True)
