"""The ablation benchmark's table: means, 95% bands and scores worked out by hand."""
from __future__ import annotations

import json

import pytest

from tests.loading import ROOT, load_script

ablation = load_script(ROOT / "benchmarks" / "ablation.py", "learning")


def test_table_gives_mean_band_and_score_of_the_finished_runs(tmp_path):
    (tmp_path / "references.json").write_text(
        json.dumps({"random": -800.0, "greedy": 400.0, "optimum": 1200.0}))
    for seed, utility in enumerate([100.0, 200.0, 300.0]):
        run = tmp_path / "pooled_critic"
        run.mkdir(exist_ok=True)
        (run / f"seed{seed}.json").write_text(json.dumps(
            {"seed": seed, "utility": utility, "wall_minutes": 5.0 + seed}))
    text = ablation.table(tmp_path, 5.0, 16)
    row = next(line for line in text.splitlines() if line.startswith("| pooled_critic"))
    # mean 200; sample std 100; t_{0.975, 2} = 4.3027, so 4.3027 * 100 / sqrt(3) = 248.4;
    # score (200 + 800) / (1200 + 800) = 0.5; mean wall (5 + 6 + 7) / 3 = 6
    assert "| 3 | +200 +- 248 | +100, +200, +300 | 0.500 |  | 6.0 |" in row  # no updates
    assert not any(line.startswith("| defaults") for line in text.splitlines())  # no runs
    assert "| greedy | reference |  | +400.0 |  | 0.600 |  |  |" in text  # empty cells: "|  |"
    assert (tmp_path / "ablation.md").read_text() == text + "\n"


def test_unknown_variant_is_refused_by_name(capsys):
    with pytest.raises(SystemExit):
        ablation.main(["run", "--variants", "pooled", "--minutes", "1"])
    assert "unknown variant(s) ['pooled']" in capsys.readouterr().err


def test_commands_list_one_run_per_variant_and_seed(capsys, tmp_path):
    ablation.main(["commands", "--variants", "gumbel", "defaults", "--seeds", "0", "1",
                   "--minutes", "5", "--out", str(tmp_path)])
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4 and all(" run --set ablation --variants " in line for line in lines)
    assert "--variants defaults --seeds 1 --minutes 5" in lines[-1]


def test_levers_table_gives_updates_and_each_seeds_distance_from_its_best_validation(tmp_path):
    (tmp_path / "references.json").write_text(
        json.dumps({"random": -800.0, "greedy": 400.0, "optimum": 1200.0}))
    run = tmp_path / "batch_128"
    run.mkdir()
    for seed, (utility, best) in enumerate([(400.0, 500.0), (600.0, 520.0)]):
        (run / f"seed{seed}.json").write_text(json.dumps(
            {"seed": seed, "utility": utility, "wall_minutes": 14.0, "updates": 2000 + seed * 100,
             "best_validation_utility": best}))
    validation = {"random": -700.0, "greedy": 380.0, "optimum": 1300.0}
    text = ablation.table(tmp_path, 13.5, 16, "levers", validation)
    row = next(line for line in text.splitlines() if line.startswith("| batch_128"))
    # scores on the scoring references: (400 + 800) / 2000 = 0.600, (600 + 800) / 2000 =
    # 0.700; best validation: (500 + 700) / 2000 = 0.600, (520 + 700) / 2000 = 0.610;
    # mean 500: score 0.650; mean updates 2,050; t_{0.975, 1} = 12.706, std 141.42:
    # 12.706 * 141.42 / sqrt(2) = 1,271
    assert "| 2 | +500 +- 1271 | +400, +600 | 0.650 | 2,050 | 14.0 | +0.000, +0.090 |" in row
    assert "| greedy | reference |  | +400.0 |  | 0.600 |  |  |  |" in text
    assert (tmp_path / "levers.md").read_text() == text + "\n"


def test_an_ablation_variant_is_not_a_lever(capsys):
    with pytest.raises(SystemExit):
        ablation.main(["run", "--set", "levers", "--variants", "gumbel"])
    assert "unknown variant(s) ['gumbel'] of --set levers" in capsys.readouterr().err


@pytest.mark.parametrize("variant_set", sorted(ablation.SETS))
def test_every_variant_composes_into_a_valid_run_config(variant_set):
    import yaml
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from itdt_rl.training.config import RunConfig

    variants = ablation.SETS[variant_set][0]
    with initialize_config_dir(str(ROOT / "itdt_rl" / "conf"), version_base="1.3"):
        for name, (_, overrides) in variants.items():
            overrides = [o.replace(ablation.HORIZON, "2000") for o in overrides]
            cfg = compose("config", overrides=["algo=su_hatd3", *overrides])
            run = RunConfig.from_mapping(OmegaConf.to_container(cfg, resolve=True))
            for override in overrides:  # each override reached its section
                key, value = override.lstrip("+").split("=", 1)
                if key != "preset":
                    assert OmegaConf.select(cfg, key) == yaml.safe_load(value), (name, override)
            assert run.train.max_minutes is not None, name


def test_the_decay_horizon_is_the_defaults_mean_updates_or_refused_before_any_run(tmp_path):
    with pytest.raises(SystemExit, match="run --variants defaults first"):
        ablation.main(["run", "--set", "levers", "--variants", "lr_cosine", "--out",
                       str(tmp_path)])
    assert not (tmp_path / "lr_cosine").exists(), "nothing ran"
    (tmp_path / "defaults").mkdir()
    for seed, updates in enumerate([2000, 2100, 2300]):
        (tmp_path / "defaults" / f"seed{seed}.json").write_text(json.dumps({"updates": updates}))
    assert ablation.decay_horizon(tmp_path, None) == 2133  # (2000 + 2100 + 2300) / 3
    assert ablation.decay_horizon(tmp_path, 5000) == 5000
    with pytest.raises(SystemExit, match="--lr-decay-updates must be a positive integer, got 0"):
        ablation.decay_horizon(tmp_path, 0)


def test_commands_fill_the_horizon_into_the_decay_runs(capsys, tmp_path):
    ablation.main(["commands", "--set", "levers", "--variants", "lr_cosine", "--seeds", "0",
                   "--lr-decay-updates", "2400", "--out", str(tmp_path)])
    (line,) = capsys.readouterr().out.splitlines()
    assert "--set levers --variants lr_cosine --seeds 0 --minutes 13.5" in line
    assert line.endswith("--lr-decay-updates 2400")


def test_a_finished_run_is_not_run_again(tmp_path, monkeypatch):
    (tmp_path / "defaults").mkdir()
    done = {"seed": 0, "utility": 500.0, "variant": "defaults"}
    (tmp_path / "defaults" / "seed0.json").write_text(json.dumps(done))
    monkeypatch.setattr(ablation, "train_and_score", lambda *a: pytest.fail("ran again"))
    assert ablation.run_one("defaults", 0, 13.5, tmp_path, 16, ablation.LEVERS) == done
