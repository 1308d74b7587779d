"""The reports' prose, kept as text: named blocks of a Markdown template file.

A template file (``report/templates/*.md``) holds blocks, each introduced by a line
``<!-- block: NAME -->`` and ending at the next such line; a block is Markdown with
``$name`` placeholders (:class:`string.Template`). Code computes the numbers and the table
rows; the words live in the template, so that the prose can be read and edited as prose.
A placeholder without a value is an error (``KeyError``), not a silent blank.
"""

from __future__ import annotations

import re
from functools import cache
from importlib import resources
from string import Template
from typing import Any

_MARK = re.compile(r"^<!-- block: ([a-z0-9_]+) -->$", re.MULTILINE)


@cache
def _blocks(file: str) -> dict[str, str]:
    text = resources.files("mpcc.report").joinpath("templates", file).read_text("utf-8")
    parts = _MARK.split(text)
    return {parts[i]: parts[i + 1].strip("\n") for i in range(1, len(parts), 2)}


def block(file: str, name: str, /, **values: Any) -> str:
    """The block ``name`` of the template ``file`` with its placeholders filled in.

    Raises:
        KeyError: No such block, or a placeholder without a value.
    """
    return Template(_blocks(file)[name]).substitute(values)


def phrase(file: str, name: str, /, **values: Any) -> str:
    """:func:`block` as one line: its lines joined with single spaces (a leading space,
    which lets a fragment follow a word, is kept)."""
    text = block(file, name, **values)
    lead = " " if text.startswith(" ") else ""
    return lead + " ".join(part.strip() for part in text.split("\n"))


def lines(file: str, name: str, /, **values: Any) -> list[str]:
    """:func:`block` as Markdown lines: a wrapped paragraph or list item becomes one line;
    blank lines, list items (``* ``), table rows, headings and images start a new one."""
    out: list[str] = []
    for raw in block(file, name, **values).split("\n"):
        line = raw.strip()
        if out and out[-1] and line and not line.startswith(("* ", "|", "#", "![")):
            out[-1] += " " + line
        else:
            out.append(line)
    return out
