"""The policy-class campaign's table and figure against numbers worked out by hand."""
from __future__ import annotations

import pytest
from scipy import stats

from itdt_rl.reporting import coordination, figures, page

from .records import CURVE, REFS, record, write

TWO_ROUND = ["model.sensor_actor=two_round", "train.max_minutes=27"]
CLONE = [*TWO_ROUND, "+preset=clone_optimum_bc"]


def _campaign():
    defaults = [record("su_hatd3", s, u, curve=CURVE, overrides=["train.max_minutes=27"])
                for s, u in ((0, 600.0), (1, 700.0), (2, 800.0))]
    two_round = [record("su_hatd3", s, u, curve=CURVE, overrides=TWO_ROUND)
                 for s, u in ((0, 900.0), (1, 1000.0), (2, 1100.0))]
    clone = [record("su_hatd3", 0, 1000.0, curve=CURVE, overrides=CLONE)]
    for i, r in enumerate(defaults + two_round + clone):
        r["name"] = f"run{i}"
    return defaults + two_round + clone


def test_learners_are_named_by_class_and_clone_and_nothing_else_is_taken():
    assert coordination.learner_of({"overrides": CLONE}) == "two_round, after the clone"
    assert coordination.learner_of({"overrides": ["+preset=clone_optimum_bc"]}) == \
        "per_uav, after the clone"
    with pytest.raises(ValueError, match="algo.updater.actor_lr"):
        coordination.learner_of({"name": "x", "overrides": ["algo.updater.actor_lr=0.1"]})


def test_summary_scores_each_seed_and_compares_with_the_defaults():
    s = coordination.summarize(_campaign(), REFS)
    # score = (J + 800) / 2000
    assert s["defaults"]["scores"] == [0.7, 0.75, 0.8]
    assert s["two_round"]["scores"] == [0.85, 0.9, 0.95]
    assert "vs_defaults" not in s["defaults"]
    c = s["two_round"]["vs_defaults"]
    assert c["difference"] == pytest.approx(300.0)
    # above random: 1800 against 1500 -> +20%
    assert c["percent_above_random"] == pytest.approx(20.0)
    # equal variances (100^2), n=3 each: t = 300 / sqrt(2 * 100^2 / 3), 4 degrees of freedom
    t = 300.0 / (2 * 100.0 ** 2 / 3) ** 0.5
    assert c["welch_p"] == pytest.approx(2 * stats.t.sf(t, 4))
    half = stats.t.ppf(0.975, 2) * 100.0 / 3 ** 0.5
    assert s["two_round"]["utility"]["ci95"] == pytest.approx(half)


def test_table_rows_hold_the_lowest_seed_and_the_lead():
    table = coordination.coordination_table(coordination.summarize(_campaign(), REFS))
    lines = table.splitlines()
    assert lines[2].startswith("| defaults | 3 | +700 +- 248 | 0.700 0.750 0.800 | 0.700 |")
    two = next(line for line in lines if line.startswith("| two_round |"))
    assert "| 0.850 0.900 0.950 | 0.850 |" in two and "+20.0% [" in two
    assert two.endswith(", higher |") or two.endswith(", not significant at n=3/3 |")
    assert next(line for line in lines if line.startswith("| two_round, after the clone | 1 |"))


def test_page_and_figure_read_the_campaign_records(tmp_path):
    results = tmp_path / "results"
    write(results / "coordination" / "runs", _campaign())
    write(results / "fig4a" / "references", REFS.values())
    blocks = page.build(results)
    assert blocks["coordination"].splitlines()[0].startswith("| learner | seeds |")
    assert (results / "coordination" / "summary.csv").read_text().splitlines()[1] == \
        "defaults,0,600.0,0.7,800000,15680,30.0"
    written = figures.draw_all(results)
    assert results / "coordination" / "coordination.png" in written
