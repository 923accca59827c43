"""docs/model.md maps every step of the model to ``name`` ``file.py:LINE`` under
itdt_rl/envs/; each row must still point at a line that holds its name."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ROW = re.compile(r"`(\w+)` `((?:physics|itdt_env|observation|config)\.py):(\d+)`")
ROWS = ROW.findall((ROOT / "docs" / "model.md").read_text())


def test_the_page_has_its_map():
    assert len(ROWS) >= 30


@pytest.mark.parametrize(("name", "path", "line"), ROWS, ids=lambda v: str(v))
def test_row_points_at_its_name(name: str, path: str, line: str) -> None:
    lines = (ROOT / "itdt_rl" / "envs" / path).read_text().splitlines()
    assert int(line) <= len(lines), f"{path} has {len(lines)} lines, not {line}"
    held = lines[int(line) - 1]
    assert name in held, f"docs/model.md: {path}:{line} holds {held.strip()!r}, not {name!r}"
