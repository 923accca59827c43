"""Every fenced block in README.md and docs/*.md is either run (python, bash), parsed
(yaml), or explicitly marked as not code (text)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
ALLOWED = {"python", "bash", "yaml", "text"}
FENCE = re.compile(r"^```(\S*)", re.MULTILINE)


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.name)
def test_every_block_has_a_known_language(path: Path) -> None:
    fences = FENCE.findall(path.read_text())
    openings = fences[0::2]  # every other fence opens a block
    bad = [lang or "<none>" for lang in openings if lang not in ALLOWED]
    assert not bad, f"{path.name}: blocks with languages {bad}; use one of {sorted(ALLOWED)}"
