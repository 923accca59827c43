"""The results page leads with its answer, and says the same number wherever it says it:
the headline table against Fig. 4a's section, the README's copy against the page's."""
from __future__ import annotations

import re
from pathlib import Path

from itdt_rl.reporting.page import MARKER

ROOT = Path(__file__).resolve().parents[2]
PAGE, README = ROOT / "docs" / "results.md", ROOT / "README.md"


def blocks(path: Path) -> dict[str, str]:
    return {m.group("name"): m.group("body") for m in MARKER.finditer(path.read_text())}


def rows(block: str) -> dict[str, list[str]]:
    """A markdown table's rows by their first cell."""
    out = {}
    for line in block.strip().splitlines()[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        out[cells[0]] = cells
    return out


def line_of(path: Path, text: str) -> int:
    return path.read_text()[:path.read_text().index(text)].count("\n") + 1


def test_the_headline_numbers_are_the_sections_numbers():
    page = blocks(PAGE)
    head, fig4a, percent = rows(page["headline"]), rows(page["fig4a"]), rows(page["fig4a_percent"])
    claims = rows(page["summary"])
    assert {"SU-HATD3", "HADDPG", "MATD3", "MADDPG", "HASAC", "MASAC"} <= set(head)
    for name, cells in head.items():
        section = fig4a[name]
        # utility (mean +- 95% CI) and score are Fig. 4a's table's cells
        assert cells[2] == section[2] and cells[3] == section[4], name
        if name.endswith("(reference)") or name == "SU-HATD3":
            continue
        over = percent[f"SU-HATD3 over {name}"]
        assert cells[4:7] == [over[2], over[1], over[6]], name  # ours, paper, verdict
        claim = claims.get(f"Fig. 4a: SU-HATD3 beats {name}")
        if claim:
            assert claim[1:4] == [over[1], over[2], over[6]], name
    # the page's references are the ones every other page quotes at N=5, R=40
    assert [head[f"{p} (reference)"][2] for p in ("random", "greedy", "optimum")] == [
        "-879.7", "+423.6", "+950.3"]


def test_the_readme_shows_the_pages_headline_table_and_answer():
    page, readme = blocks(PAGE), blocks(README)
    assert readme["headline"] == page["headline"] and readme["answer"] == page["answer"]
    assert line_of(README, "<!-- /results:headline -->") <= 65  # the first screen
    assert len(README.read_text().splitlines()) < 200


def test_the_first_screen_holds_the_answer_in_short_lines():
    for name in ("answer", "fig4a_figure", "headline", "summary"):
        assert line_of(PAGE, f"<!-- /results:{name} -->") <= 60, name
    assert "![fig4a](results/fig4a/fig4a.png)" in blocks(PAGE)["fig4a_figure"]
    summary = blocks(PAGE)["summary"].strip().splitlines()
    assert len(summary) >= 12 and max(map(len, summary)) <= 300


def test_no_page_but_the_history_names_sessions():
    pages = [README, *(ROOT / "docs").glob("*.md")]
    named = [p.name for p in pages if p.name != "history.md"
             and re.search(r"\bsessions?\b", p.read_text(), re.I)]
    assert not named
