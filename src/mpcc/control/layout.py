r"""The packed arguments of the compiled kernels, declared once: slots, blocks, allocation.

Every compiled kernel takes two or three arrays: ``ip`` (int64) and ``fp`` (float64, the
constants), ``ws`` (float64, the workspace; the packers put it in ``fp`` after the
constants). A *slot* is an index into ``ip``; a declaration (:class:`Layout`) lists each
slot once with its name, its shape in the model's sizes and its meaning:

* ``ints``: integers held in ``ip`` itself at the slot (a scalar, or a short list in
  consecutive slots, e.g. ``(6,)``);
* ``lists``: integer lists in ``ip``'s tail; ``ip[slot]`` is where the list starts;
* ``consts``: float blocks in ``fp``; ``ip[slot]`` is the block's offset;
* ``work``: float blocks of the workspace; ``ip[slot]`` is the offset.

Slots are numbered in declaration order (``ints``, ``lists``, ``consts``, ``work``)
from ``first``; the slot modules (:mod:`mpcc.control.kernel_slots`,
:mod:`mpcc.control.spatial_slots`) publish them as module constants and the packers
(:mod:`mpcc.control.pack`, :mod:`mpcc.control.spatial_pack`) allocate the blocks from
the same declaration with :func:`allocate`.

The compiled code freezes the slot numbers (module globals) when it is compiled, and
numba's on-disk cache keys a kernel on its own source file only.
:func:`key_cache_on_layout` adds :func:`fingerprint` (a hash of every declared number)
to the cache key of each kernel of a module, so a kernel compiled for another layout is
never loaded: it is compiled again.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Iterable, Mapping
from types import ModuleType
from typing import Any, NamedTuple

import numpy as np
from numba.core.caching import Cache
from numba.core.dispatcher import Dispatcher

LAYOUT_MODULES = ("mpcc.control.kernel_slots", "mpcc.control.spatial_slots")
"""The modules whose numbers the compiled kernels freeze (:func:`fingerprint`)."""


class Entry(NamedTuple):
    """One declared slot.

    Attributes:
        name: The slot constant, e.g. ``"W_K"`` (``I_``: integers, ``F_``: constants,
            ``W_``: workspace).
        shape: Its shape in the model's sizes, a Python expression, e.g. ``"(m, m)"``.
        meaning: One line: what it holds, with units.
    """

    name: str
    shape: str
    meaning: str


class Layout(NamedTuple):
    """A declaration: the slots of one kind of packed arguments (module docstring)."""

    ints: tuple[Entry, ...]
    lists: tuple[Entry, ...]
    consts: tuple[Entry, ...]
    work: tuple[Entry, ...]
    first: int = 0
    """The first slot's number."""


class Blocks(NamedTuple):
    """Where the blocks of one layout sit for one model (:func:`allocate`)."""

    ip_size: int
    """Entries of ``ip``: the slots, then the lists."""
    fp_size: int
    """Entries of ``fp``: the constants, then the workspace."""
    offsets: dict[int, tuple[int, int]]
    """Per block's slot: (offset in its array, entries)."""


_EVAL_GLOBALS: dict[str, Any] = {"__builtins__": {}, "max": max, "min": min}


def shape_of(entry: Entry, sizes: Mapping[str, int]) -> tuple[int, ...]:
    """The entry's shape for the model's ``sizes`` (``{"m": 14, ...}``)."""
    shape = eval(entry.shape, _EVAL_GLOBALS, dict(sizes))
    return tuple(int(n) for n in (shape if isinstance(shape, tuple) else (shape,)))


def int_width(entry: Entry) -> int:
    """Slots an ``ints`` entry takes (its shape's literal size)."""
    return max(math.prod(shape_of(entry, {})), 1)


def numbers(layout: Layout, taken: Mapping[str, int] | None = None) -> dict[str, int]:
    """The slot number of every entry, in declaration order from ``layout.first``.

    Args:
        layout: The declaration.
        taken: Slots of another layout this one shares (an entry of that name keeps its
            number there; e.g. the spatial layout's planar blocks).

    Returns:
        Slot number per name (the shared ones included).
    """
    return _number(layout, taken or {})[0]


def n_slots(layout: Layout, taken: Mapping[str, int] | None = None) -> int:
    """One past the last slot the layout numbers."""
    return _number(layout, taken or {})[1]


def _number(layout: Layout, shared: Mapping[str, int]) -> tuple[dict[str, int], int]:
    out: dict[str, int] = {}
    at = layout.first
    for e in (*layout.ints, *layout.lists, *layout.consts, *layout.work):
        if e.name in out:
            raise ValueError(f"slot {e.name} declared twice")
        if e.name in shared:
            out[e.name] = shared[e.name]
        else:
            out[e.name] = at
            at += int_width(e) if e in layout.ints else 1
    return out, at


def allocate(
    slots: Mapping[str, int],
    head: int,
    lists: Iterable[Entry],
    consts: Iterable[Entry],
    work: Iterable[Entry],
    sizes: Mapping[str, int],
) -> tuple[Blocks, np.ndarray]:
    """Lay the blocks out for one model and write their offsets into a new ``ip``.

    Args:
        slots: Slot number per name (:func:`numbers` of the layouts in use).
        head: Entries of ``ip`` before its tail (one past the last slot).
        lists, consts, work: The entries to allocate, in memory order (an entry takes
            at least one entry of its array).
        sizes: The model's sizes the shapes are written in.

    Returns:
        The blocks and ``ip`` (int64, offsets set, everything else 0).
    """
    offsets: dict[int, tuple[int, int]] = {}
    at = head
    for e in lists:
        n = math.prod(shape_of(e, sizes))
        offsets[slots[e.name]], at = (at, n), at + max(n, 1)
    ip = np.zeros(at, dtype=np.int64)
    fat = 0
    for e in (*consts, *work):
        n = math.prod(shape_of(e, sizes))
        offsets[slots[e.name]], fat = (fat, n), fat + max(n, 1)
    for slot, (off, _n) in offsets.items():
        ip[slot] = off
    return Blocks(at, fat, offsets), ip


# -- the cache key -------------------------------------------------------------------------
def fingerprint(modules: Iterable[ModuleType] | None = None) -> str:
    """A hash of every integer constant of the layout modules (:data:`LAYOUT_MODULES`):
    the slot numbers, the sizes of fixed blocks, the statuses' values."""
    import importlib

    mods = modules if modules is not None else map(importlib.import_module, LAYOUT_MODULES)
    h = hashlib.sha256()
    for mod in mods:
        items = sorted(
            (k, int(v))
            for k, v in vars(mod).items()
            if k.isupper() and isinstance(v, int) and not isinstance(v, bool)
        )
        h.update(repr((mod.__name__, items)).encode())
    return h.hexdigest()[:16]


def key_cache_on_layout(namespace: Mapping[str, Any], key: str | None = None) -> int:
    """Make numba's on-disk cache of every kernel defined in a module key on the layout.

    Call it at the end of each module whose compiled code reads the layout (or calls a
    kernel that does: a cached caller holds its callees' code). Each cached dispatcher of
    the module gets :func:`fingerprint` appended to its cache index key, so a kernel
    compiled for another layout is not found and is compiled again; switching back finds
    the first one.

    Args:
        namespace: The module's ``globals()``.
        key: The fingerprint (default :func:`fingerprint`).

    Returns:
        The number of kernels keyed.
    """
    fp = fingerprint() if key is None else key
    n = 0
    for obj in list(namespace.values()):
        if not isinstance(obj, Dispatcher) or obj.py_func.__module__ != namespace["__name__"]:
            continue
        cache = getattr(obj, "_cache", None)  # numba's FunctionCache (cache=True)
        if not isinstance(cache, Cache) or getattr(cache, "_mpcc_layout", None) == fp:
            continue
        setattr(cache, "_index_key", _LayoutKey(type(cache)._index_key.__get__(cache), fp))  # noqa: B010
        setattr(cache, "_mpcc_layout", fp)  # noqa: B010
        n += 1
    return n


class _LayoutKey:
    """numba's index key of a cached kernel, with the layout's fingerprint appended."""

    def __init__(self, base: Callable[[Any, Any], tuple[Any, ...]], fp: str) -> None:
        self.base, self.fp = base, fp

    def __call__(self, sig: Any, codegen: Any) -> tuple[Any, ...]:
        return (*self.base(sig, codegen), ("mpcc-layout", self.fp))
