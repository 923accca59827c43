"""The results page's statistics (itdt_rl.reporting) against numbers worked out by hand."""
from __future__ import annotations

import math

import pytest
from scipy import stats

from itdt_rl.reporting import aggregates, claims, formatting, statistics

from .records import CURVE, GREEDY, RANDOM, REFS, record


def test_headline_mean_ci_score_percentages_and_welch_by_hand():
    runs = [record("su_hatd3", s, u, curve=CURVE, fidelity=f)
            for s, (u, f) in enumerate([(100.0, 50.0), (200.0, 52.0), (300.0, 54.0)])]
    runs += [record("maddpg", s, u, curve=CURVE, fidelity=40.0 + s)
             for s, u in enumerate([0.0, 50.0, 100.0])]
    runs += [record("haddpg", 0, 150.0, curve=CURVE)]
    h = aggregates.headline(runs, REFS)
    su = h["algos"]["su_hatd3"]
    # mean 200, sample std 100, t_{0.975,2} = 4.302653: 4.302653 * 100 / sqrt(3) = 248.414
    assert su["utility"]["mean"] == pytest.approx(200.0)
    assert su["utility"]["ci95"] == pytest.approx(248.414, abs=1e-3)
    assert su["score"] == pytest.approx((200 + 800) / (1200 + 800))  # 0.5
    assert su["fidelity"]["mean"] == pytest.approx(52.0)
    c = h["comparisons"]["maddpg"]
    # above random: 1000 against 850, (1000 - 850) / 850 = 17.647%; utility: (200 - 50) / 50
    assert c["percent_above_random"] == pytest.approx(100 * 150 / 850)
    assert c["percent_utility"] == pytest.approx(300.0)
    lo, hi = c["percent_above_random_ci95"]
    assert lo <= 100 * 150 / 850 <= hi
    # Welch by its formula: t = 150 / sqrt(100^2/3 + 50^2/3), Welch-Satterthwaite df
    va, vb = 100.0 ** 2 / 3, 50.0 ** 2 / 3
    t = 150 / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va ** 2 / 2 + vb ** 2 / 2)
    assert c["welch_p"] == pytest.approx(2 * stats.t.sf(t, df), rel=1e-9)
    assert c["verdict"] == "not significant at n=3/3"  # p = 0.104
    assert h["comparisons"]["haddpg"]["verdict"] == "n too small (n=3/1)"  # n = 1: no crash


def test_convergence_to_greedy_and_to_95_percent_of_final_from_random():
    rec = record("su_hatd3", 0, 610.0, curve=CURVE)
    c = statistics.convergence(rec, RANDOM, GREEDY)
    # greedy 400: first at 450 (480k frames, 6 min); 95% of 610 above -800: -800 + 0.95 * 1410
    # = 539.5, first at 600 (640k frames, 8 min)
    assert (c["greedy_frames"], c["greedy_minutes"]) == (480_000, 6.0)
    assert c["final95_level"] == pytest.approx(539.5)
    assert (c["final95_frames"], c["final95_minutes"]) == (640_000, 8.0)
    never = statistics.convergence(record("matd3", 0, 300.0, curve=CURVE[:2]), RANDOM, GREEDY)
    assert never["greedy_frames"] is None and never["greedy_minutes"] is None


def test_bootstrap_percent_is_the_percentile_interval_of_the_resampled_ratio():
    # a's resampled mean is 2, 3 or 4 (probability 1/4, 1/2, 1/4), b's always 1:
    # the percentages 100, 200, 300; the 2.5% and 97.5% quantiles are 100 and 300
    assert statistics.bootstrap_percent([2.0, 4.0], [1.0, 1.0]) == (100.0, 300.0)
    assert statistics.bootstrap_percent([2.0, 4.0], [1.0, 1.0]) == statistics.bootstrap_percent(
        [2.0, 4.0], [1.0, 1.0])  # seeded


def test_verdicts_follow_the_stated_rule():
    assert statistics.verdict(1.0, 0.049, (5, 5)) == "reproduced"
    assert statistics.verdict(-1.0, 0.049, (5, 5)) == "refuted"
    assert statistics.verdict(1.0, 0.05, (5, 5)) == "not significant at n=5/5"
    assert statistics.verdict(-1.0, 0.01, (5, 5), higher_is_claimed=False) == "reproduced"  # a delay
    assert statistics.verdict(1.0, None, (2, 1)) == "n too small (n=2/1)"


def test_grid_orders_points_numerically_and_splits_the_readings():
    runs = [record("su_hatd3", s, u + d, overrides=[f"env.num_uavs={n}", *extra])
            for n, d in ((10, 100.0), (3, 0.0)) for s, u in enumerate([1.0, 2.0, 3.0])
            for extra in ([], ["env.delay=per_task"])]
    g = aggregates.grid(runs, [], formatting.point_label)
    assert [e["point"] for e in g["points"]] == ["N=3", "N=10"]
    learned, _ = aggregates.columns_of(g)
    assert learned == [("su_hatd3", (), "makespan"), ("su_hatd3", (), "per_task")]
    assert aggregates.series_of(g, learned[1]) == [(2.0, 1.0, 3), (102.0, 1.0, 3)]


def test_update_order_stability_compares_the_late_bands_by_hand():
    """The band of the last 40% of evaluations (frames >= 480k of 800k) per run, and
    Welch's test of sequential against simultaneous on them."""
    def late(band, last_below):  # evaluations at 480k..800k: peak 500, low 500 - band
        tail = [(f, 0.0, u) for f, u in zip(range(480_000, 800_001, 80_000),
                                            [500.0 - band, 500.0, 450.0, 480.0,
                                             500.0 - last_below])]
        return [(160_000, 0.0, -2_000.0), *tail]  # the early -2,000 lies outside the window
    runs = [record("su_hatd3", s, 0.0, curve=late(b, 0.0)) for s, b in enumerate([90, 100, 110])]
    runs += [record("matd3", s, 0.0, curve=late(b, 50.0)) for s, b in enumerate([280, 300, 320])]
    h = aggregates.headline(runs, REFS)
    su, ma = h["algos"]["su_hatd3"], h["algos"]["matd3"]
    assert su["end_band"]["mean"] == pytest.approx(100.0)
    assert ma["end_band"]["mean"] == pytest.approx(300.0)
    assert su["end_below_peak"]["mean"] == 0.0 and ma["end_below_peak"]["mean"] == 50.0
    c = h["update_order"]["su_hatd3-matd3"]
    # sample std 10 and 20, n 3 each: t = -200 / sqrt(100/3 + 400/3) = -15.49,
    # Welch-Satterthwaite df = (500/3)^2 / ((100/3)^2/2 + (400/3)^2/2) = 2.94
    t = -200.0 / math.sqrt(500.0 / 3)
    df = (500.0 / 3) ** 2 / ((100.0 / 3) ** 2 / 2 + (400.0 / 3) ** 2 / 2)
    assert c["difference"] == pytest.approx(-200.0)
    assert c["welch_p"] == pytest.approx(2 * stats.t.sf(abs(t), df))
    assert c["verdict"] == "reproduced" and "haddpg-maddpg" not in h["update_order"]
    rows = {r[0]: r for r in claims.fig4a_summary(h, runs)}
    assert rows["Sec. V-A: the sequential update learns more stably (SU-HATD3 against "
                "MATD3)"][-1] == "reproduced"
