"""The on-policy section's tables and figures against numbers worked out by hand."""
from __future__ import annotations

import csv
import inspect
import math

import pytest
from scipy import stats

from itdt_rl.reporting import constants, figures, on_policy, on_policy_diagnostics, page
from itdt_rl.training.config import TrainConfig
from itdt_rl.updaters.on_policy import OnPolicyUpdater

from .records import REFS, reference, write

SETTING = ["train.num_envs=2048", "algo.updater.minibatches=8", "train.max_minutes=27"]
# validation utility at 2, 4.5 and 6.67 training minutes: greedy's validation level
# (+381.4) is first reached at 270 s, 4.5 minutes
CURVE = [(120.0, 300.0), (270.0, 390.0), (400.0, 500.0)]
GREEDY_VALIDATION = 381.4


def run(algo, seed, utility, *, overrides=SETTING, curve=CURVE, frames=2_592_000,
        minutes=27.0, iterations=20):
    return {"figure": "on_policy", "name": f"{algo}_seed{seed}", "algo": algo, "seed": seed,
            "overrides": list(overrides), "commit": "abcdef0123456789",
            "budget_frames": 100_000_000, "iterations": iterations, "frames": frames,
            "updates": iterations, "wall_minutes": minutes,
            "score": {"utility_mean": utility},
            "curve": [{"iteration": 10 * (i + 1), "frames": 1000 * (i + 1), "train_seconds": s,
                       "utility": u} for i, (s, u) in enumerate(curve)]}


def _results(tmp_path, campaign=(), sweep=()):
    results = tmp_path / "results"
    write(results / "fig4a" / "references", REFS.values())
    write(results / "fig4a" / "references_validation",
          [reference("greedy", GREEDY_VALIDATION)])
    write(results / "on_policy" / "runs", campaign)
    write(results / "on_policy_batch" / "runs", sweep)
    return results


def test_the_defaults_filled_in_are_the_librarys():
    defaults = inspect.signature(OnPolicyUpdater.__init__).parameters
    assert constants.ON_POLICY_DEFAULTS == {
        "train.num_envs": TrainConfig.num_envs,
        **{f"algo.updater.{k}": defaults[k].default for k in ("steps", "epochs", "minibatches")}}


def test_a_setting_is_read_from_the_overrides_with_the_defaults_filled_in():
    record = {"algo": "happo", "overrides": [*SETTING, "train.eval_every=5",
                                             "algo.updater.target_kl=0.02",
                                             "model.sensor_actor=per_uav"]}
    assert on_policy.batch_setting(record) == {
        "B": 2048, "T": 50, "E": 5, "K": 8, "target_kl": 0.02,
        "other": ["model.sensor_actor=per_uav"]}
    assert on_policy.setting_label(record) == \
        "B=2048, T=50, E=5, K=8, target_kl=0.02, model.sensor_actor=per_uav"
    assert on_policy.setting_label({"algo": "su_hatd3", "overrides": ["train.max_minutes=27"]}) \
        == "defaults"
    with pytest.raises(ValueError, match="'bad'.*train.num_envs=0"):
        on_policy.batch_setting({"name": "bad", "overrides": ["train.num_envs=0"]})


def test_the_sweep_counts_samples_frames_per_second_and_actor_steps():
    sweep = [run("mappo", 0, 600.0, overrides=SETTING),
             run("mappo", 0, 200.0, overrides=["train.max_minutes=27"], frames=324_000,
                 iterations=100)]
    s = on_policy.sweep_summary(sweep, REFS)
    default, big = s["runs"]  # by B: 64 first
    # B x T / K = 2048 x 50 / 8; 2,592,000 frames in 27 minutes; 20 iterations x 5 x 8
    assert (big["batch"], big["samples_per_minibatch"]) == (102_400, 12_800)
    assert big["frames_per_second"] == pytest.approx(1600.0)
    assert big["actor_steps"] == 800 and big["best_validation"] == 500.0
    assert big["score"] == pytest.approx(0.7)  # (600 + 800) / 2000
    # the defaults: 64 x 50 / 2 = 1600 samples a minibatch, 324,000 / 1620 s = 200/s
    assert (default["B"], default["samples_per_minibatch"]) == (64, 1600)
    assert default["frames_per_second"] == pytest.approx(200.0)
    assert default["actor_steps"] == 100 * 5 * 2
    line = on_policy.sweep_table(s).splitlines()[3]
    assert line == ("| MAPPO | 0 | 2048 | 50 | 102,400 | 5 | 8 | 12,800 |  | 27.0 | 2,592k "
                    "| 1,600 | 20 | 800 | +600 | 0.700 | +500 |")


def _campaign():
    mappo = [run("mappo", s, u) for s, u in ((0, 500.0), (1, 600.0), (2, 700.0))]
    happo = [run("happo", s, u) for s, u in ((0, 700.0), (1, 800.0), (2, 900.0))]
    # IPPO's validation curve stays below greedy's validation level; its score below greedy's
    ippo = [run("ippo", 0, 380.0, curve=[(120.0, 300.0), (400.0, 381.0)])]
    su = [run("su_hatd3", s, u, overrides=["train.max_minutes=27"], frames=810_000)
          for s, u in ((0, 600.0), (1, 620.0))]
    return mappo + happo + ippo + su


def test_the_campaign_reads_minutes_to_greedy_and_above_greedy_per_seed():
    c = on_policy.campaign_summary(_campaign(), REFS, GREEDY_VALIDATION)
    assert list(c["learners"]) == ["mappo", "happo", "ippo", "su_hatd3"]
    mappo, ippo = c["learners"]["mappo"], c["learners"]["ippo"]
    assert mappo["minutes_to_greedy"] == [4.5, 4.5, 4.5]  # 270 s
    assert ippo["minutes_to_greedy"] == [None]
    assert mappo["above_greedy"] == [True] * 3 and ippo["above_greedy"] == [False]  # +380 < +400
    assert c["learners"]["su_hatd3"]["frames_per_second"] == pytest.approx([500.0, 500.0])
    lines = on_policy.campaign_table(c).splitlines()
    # 95% CI of (500, 600, 700): t_{0.975,2} x 100 / sqrt(3) = 248.4
    assert lines[2] == ("| MAPPO | B=2048, T=50, E=5, K=8 | 3 | +600 +- 248 | +500, +600, +700 "
                        "| 0.650 0.700 0.750 | 0.650 | 2,592k | 1,600 | 27.0 | 4.5, 4.5, 4.5 "
                        "| yes |")
    assert lines[4].endswith("| not reached | no |") and lines[4].startswith("| IPPO |")


def test_happo_against_mappo_is_welchs_test_and_the_lead_above_random():
    c = on_policy.campaign_summary(_campaign(), REFS, GREEDY_VALIDATION)
    claims = {(x["a"], x["b"]): x for x in c["comparisons"]}
    assert list(claims) == [("happo", "mappo"), ("mappo", "su_hatd3"), ("happo", "su_hatd3"),
                            ("ippo", "su_hatd3")]
    seq = claims[("happo", "mappo")]
    assert seq["difference"] == pytest.approx(200.0)
    # above random (-800): 1600 against 1400
    assert seq["percent_above_random"] == pytest.approx(100.0 * 200.0 / 1400.0)
    # unequal variances and counts, where Welch and Student differ: HAPPO (700, 800, 900),
    # var 100^2, n=3, against SU-HATD3 (600, 620), var 200, n=2
    welch = claims[("happo", "su_hatd3")]
    a, b = 100.0 ** 2 / 3, 200.0 / 2
    t, df = 190.0 / math.sqrt(a + b), (a + b) ** 2 / (a ** 2 / 2 + b ** 2 / 1)
    assert welch["welch_p"] == pytest.approx(2 * stats.t.sf(t, df))
    pooled = math.sqrt((2 * 100.0 ** 2 + 1 * 200.0) / 3 * (1 / 3 + 1 / 2))
    assert welch["welch_p"] != pytest.approx(2 * stats.t.sf(190.0 / pooled, 3), rel=1e-3)
    assert claims[("ippo", "su_hatd3")]["verdict"] == "n too small (n=1/2)"
    rows = on_policy.verdict_table(c).splitlines()
    assert rows[2].startswith("| HAPPO against MAPPO | the sequential update helps on-policy too "
                              "| +200 | +14.3% [")
    assert rows[2].endswith(f"| {2 * stats.t.sf(200.0 / math.sqrt(2 * 100.0 ** 2 / 3), 4):.3f} "
                            "| not significant at n=3/3 |")


def test_bad_records_are_named_before_any_table():
    with pytest.raises(ValueError, match="record 'td3_seed0': algo 'td3' is not one of"):
        on_policy.campaign_summary([*_campaign(), run("td3", 0, 1.0)], REFS, GREEDY_VALIDATION)
    lacking = {k: v for k, v in run("mappo", 5, 1.0).items() if k != "curve"}
    with pytest.raises(ValueError, match="record 'mappo_seed5': no 'curve'"):
        on_policy.campaign_summary([*_campaign(), lacking], REFS, GREEDY_VALIDATION)
    old = run("mappo", 6, 1.0)
    old["curve"][1] = {"frames": 2000, "utility": 390.0}
    with pytest.raises(ValueError, match="record 'mappo_seed6': its curve must be .* train_seconds"):
        on_policy.campaign_summary([old], REFS, GREEDY_VALIDATION)
    with pytest.raises(ValueError, match="record 'su_hatd3_seed0': algo 'su_hatd3'"):
        on_policy.sweep_summary([run("su_hatd3", 0, 1.0)], REFS)
    mixed = [run("mappo", 0, 1.0), run("mappo", 1, 1.0, overrides=["train.num_envs=64"])]
    with pytest.raises(ValueError, match="mappo's records .* several settings"):
        on_policy.campaign_summary(mixed, REFS, GREEDY_VALIDATION)


def test_without_records_the_tables_say_so(tmp_path):
    blocks = page.build(_results(tmp_path))
    assert blocks["on_policy"] == "*No records yet* (`docs/results/on_policy/runs/`)."
    assert blocks["on_policy_verdicts"] == "*No records yet* (`docs/results/on_policy/runs/`)."
    assert blocks["on_policy_batch"] == \
        "*No records yet* (`docs/results/on_policy_batch/runs/`)."
    assert blocks["on_policy_figure"] == ""


def test_page_and_figures_read_the_records(tmp_path):
    # two MAPPO seeds at minutes 1 and 3: (0, 200) and (100, 300); their mean on the grid
    # of minutes 1 to 3 runs from 50 to 250
    curves = ([(60.0, 0.0), (180.0, 200.0)], [(60.0, 100.0), (180.0, 300.0)])
    campaign = [run("mappo", s, 500.0 + s, curve=c) for s, c in enumerate(curves)]
    results = _results(tmp_path, campaign, [run("mappo", 0, 600.0)])
    blocks = page.build(results)
    assert blocks["on_policy"].splitlines()[2].startswith("| MAPPO | B=2048, T=50, E=5, K=8 | 2 |")
    assert blocks["on_policy_verdicts"].startswith("*No claim has records of both")
    assert blocks["on_policy_batch"].splitlines()[2].startswith("| MAPPO | 0 | 2048 |")
    assert (results / "on_policy" / "summary.csv").read_text().splitlines()[1] == \
        "mappo,\"B=2048, T=50, E=5, K=8\",0,500.0,0.65,2592000,1600.0,27.0,"
    written = figures.draw_all(results)
    assert {results / "on_policy" / "on_policy.png",
            results / "on_policy_batch" / "on_policy_batch.png"} <= set(written)
    rows = list(csv.reader((results / "on_policy" / "on_policy.csv").read_text().splitlines()))
    means = [r for r in rows if r[0] == "mean"]
    assert float(means[0][3]) == pytest.approx(1.0) and float(means[0][4]) == pytest.approx(50.0)
    assert float(means[-1][3]) == pytest.approx(3.0) and float(means[-1][4]) == pytest.approx(250.0)
    assert ["reference", "greedy", "", "", str(GREEDY_VALIDATION)] in rows
    assert page.build(results)["on_policy_figure"] == \
        "![on_policy](results/on_policy/on_policy.png)"


def test_the_diagnostics_are_each_learners_mean_beside_the_references():
    keys = ("fidelity", "delay", "penalty", "load_max", "nearest_share", "step_fraction")
    seeds = [run("mappo", s, 100.0) for s in (0, 1)]
    for record, values in zip(seeds, [(56.0, 11.0, 60.0, 12.0, 0.25, 0.50),
                                      (58.0, 10.0, 70.0, 14.0, 0.35, 0.56)]):
        record["score"].update({f"{k}_mean": v for k, v in zip(keys, values)})
    refs = {"random": reference("random", -800.0), "optimum": reference("optimum", 1200.0),
            "greedy": reference("greedy", 400.0)}
    c = on_policy.campaign_summary(seeds, refs, GREEDY_VALIDATION)
    assert c["learners"]["mappo"]["diagnostics"] == pytest.approx(
        {"fidelity": 57.0, "delay": 10.5, "penalty": 65.0, "load_max": 13.0,
         "nearest_share": 0.30, "step_fraction": 0.53})
    lines = on_policy_diagnostics.diagnostics_table(c).splitlines()
    assert lines[2] == "| MAPPO | 2 | 57.00 | 10.50 | 65.0 | 13.0 | 0.300 | 0.530 |"
    # the test references hold a fidelity (55) and a delay (9) only
    assert lines[3] == "| greedy (reference) |  | 55.00 | 9.00 |  |  |  |  |"


def test_each_campaign_has_its_own_tables_and_figure(tmp_path):
    # the first campaign (one MAPPO seed, its utility 100) beside the current one (200):
    # each folder's table holds its own record, and neither takes the other's setting
    results = _results(tmp_path, [run("mappo", 0, 200.0)])
    first = run("mappo", 0, 100.0, overrides=["algo.updater.target_kl=0.02", "train.max_minutes=27"])
    write(results / "on_policy_kl_stop" / "runs", [first])
    blocks = page.build(results)
    assert "| +200 (n=1) |" in blocks["on_policy"]
    assert "| +100 (n=1) |" in blocks["on_policy_kl_stop"]
    assert "target_kl=0.02" in blocks["on_policy_kl_stop"]
    assert "target_kl" not in blocks["on_policy"]
    written = figures.draw_all(results)
    assert results / "on_policy_kl_stop" / "on_policy_kl_stop.png" in written
    assert page.build(results)["on_policy_kl_stop_figure"] == \
        "![on_policy_kl_stop](results/on_policy_kl_stop/on_policy_kl_stop.png)"
