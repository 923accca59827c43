"""A campaign's jobs and records (itdt_rl.reporting.campaign, record_fields, learner),
against numbers worked out by hand and the format of the records already on the page."""
from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from itdt_rl.reporting import record_fields
from itdt_rl.reporting.campaign import Campaign
from itdt_rl.reporting.constants import WARM_START, ZERO_SHOT
from itdt_rl.reporting.learner import Learner, checkout

from .records import load, record

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"

# a run of 3 iterations: 3,200 frames each, at 1,600, 800 and 3,200 frames per second, so
# 2 s, then 4 s, then 1 s: 2, 6 and 7 s of training at iterations 1, 2 and 3
FRAMES = {0: 0.0, 1: 3200.0, 2: 6400.0, 3: 9600.0}
FPS = {1: 1600.0, 2: 800.0, 3: 3200.0}


def _keys(path: Path) -> list[str]:
    return list(json.loads(path.read_text()))


def test_train_seconds_add_each_iterations_frames_over_its_rate():
    assert record_fields.train_seconds(FRAMES, FPS) == pytest.approx({1: 2.0, 2: 6.0, 3: 7.0})
    # an iteration logged without the one before it counts its frames from 0
    assert record_fields.train_seconds({2: 300.0}, {2: 100.0}) == pytest.approx({2: 3.0})


def test_the_curve_holds_frames_seconds_and_utility_at_each_evaluation():
    assert record_fields.curve([(0, -500.0), (2, 100.0), (3, 250.0)], FRAMES, FPS) == [
        {"iteration": 0, "frames": 0, "train_seconds": 0.0, "utility": -500.0},
        {"iteration": 2, "frames": 6400, "train_seconds": 6.0, "utility": 100.0},
        {"iteration": 3, "frames": 9600, "train_seconds": 7.0, "utility": 250.0}]


def test_records_have_the_fields_in_the_order_of_those_on_the_page():
    scored = {"episodes": 16, "seed": 12345, "env": {"num_uavs": 3}, "wall_time_s": 41.96,
              "utility_mean": 1.0, "utility_ci95": 0.5, "fidelity_std": 2.0, "solver": None,
              "transfer": {"num_uavs": [5, 3]}}
    trained = {"iterations": 3, "frames": 9600, "updates": 48}
    run = {"figure": "fig4c", "name": "n", "algo": "matd3", "seed": 0,
           "overrides": ["env.num_uavs=3"], "commit": "c", "budget_frames": 9600,
           "trained": trained, "wall_seconds": 600.0, "scored": scored, "run_curve": []}
    plain = record_fields.run_record(warm=None, **run)
    assert list(plain) == _keys(RESULTS / "fig4a" / "runs" / "haddpg_seed0.json")
    assert plain["wall_minutes"] == 10.0 and plain["overrides"] == ["env.num_uavs=3"]
    assert plain["score"] == {"utility_mean": 1.0, "utility_ci95": 0.5, "fidelity_std": 2.0}
    source = {"init_from": "docs/results/fig4a/runs/matd3_seed0.policy.pt",
              "source_commit": "s", "source_frames": 800000, "source_updates": 15680}
    warm = record_fields.run_record(warm=source, **run)
    assert list(warm) == _keys(RESULTS / "fig4c" / "runs" / "matd3_seed0_N10_R20.json")
    assert warm["overrides"] == ["env.num_uavs=3", WARM_START] and warm["source_frames"] == 800000
    ref = record_fields.reference_record(figure="fig4a", name="greedy", policy="greedy",
                                         overrides=[], commit="c",
                                         scored={**scored, "transfer": None})
    assert list(ref) == _keys(RESULTS / "fig4a" / "references" / "greedy.json")
    assert ref["wall_seconds"] == 42.0
    shot = record_fields.reference_record(
        figure="fig4c", name="n", policy="p", overrides=["env.num_uavs=3"], commit="scorer",
        scored=scored, extra={"algo": "su_hatd3", "seed": 0,
                              "overrides": ["env.num_uavs=3", ZERO_SHOT], "source": "p",
                              "scored_with": "scorer", "commit": "learner", "frames": 8,
                              "updates": 1, "wall_minutes": 1.0})
    assert list(shot) == _keys(RESULTS / "fig4c" / "zero_shot" / "maddpg_seed0_N10_R20.json")
    assert shot["commit"] == "learner" and shot["transfer"] == {"num_uavs": [5, 3]}


def test_records_of_another_learner_are_refused_naming_both_commits():
    record_fields.check_one_learner("runs", {"abc"}, "abc")
    with pytest.raises(SystemExit, match=r"\['abc', 'def'\], this code is 123"):
        record_fields.check_one_learner("runs", {"def", "abc"}, "123")


@dataclass(frozen=True)
class _StandIn(Learner):
    """A learner that writes what the library's train, evaluate and export would."""

    calls: list = field(default_factory=list)

    def run(self, args, log):
        self.calls.append(args)
        module = args[1]
        if module == "itdt_rl.export":
            Path(args[3]).write_bytes(b"policy")
            return
        run_dir = Path(next(a for a in args if a.startswith("hydra.run.dir="))
                       .split("=", 1)[1])
        if module == "itdt_rl.train":
            scalars = run_dir / "csv" / "scalars"
            scalars.mkdir(parents=True)
            for name, rows in (("frames", FRAMES), ("frames_per_s", FPS),
                               ("eval_utility", {0: -500.0, 3: 250.0})):
                (scalars / f"{name}.csv").write_text(
                    "".join(f"{s},{v}\n" for s, v in rows.items()))
            (run_dir / "summary.json").write_text(
                json.dumps({"iterations": 3, "frames": 9600, "updates": 48}))
            (run_dir / "checkpoints").mkdir()
            (run_dir / "checkpoints" / "last.pt").write_bytes(b"replay")
            (run_dir / "config.yaml").write_text(
                "env: {num_uavs: 3}\nalgo:\n  name: su_hatd3\n  updater: {actor_lr: 0.001}\n")
        else:
            run_dir.mkdir(parents=True)
            (run_dir / "summary.json").write_text(json.dumps(
                {"utility_mean": 250.0, "utility_std": 5.0, "episodes": 16}))

    def commit(self):
        return "c0ffee"


def test_run_one_trains_scores_exports_and_writes_its_record_once(tmp_path):
    learner = _StandIn(tmp_path / "code")
    campaign = Campaign(tmp_path, learner)
    out = tmp_path / "runs"
    out.mkdir()
    source = {"init_from": "docs/results/fig4a/runs/su_hatd3_seed0.policy.pt",
              "source_commit": "s", "source_frames": 800000, "source_updates": 15680}
    rec = campaign.run_one("fig6a", "su_hatd3", 0, 9600, ["env.num_uavs=3", "algo.x=1"],
                           "su_hatd3_seed0_N3", tmp_path / "work", out, warm=source)
    train, evaluate, export = learner.calls
    assert train[:2] == ["-m", "itdt_rl.train"] and "train.total_frames=9600" in train
    init_from = tmp_path / "docs/results/fig4a/runs/su_hatd3_seed0.policy.pt"
    assert train[-3:] == ["env.num_uavs=3", "algo.x=1", f"train.init_from={init_from}"]
    run_dir = tmp_path / "work" / "su_hatd3_seed0_N3"
    assert evaluate == ["-m", "itdt_rl.evaluate", f"policy={run_dir}", "episodes=16",
                        "seed=12345", "plot_trajectories=false",
                        f"hydra.run.dir={run_dir}/score", "env.num_uavs=3"]  # env.* only
    assert export[-1] == str(out / "su_hatd3_seed0_N3.policy.pt")
    assert json.loads((out / "su_hatd3_seed0_N3.json").read_text()) == rec
    assert rec["commit"] == "c0ffee" and rec["frames"] == 9600 and rec["updates"] == 48
    assert rec["overrides"] == ["env.num_uavs=3", "algo.x=1", WARM_START]
    assert rec["score"] == {"utility_mean": 250.0, "utility_std": 5.0}
    assert [(p["iteration"], p["train_seconds"]) for p in rec["curve"]] == [(0, 0.0), (3, 7.0)]
    assert not (run_dir / "checkpoints" / "last.pt").exists()  # the replay is deleted
    # the resolved algo section of the run's config.yaml, last
    assert list(rec)[-1] == "algo_config"
    assert rec["algo_config"] == {"name": "su_hatd3", "updater": {"actor_lr": 0.001}}
    assert campaign.run_one("fig6a", "su_hatd3", 0, 9600, [], "su_hatd3_seed0_N3",
                            tmp_path / "work", out) == rec and len(learner.calls) == 3


def test_a_missing_fig4a_source_is_named(tmp_path):
    campaign = Campaign(tmp_path, Learner(tmp_path))
    with pytest.raises(SystemExit, match="su_hatd3_seed4_x.policy.pt"):
        campaign.warm_source("su_hatd3", 4, "_x")


def test_checkout_makes_one_worktree_named_by_the_commits_12_hex(tmp_path):
    repo = tmp_path / "repo"
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    (repo / "a.txt").write_text("a\n")
    subprocess.run([*git, "add", "a.txt"], cwd=repo, check=True)
    subprocess.run([*git, "commit", "-qm", "a"], cwd=repo, check=True)
    full = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True,
                          text=True, check=True).stdout.strip()
    path = checkout(full[:7], tmp_path / "work", repo)
    assert path == tmp_path / "work" / f"code-{full[:12]}" and (path / "a.txt").is_file()
    assert checkout(full, tmp_path / "work", repo) == path  # made once
    assert Learner(path).commit() == full
    with pytest.raises(SystemExit, match="'nope'"):
        checkout("nope", tmp_path / "work", repo)


@pytest.mark.parametrize("argv, named", [
    (["fig", "--jobs", "0"], "--jobs must be at least 1, got 0"),
    (["fig", "--frames", "-5"], "--frames must be positive, got -5"),
    (["fig", "--warm-tag", "_per_task"], "--warm-tag '_per_task' goes with --warm-from"),
    (["fig", "--warm-from", "fig4a", "--references", "greedy"], "--warm-from trains"),
    (["fig", "--point", "_N3", "env.num_uavs=3"], "--point [['_N3', 'env.num_uavs=3']]"),
    (["fig", "--zero-shot", "--tag", "_N5", "--point", "_N4"], "got --tag '_N5' and []"),
    (["fig", "--zero-shot", "--", "algo=td3"], "got ['algo=td3']"),
    (["fig", "--zero-shot", "--at", "abc1234"], "and --at 'abc1234'"),
    (["fig", "--references", "greedy", "--", "env.num_uavs=3", "seed=2"], "got ['seed=2']"),
])
def test_bad_arguments_are_refused_naming_the_value_before_any_work(argv, named, capsys,
                                                                    monkeypatch, tmp_path):
    runs = load("results_runs")
    monkeypatch.setattr(runs, "ROOT", tmp_path)
    with pytest.raises(SystemExit) as exit_:
        runs.main(["--work", str(tmp_path / "work"), *argv])
    assert exit_.value.code == 2 and named in capsys.readouterr().err
    assert not (tmp_path / "work").exists() and not (tmp_path / "docs").exists()


def test_a_figure_of_another_learners_runs_is_refused(monkeypatch, tmp_path):
    runs = load("results_runs")
    monkeypatch.setattr(runs, "ROOT", tmp_path)
    folder = tmp_path / "docs" / "results" / "fig4a" / "runs"
    folder.mkdir(parents=True)
    (folder / "su_hatd3_seed0.json").write_text(json.dumps(record("su_hatd3", 0, 1.0)))
    with pytest.raises(SystemExit, match=r"commit\(s\) \['abcdef0123456789'\], this code is"):
        runs.main(["fig4a", "--work", str(tmp_path / "work")])
    assert not (tmp_path / "work").exists()
