"""The results page's blocks and the scripts that write its records and figures, against
numbers worked out by hand."""
from __future__ import annotations

import json
import math

import pytest
from scipy import stats

from itdt_rl.reporting import aggregates, claims, constants, figures, formatting, page, statistics

from .records import CURVE, GREEDY, OPTIMUM, RANDOM, REFS, SCRIPTS, load, record, reference, write


def _results_script(tmp_path, *names, **env_vars):
    """``scripts/run_results.sh NAMES`` with a stand-in Python that logs its arguments (and
    names MADDPG the best simultaneous algorithm)."""
    import os
    import subprocess
    tmp_path.mkdir(parents=True, exist_ok=True)
    log, stub = tmp_path / "calls.txt", tmp_path / "python"
    stub.write_text(f'#!/usr/bin/env bash\nif [ "$1" = - ]; then cat >/dev/null; echo maddpg; '
                    f'exit 0; fi\necho "$*" >> {log}\n')
    stub.chmod(0o755)
    done = subprocess.run(["bash", str(SCRIPTS / "run_results.sh"), *names], check=False,
                          capture_output=True, text=True, env={**os.environ, "PYTHON": str(stub), "SEEDS": "0 1",
                                          **env_vars})
    return done, (log.read_text().splitlines() if log.exists() else [])




def _warm(algo, seed, utility, point, tag):
    r = record(algo, seed, utility, overrides=[point, constants.WARM_START])
    return {**r, "name": f"{algo}_seed{seed}{tag}", "commit": "1234567aaaa", "frames": 96000,
            "updates": 1536, "wall_minutes": 2.0,
            "init_from": f"docs/results/fig4a/runs/{algo}_seed{seed}.policy.pt",
            "source_commit": "abcdef0123456789", "source_frames": 800000}



def test_page_is_filled_between_markers_and_summary_says_what_is_missing(tmp_path):
    results = tmp_path / "results"
    write(results / "fig4a" / "references", REFS.values())
    write(results / "fig4a" / "runs",
          [record("su_hatd3", s, u, curve=CURVE) for s, u in enumerate([100.0, 200.0, 300.0])]
          + [record("maddpg", s, u, curve=CURVE) for s, u in enumerate([0.0, 50.0, 100.0])])
    # Fig. 6a: references only, at N=3 and N=10 (16 episodes, std 10: Welch p << 0.05);
    # its N=5 point is Fig. 4a's
    write(results / "fig6a" / "references",
          [dict(reference(p, v + d, overrides=[f"env.num_uavs={n}"]), name=f"{p}_N{n}")
           for n, d in ((3, -100.0), (10, 100.0)) for p, v in (("random", RANDOM),
                                                            ("greedy", GREEDY),
                                                            ("optimum", OPTIMUM))])
    doc = tmp_path / "results.md"
    doc.write_text("# page\n<!-- results:summary -->\nold\n<!-- /results:summary -->\n"
                   "text\n<!-- results:fig4a -->\n<!-- /results:fig4a -->\n"
                   "<!-- results:fig6a -->\n<!-- /results:fig6a -->\n"
                   "<!-- results:fig4a_claims -->\n<!-- /results:fig4a_claims -->\n"
                   "<!-- results:fig4b_claims -->\n<!-- /results:fig4b_claims -->\n"
                   "<!-- results:fig6a_claims -->\n<!-- /results:fig6a_claims -->\n")
    assert page.main(["--results", str(results), "--page", str(doc)]) == 0
    text = doc.read_text()
    assert "old" not in text and text.startswith("# page\n<!-- results:summary -->\n| claim |")
    assert "| Fig. 4a: SU-HATD3 beats MADDPG | +39% | +17.6% [" in text
    assert "| Fig. 4a: SU-HATD3 beats MATD3 | +12.56% | not yet run |" in text
    assert "| SU-HATD3 | 3 | +200 +- 248 | +100, +200, +300 | 0.50 | 800k / 15,680 / 30 |" in text
    assert "| N=3 | -900 | +300 | +1,100 |" in text
    assert "| N=5 | -800 | +400 | +1,200 |" in text  # Fig. 4a's references
    assert "| rises along the grid? | reproduced | reproduced | reproduced |" in text
    # random at N=3, 5 (Fig. 4a's) and 10: -800 - 100, -800, -800 + 100
    assert ("| Fig. 6a: utility rises with N (random, reference) | rises | -900 -> -800 -> -700 "
            "| reference (no training) |  |  | 16 | reproduced |") in text
    assert "| Fig. 6a: utility rises with N (trained at each point) | rises | not yet run |" in text
    assert "| Fig. 4b: learning rate 0.005 is the best" in text and "9 runs of 800k frames" in text
    summary = json.loads((results / "fig4a" / "summary.json").read_text())
    assert summary["algos"]["maddpg"]["utility"]["mean"] == pytest.approx(50.0)
    assert (results / "fig4a" / "summary.csv").read_text().startswith("algo,seed,frames")
    assert page.main(["--results", str(results), "--page", str(doc), "--check"]) == 0
    doc.write_text(text.replace("+200 +- 248", "+1"))
    assert page.main(["--results", str(results), "--page", str(doc), "--check"]) == 1


def test_the_scripts_docstring_examples_run():
    import doctest
    runs = load("results_runs")
    for module in (runs,):
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
        assert result.failed == 0, module.__name__


def test_results_runs_takes_overrides_after_options(monkeypatch, tmp_path):
    runs = load("results_runs")
    seen = []
    monkeypatch.setattr(runs, "ROOT", tmp_path)
    monkeypatch.setattr(runs.Campaign, "reference_one",
                        lambda self, fig, policy, overrides, name, work, out: seen.append(
                            (fig, policy, overrides, name)) or {"score": {"utility_mean": 1.0},
                                                                "wall_seconds": 0.0})
    runs.main(["fig6a", "--references", "random", "greedy", "--tag", "_N3", "--work",
               str(tmp_path), "--", "env.num_uavs=3", "env.delay=per_task"])
    assert seen == [("fig6a", p, ["env.num_uavs=3", "env.delay=per_task"], f"{p}_N3")
                    for p in ("random", "greedy")]
    with pytest.raises(SystemExit):
        runs.main(["fig6a", "--references", "random", "--", "algo=matd3"])


def test_figures_are_drawn_from_the_records_and_shown_on_the_page(tmp_path):
    results = tmp_path / "results"
    write(results / "fig4a" / "references", REFS.values())
    write(results / "fig4a" / "runs", [record(a, s, u + s, curve=CURVE)
                                       for a, u in (("su_hatd3", 600.0), ("matd3", 400.0))
                                       for s in range(2)])
    written = figures.draw_all(results)
    assert [p.name for p in written] == ["fig4a.png", "fig5.png"]
    # the curve's CSV: the mean of the two seeds' equal curves at 160k frames is -500
    rows = (results / "fig4a" / "fig4a.csv").read_text().splitlines()
    assert any(r.startswith("train,su_hatd3,utility,160000.0,-500.0,") for r in rows), rows[:3]
    doc = tmp_path / "results.md"
    doc.write_text("<!-- results:fig4a_figure -->\n<!-- /results:fig4a_figure -->\n")
    page.main(["--results", str(results), "--page", str(doc)])
    assert "![fig4a](results/fig4a/fig4a.png)" in doc.read_text()


def test_zero_shot_scores_a_fig4a_policy_at_another_scale_and_the_page_shows_it(
        tmp_path, monkeypatch, tiny_run):
    from itdt_rl.export import export_policy
    runs_mod = load("results_runs")
    fig4a = tmp_path / "docs" / "results" / "fig4a" / "runs"
    fig4a.mkdir(parents=True)
    export_policy(tiny_run, fig4a / "su_hatd3_seed0.policy.pt")
    (fig4a / "su_hatd3_seed0.json").write_text(json.dumps(record("su_hatd3", 0, 1.0)))
    monkeypatch.setattr(runs_mod, "ROOT", tmp_path)
    runs_mod.main(["fig6a", "--zero-shot", "--seeds", "0", "--tag", "_N3", "--work",
                   str(tmp_path / "work"), "--", "env.num_uavs=3"])
    rec = json.loads((tmp_path / "docs/results/fig6a/zero_shot/su_hatd3_seed0_N3.json").read_text())
    assert rec["env"]["num_uavs"] == 3 and rec["transfer"] == {"num_uavs": [2, 3]}
    assert rec["commit"] == "abcdef0123456789" and rec["frames"] == 800000  # the source's
    g = aggregates.grid([rec], [], formatting.point_label)
    assert aggregates.columns_of(g)[0] == [("su_hatd3", ("zero_shot_from=fig4a",), "makespan")]
    with pytest.raises(SystemExit):  # no such policy file
        runs_mod.main(["fig6a", "--zero-shot", "--seeds", "1", "--", "env.num_uavs=3"])
    # several grid points in one process: the existing record is kept, the new one written
    runs_mod.main(["fig6a", "--zero-shot", "--seeds", "0", "--work", str(tmp_path / "work"),
                   "--point", "_N3", "env.num_uavs=3", "--point", "_N4", "env.num_uavs=4"])
    shots = tmp_path / "docs/results/fig6a/zero_shot"
    assert json.loads((shots / "su_hatd3_seed0_N3.json").read_text()) == rec
    assert json.loads((shots / "su_hatd3_seed0_N4.json").read_text())["env"]["num_uavs"] == 4
    with pytest.raises(SystemExit):  # --point replaces --tag
        runs_mod.main(["fig6a", "--zero-shot", "--tag", "_N5", "--point", "_N4", "env.num_uavs=4"])


def test_a_zero_shot_column_holds_its_source_run_at_the_source_point(tmp_path):
    """Fig. 6a's N=5 point is Fig. 4a's: the zero-shot column there is the trained run."""
    results = tmp_path / "results"
    write(results / "fig4a" / "references", REFS.values())
    source = record("su_hatd3", 0, 700.0)
    source["score"]["utility_std"] = 100.0  # over its 16 scoring episodes
    write(results / "fig4a" / "runs", [source])
    shot = record("su_hatd3", 0, -400.0, overrides=["env.num_uavs=3", constants.ZERO_SHOT])
    shot["score"]["utility_std"] = 100.0
    write(results / "fig6a" / "zero_shot", [{**shot, "name": "su_hatd3_seed0_N3"}])
    page.build(results)
    g = json.loads((results / "fig6a" / "summary.json").read_text())
    cells = {(e["point"], tuple(r["setting"])): r["utility"]["mean"]
             for e in g["points"] for r in e["runs"]}
    # and no trained column: Fig. 6a has no run trained at its own points
    assert cells == {("N=3", (constants.ZERO_SHOT,)): -400.0, ("N=5", (constants.ZERO_SHOT,)): 700.0}
    shot5 = {**source, "overrides": ["env.num_uavs=5", constants.ZERO_SHOT]}
    rows = {row[0]: row for row in claims.trend_summary(
        "fig6a", aggregates.grid([shot, shot5], [], formatting.point_label), [shot, shot5])}
    assert "Fig. 6a: utility rises with N (trained at each point)" in rows  # zero-shot only
    row = rows["Fig. 6a: utility rises with N (SU-HATD3 (zero-shot from N=5, R=40))"]
    # one seed a point: Welch over the 16 episodes, t = 1100 / (100 sqrt(2/16)) = 31.1
    assert row[2] == "-400 -> +700" and row[5] == "1/1"
    assert row[7] == "reproduced" + constants.ONE_POLICY


def test_warm_from_starts_each_run_from_its_own_fig4a_policy_and_checks_them_all_first(
        monkeypatch, tmp_path):
    runs_mod = load("results_runs")
    fig4a = tmp_path / "docs" / "results" / "fig4a" / "runs"
    fig4a.mkdir(parents=True)
    for name in ("su_hatd3_seed0", "su_hatd3_seed0_per_task"):
        (fig4a / f"{name}.policy.pt").write_bytes(b"weights")
        (fig4a / f"{name}.json").write_text(json.dumps(record("su_hatd3", 0, 1.0)))
    seen = []
    monkeypatch.setattr(runs_mod, "ROOT", tmp_path)
    monkeypatch.setattr(runs_mod.Campaign, "run_one", lambda self, *a, warm: seen.append(
        (a, warm)) or {"score": {"utility_mean": 1.0}})
    runs_mod.main(["fig6a", "--warm-from", "fig4a", "--frames", "96000", "--seeds", "0",
                   "--tag", "_N3", "--work", str(tmp_path / "work"), "--", "env.num_uavs=3"])
    (figure, algo, seed, frames, overrides, name, *_), warm = seen[0]
    assert (figure, algo, seed, frames, overrides, name) == (
        "fig6a", "su_hatd3", 0, 96000, ["env.num_uavs=3"], "su_hatd3_seed0_N3")
    assert warm == {"init_from": "docs/results/fig4a/runs/su_hatd3_seed0.policy.pt",
                    "source_commit": "abcdef0123456789", "source_frames": 800000,
                    "source_updates": 15680}
    runs_mod.main(["fig6a", "--warm-from", "fig4a", "--warm-tag", "_per_task", "--seeds", "0",
                   "--work", str(tmp_path / "work"), "--", "env.delay=per_task"])
    assert seen[1][1]["init_from"].endswith("su_hatd3_seed0_per_task.policy.pt")
    with pytest.raises(SystemExit, match="su_hatd3_seed1.policy.pt"):  # seed 1 has no source
        runs_mod.main(["fig6a", "--warm-from", "fig4a", "--seeds", "0", "1",
                       "--work", str(tmp_path / "work")])
    assert len(seen) == 2, "no run starts before every source is checked"
    with pytest.raises(SystemExit):
        runs_mod.main(["fig6a", "--warm-tag", "_per_task"])  # without --warm-from


def test_a_warm_started_column_names_its_source_and_holds_it_at_the_source_point(tmp_path):
    """Fig. 6a: SU-HATD3 warm-started at N=3 (96k frames) from Fig. 4a's seeds 0 and 1;
    at N=5 the column holds those source runs; its budget and learner name both."""
    results = tmp_path / "results"
    write(results / "fig4a" / "references", REFS.values())
    sources = [record("su_hatd3", s, 700.0 + 100 * s) for s in (0, 1)]
    write(results / "fig4a" / "runs", sources)
    warm = []
    for s, u in ((0, -300.0), (1, -100.0)):
        r = record("su_hatd3", s, u, overrides=["env.num_uavs=3", constants.WARM_START])
        warm.append({**r, "name": f"su_hatd3_seed{s}_N3", "commit": "1234567aaaa",
                     "frames": 96000, "updates": 1472, "wall_minutes": 12.0,
                     "init_from": f"docs/results/fig4a/runs/su_hatd3_seed{s}.policy.pt",
                     "source_commit": "abcdef0123456789", "source_frames": 800000})
    write(results / "fig6a" / "runs", warm)
    blocks = page.build(results)
    g = json.loads((results / "fig6a" / "summary.json").read_text())
    cells = {(e["point"], tuple(r["setting"])): r["utility_per_seed"]
             for e in g["points"] for r in e["runs"]}
    # no column trained from scratch: N=5 holds the warm column's sources, nothing else
    assert cells == {("N=3", (constants.WARM_START,)): [-300.0, -100.0],
                     ("N=5", (constants.WARM_START,)): [700.0, 800.0]}
    row = next(r for r in blocks["fig6a_claims"].splitlines()
               if "SU-HATD3 (warm-started from N=5, R=40)" in r)
    assert "| -200 -> +750 |" in row
    assert ("| structured defaults @ 1234567, warm-started from Fig. 4a's policies (@ abcdef0) "
            "| 96k / 1,472 / 12 after the source's 800k | 2/2 |") in row
    # N=5 against N=3: means +750 and -200, sample variances 5,000 and 20,000, n = 2 each:
    # t = 950 / sqrt(2,500 + 10,000) = 8.50, Welch-Satterthwaite df = 12,500^2 /
    # (2,500^2 + 10,000^2) = 1.47, two-sided p = 0.032 < 0.05, and it rises: reproduced
    t, df = 950.0 / math.sqrt(12_500.0), 12_500.0 ** 2 / (2_500.0 ** 2 + 10_000.0 ** 2)
    assert statistics.welch([700.0, 800.0], [-300.0, -100.0]) == pytest.approx(2 * stats.t.sf(t, df))
    assert row.endswith("| reproduced |")


def test_run_results_warm_starts_every_scale_point_from_fig4a_unless_told_otherwise(tmp_path):
    done, calls = _results_script(tmp_path, "fig6a", AT_SCALES="abc1234", WARM_FRAMES="64000")
    assert done.returncode == 0, done.stderr
    trained = [c for c in calls if "--algos" in c and "--zero-shot" not in c]
    assert ("scripts/results_runs.py --at abc1234 fig6a --warm-from fig4a --frames 64000 "
            "--algos su_hatd3 maddpg --seeds 0 1 --jobs 2 --tag _N3 -- env.num_uavs=3") in trained
    assert ("scripts/results_runs.py --at abc1234 fig6a --warm-from fig4a --frames 64000 "
            "--warm-tag _per_task --algos su_hatd3 --seeds 0 1 --jobs 2 --tag _N10_per_task -- "
            "env.num_uavs=10 env.delay=per_task") in trained
    assert len(trained) == 6  # N = 3, 7, 10; N = 5 is Fig. 4a's point
    done, calls = _results_script(tmp_path / "scratch", "fig6a", SCALES_FROM="scratch",
                                  AT="23fa7f8")
    trained = [c for c in calls if "--algos" in c and "--zero-shot" not in c]
    assert trained and all("--warm-from" not in c and "--at 23fa7f8" in c for c in trained)
    done, _ = _results_script(tmp_path / "bad", "fig6a", SCALES_FROM="fig4b")
    assert done.returncode == 2
    assert "SCALES_FROM must be fig4a or scratch, got 'fig4b'" in done.stderr


def test_run_results_fig4b_sets_one_rate_on_every_optimizer_with_its_own_learner(tmp_path):
    done, calls = _results_script(tmp_path, "fig4b", AT="23fa7f8", AT_4B="abc1234")
    assert done.returncode == 0, done.stderr
    assert len(calls) == 3  # 0.05, 0.005, 0.0005
    for call, lr in zip(calls, ("0.05", "0.005", "0.0005")):
        assert call == (f"scripts/results_runs.py --at abc1234 fig4b --algos su_hatd3 --seeds 0 1 "
                        f"--jobs 2 --tag _lr{lr} -- algo.updater.actor_lr={lr} "
                        f"algo.updater.sensor_actor_lr={lr} algo.updater.critic_lr={lr}")
    _, calls = _results_script(tmp_path / "tree", "fig4b", AT_4B="")
    assert calls and all("--at" not in c for c in calls)  # AT_4B= : the working tree


def test_fig4b_table_and_verdict_by_hand(tmp_path):
    """Three rates, two seeds each, on all three optimizers; the defaults' Fig. 4a row."""
    def rate_run(lr, seed, utility):
        r = record("su_hatd3", seed, utility, fidelity=50.0 + seed, delay=8.0 + seed,
                   overrides=[f"algo.updater.actor_lr={lr}", f"algo.updater.sensor_actor_lr={lr}",
                              f"algo.updater.critic_lr={lr}"])
        return {**r, "figure": "fig4b", "name": f"su_hatd3_seed{seed}_lr{lr}"}
    results = tmp_path / "results"
    write(results / "fig4a" / "references", REFS.values())
    write(results / "fig4a" / "runs", [record("su_hatd3", s, 600.0 + 100 * s) for s in range(2)])
    write(results / "fig4b" / "runs", [rate_run(lr, s, u + 100 * s) for lr, u in
                                       (("0.05", -700.0), ("0.005", 500.0), ("0.0005", 0.0))
                                       for s in range(2)])
    blocks = page.build(results)
    rows = [r.split(" | ") for r in blocks["fig4b"].splitlines()[2:]]
    assert [r[0] for r in rows] == ["| 0.05 / 0.05 / 0.05", "| 0.005 / 0.005 / 0.005",
                                    "| 0.0005 / 0.0005 / 0.0005",
                                    "| 1e-4 / 3e-4 / 1e-3 (the defaults: Fig. 4a's SU-HATD3)"]
    # 0.005: 500, 600: mean 550, sample std 70.71, t_{0.975,1} = 12.706: +- 635
    assert rows[1][2] == "+550 +- 635" and rows[1][3] == "2"
    assert rows[1][4] == f"{(550 + 800) / (1200 + 800):.2f}"  # score 0.68
    assert rows[1][5] == "50.5" and rows[1][6] == "8.50"  # fidelity, delay means
    # equal spreads, 550 against 50: t = 500 / sqrt(5000/2 + 5000/2) = 7.07, df = 2
    assert float(rows[2][7].rstrip(" |")) == pytest.approx(2 * stats.t.sf(500 / math.sqrt(5000), 2),
                                                           abs=5e-4)
    # 550 against -650, the same spreads: t = 1200 / sqrt(5000) = 16.97, df = 2: p = 0.0035
    assert float(rows[0][7].rstrip(" |")) == pytest.approx(
        2 * stats.t.sf(1200 / math.sqrt(5000), 2), abs=5e-4)
    assert rows[3][2] == "+650 +- 635"  # Fig. 4a's defaults, for context
    summary = [r for r in blocks["fig4b_claims"].splitlines() if r.startswith("| Fig. 4b")][0]
    # 0.005 beats 0.0005 at p = 0.019 and 0.05 at p = 0.0035 (both worked out above)
    assert summary.endswith("| vs 0.0005: reproduced; vs 0.05: reproduced |"), summary


def test_fig4b_figure_draws_one_curve_per_rate_beside_the_validation_references(tmp_path):
    results = tmp_path / "results"
    write(results / "fig4a" / "references_validation", REFS.values())
    runs = []
    for lr, shift in (("0.05", -1000.0), ("0.005", 0.0)):
        r = record("su_hatd3", 0, 0.0, curve=[(f, s, u + shift) for f, s, u in CURVE],
                   overrides=[f"algo.updater.actor_lr={lr}", f"algo.updater.critic_lr={lr}"])
        runs.append({**r, "name": f"su_hatd3_seed0_lr{lr}"})
    write(results / "fig4b" / "runs", runs)
    assert [p.name for p in figures.draw_all(results)] == ["fig4b.png"]
    rows = (results / "fig4b" / "fig4b.csv").read_text().splitlines()
    # the 0.05 run's curve is the shared curve 1,000 lower: -1,500 at 160k frames
    assert any(",160000.0,-1500.0," in r and "0.05" in r for r in rows), rows[:4]
    assert any(",160000.0,-500.0," in r and "0.005" in r for r in rows), rows[:4]


def test_fig6c_ranking_at_f2000_is_the_percentage_above_that_points_random(tmp_path):
    """At f=2000 (random -400 there): SU-HATD3 +600 and +800, MADDPG +100 and +300, MATD3
    +500 and +700; HADDPG not run."""
    point = "env.uav_frequency=[2000,2000]"
    results = tmp_path / "results"
    write(results / "fig6c" / "references",
          [reference(p, v, overrides=[point]) | {"name": f"{p}_f2000"}
           for p, v in (("random", -400.0), ("greedy", 500.0), ("optimum", 1000.0))])
    write(results / "fig6c" / "runs",
          [_warm(a, s, u + 200 * s, point, "_f2000")
           for a, u in (("su_hatd3", 600.0), ("maddpg", 100.0), ("matd3", 500.0)) for s in (0, 1)])
    row = next(r for r in page.build(results)["fig6c_claims"].splitlines() if "at f=2000" in r)
    cells = row.split(" | ")
    assert cells[1] == "+150%, +33%, +8%"
    # above random: SU-HATD3 1,100, MADDPG 600, MATD3 1,000: +83.3% and +10.0%
    assert cells[2].startswith("MADDPG: +83.3% [") and "MATD3: +10.0% [" in cells[2]
    # 700 against 200 with equal spreads (sample variance 20,000 each): t = 500 / sqrt(20,000)
    # = 3.54, df = 2, p = 0.072; 700 against 600: t = 0.71, p = 0.55
    assert statistics.welch([600.0, 800.0], [100.0, 300.0]) == pytest.approx(
        2 * stats.t.sf(500 / math.sqrt(20_000), 2))
    assert cells[-1] == ("vs MADDPG: not significant at n=2/2; vs MATD3: not significant at "
                         "n=2/2; vs HADDPG: not yet run |")
    assert cells[5] == "2/2/2"


def test_fig6a_outperforms_row_tests_each_point_against_the_warm_baseline(tmp_path):
    """Fig. 6a at N=3 and N=7 (warm-started SU-HATD3 and MATD3, 2 seeds each); N=5 holds
    their Fig. 4a source runs."""
    results = tmp_path / "results"
    write(results / "fig4a" / "references", REFS.values())
    write(results / "fig4a" / "runs", [record(a, s, u + 10 * s) for a, u in
                                       (("su_hatd3", 700.0), ("matd3", 400.0)) for s in (0, 1)])
    runs = [_warm(a, s, u + 10 * s, f"env.num_uavs={n}", f"_N{n}")
            for n, su, ma in ((3, -300.0, -600.0), (7, 1000.0, 1100.0))
            for a, u in (("su_hatd3", su), ("matd3", ma)) for s in (0, 1)]
    write(results / "fig6a" / "runs", runs)
    row = next(r for r in page.build(results)["fig6a_claims"].splitlines()
               if "outperforms the baselines at every N" in r)
    cells = row.split(" | ")
    assert cells[0] == ("| Fig. 6a: SU-HATD3 outperforms the baselines at every N (against MATD3, "
                        "both warm-started from N=5, R=40)")
    assert cells[2] == "N=3: -295 against -595; N=5: +705 against +405; N=7: +1,005 against +1,105"
    # each pair: the same spread (sample variance 50), 2 seeds: t = d / sqrt(50), df = 2;
    # d = 300: p = 0.0006 (reproduced); d = -100: p = 0.005, against the claim (refuted)
    assert statistics.welch([1000.0, 1010.0], [1100.0, 1110.0]) == pytest.approx(
        2 * stats.t.sf(100 / math.sqrt(50), 2))
    assert 2 * stats.t.sf(300 / math.sqrt(50), 2) < 0.05 and 2 * stats.t.sf(100 / math.sqrt(50), 2) < 0.05
    assert cells[-1] == "N=3: reproduced; N=5: reproduced; N=7: refuted |"
    assert cells[5] == "2/2, 2/2, 2/2"


def test_run_results_scale_baselines_warm_starts_haddpg_and_maddpg_where_the_paper_ranks_all(
        tmp_path):
    done, calls = _results_script(tmp_path, "scale_baselines", AT_SCALES="abc1234")
    assert done.returncode == 0, done.stderr
    head = "scripts/results_runs.py --at abc1234"
    warm = "--warm-from fig4a --frames 96000 --algos haddpg maddpg --seeds 0 1 --jobs 2"
    assert calls == ([f"{head} fig6a {warm} --tag _N{n} -- env.num_uavs={n}" for n in (3, 7, 10)]
                     + [f"{head} fig6b {warm} --tag _R{r} -- env.num_sensors={r}" for r in (20, 60, 80)]
                     + [f"{head} fig6c {warm} --tag _f2000 -- env.uav_frequency=[2000,2000]"])


def test_scale_figures_plot_the_scored_utility_and_the_tables_source_runs(tmp_path):
    """Fig. 6a's figure: a warm-started run's point is its score on the scoring episodes,
    not the last point of its (validation) curve; at N=5 the column holds the Fig. 4a
    source runs of its seeds only, as the table does."""
    results = tmp_path / "results"
    write(results / "fig4a" / "references", REFS.values())
    # Fig. 4a: seeds 0-2; the warm starts come from seeds 0 and 1 only
    write(results / "fig4a" / "runs", [record("su_hatd3", s, 600.0 + 100 * s, curve=CURVE)
                                       for s in range(3)])
    warm = [{**_warm("su_hatd3", s, u, "env.num_uavs=3", "_N3"), "curve": [
        {"iteration": 30, "frames": 96000, "utility": -5000.0}]}
        for s, u in ((0, -300.0), (1, -100.0))]
    write(results / "fig6a" / "runs", warm)
    write(results / "fig6a" / "references", [reference(p, v, overrides=["env.num_uavs=3"])
                                             | {"name": f"{p}_N3"} for p, v in
                                             (("random", -2000.0), ("greedy", -400.0),
                                              ("optimum", 0.0))])
    figures.draw_all(results)
    rows = (results / "fig6a" / "fig6a_makespan.csv").read_text().splitlines()
    trained = [r.split(",") for r in rows if r.startswith("train,su_hatd3,")]
    # N=3: the scores -300 and -100 (mean -200), not the curves' -5000; N=5: seeds 0, 1
    # of Fig. 4a (600 and 700: mean 650), not all three (700)
    assert [(r[3], float(r[4]), r[6]) for r in trained] == [("3", -200.0, "2"), ("5", 650.0, "2")]
