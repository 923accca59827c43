"""The ablation benchmark's table: means, 95% bands and scores worked out by hand."""
from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def load(name: str):
    sys.path.insert(0, str(BENCHMARKS))
    try:
        spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    finally:
        sys.path.remove(str(BENCHMARKS))


ablation = load("ablation")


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
    assert "| 3 | +200 +- 248 | +100, +200, +300 | 0.500 | 6.0 |" in row
    assert not any(line.startswith("| defaults") for line in text.splitlines())  # no runs
    assert "| greedy | reference |  | +400.0 |  | 0.600 |  |" in text  # empty cells: "|  |"
    assert (tmp_path / "ablation.md").read_text() == text + "\n"


def test_unknown_variant_is_refused_by_name(capsys):
    with pytest.raises(SystemExit):
        ablation.main(["run", "--variants", "pooled", "--minutes", "1"])
    assert "unknown variant(s) ['pooled']" in capsys.readouterr().err


def test_commands_list_one_run_per_variant_and_seed(capsys, tmp_path):
    ablation.main(["commands", "--variants", "gumbel", "defaults", "--seeds", "0", "1",
                   "--minutes", "5", "--out", str(tmp_path)])
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4 and all(" run --variants " in line for line in lines)
    assert "--variants defaults --seeds 1 --minutes 5" in lines[-1]
