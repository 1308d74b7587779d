"""The reports' prose template: blocks, placeholders, paragraphs (mpcc.report.template)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from mpcc.report import template

SRC = "".join(
    Path(template.__file__).with_name(f).read_text() for f in ("demo_text.py", "demo_markdown.py")
)


def test_every_block_the_demo_names_exists_and_every_block_is_used() -> None:
    named = set(re.findall(r'_FILE,\s*"([a-z0-9_]+)"', SRC))
    named |= {"extra_recompute", "extra_load_aware", "paper_rest", "paper_moving"}
    blocks = set(template._blocks("planar_demo.md"))
    assert named == blocks, named ^ blocks


def test_a_missing_placeholder_is_an_error_not_a_blank() -> None:
    with pytest.raises(KeyError):
        template.block("planar_demo.md", "finding_limits")


def test_wrapped_paragraphs_and_items_become_one_line_each() -> None:
    out = template.lines("planar_demo.md", "why_check")
    assert out[0] == "### Is the simulation right?"
    assert out[1] == ""
    assert len(out) == 3 and out[2].startswith("* Small loads:") and "  " not in out[2]
    assert out[2].endswith("against the independent static analysis.")


def test_a_fragment_keeps_its_leading_space() -> None:
    text = template.phrase("planar_demo.md", "finding_singular")
    assert text.startswith(" Its K_j") and "\n" not in text


def test_every_spatial_block_is_used() -> None:
    src = Path(template.__file__).with_name("spatial_demo_text.py").read_text()
    named = set(re.findall(r'_FILE,\s*"([a-z0-9_]+)"', src))
    named |= {"claim_b", "claim_c"} | {
        f"caption_{k}" for k in ("scene", "displacements", "clearance")
    }
    assert named == set(template._blocks("spatial_demo.md"))
