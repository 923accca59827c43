"""The delivered policy (train.deliver: the best by validation return, or the last), the
warm start of a run from another's weights (train.init_from), and the zero-shot scoring of
a set-based policy at another scale (evaluate with env.* overrides)."""
from __future__ import annotations

from pathlib import Path

import pytest
import torch

from itdt_rl.envs import ITDTConfig
from itdt_rl.evaluate import evaluate
from itdt_rl.export import export_policy
from itdt_rl.metrics import SCORING_SEED, VALIDATION_SEED
from itdt_rl.training import trainer as trainer_module
from itdt_rl.training.checkpoint import load_checkpoint
from itdt_rl.training.config import RunConfig, TrainConfig
from itdt_rl.training.policy_file import load_policy_state
from itdt_rl.training.trainer import Trainer

MODEL = {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8], "pair_cells": [8]}
TINY = {
    "env": {"num_uavs": 2, "num_sensors": 3, "episode_length": 5},
    "model": MODEL,
    "algo": {"exploration": {"warmup_frames": 10}, "updater": {"policy_delay": 1}},
    "replay": {"capacity": 100, "batch_size": 8},
    "train": {"num_envs": 2, "total_frames": 30, "updates_per_iteration": 4, "eval_every": 1,
              "eval_episodes": 1, "progress": False, "threads": 1},
}


def _config(**train) -> RunConfig:
    return RunConfig.from_mapping({**TINY, "train": {**TINY["train"], **train}})


def _flat(tensors) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in tensors.items()}


def test_validation_episodes_are_not_the_scoring_episodes() -> None:
    assert TrainConfig().eval_seed == VALIDATION_SEED != SCORING_SEED
    with pytest.raises(ValueError, match="train.eval_seed=12345 is the scoring episodes' seed"):
        TrainConfig(eval_seed=SCORING_SEED)  # deliver=best by default
    assert TrainConfig(eval_seed=SCORING_SEED, deliver="last").deliver == "last"
    with pytest.raises(ValueError, match="train.deliver must be 'best' or 'last', got 'peak'"):
        TrainConfig(deliver="peak")
    with pytest.raises(ValueError, match="train.init_from must be a path or null, got 3"):
        TrainConfig(init_from=3)


@pytest.mark.parametrize("deliver, returns, expected", [
    ("best", [5.0, 9.0, 3.0], 1),   # the second of three evaluations scored best
    ("best", [1.0, 2.0, 3.0], 2),   # the final iterate is a candidate too
    ("last", [5.0, 9.0, 3.0], 2),
])
def test_the_saved_policy_is_the_one_the_rule_picks(monkeypatch, tmp_path, deliver, returns,
                                                    expected) -> None:
    """Validation returns set by hand: the checkpoint holds exactly the weights that were
    evaluated at the picked iteration (copies of the same tensors: bitwise)."""
    evaluated: list[dict[str, torch.Tensor]] = []

    def fake_evaluate(policy, config, *, episodes, seed):
        assert seed == VALIDATION_SEED  # never the scoring episodes
        evaluated.append(_flat(policy.state_dict()))
        return {"return": returns[len(evaluated) - 1]}, None

    monkeypatch.setattr(trainer_module, "evaluate_policy", fake_evaluate)
    torch.manual_seed(0)
    summary = Trainer(_config(deliver=deliver), tmp_path).train()
    assert len(evaluated) == 3  # iterations 1, 2, 3
    # the weights differ between evaluations (updates ran), so the check means something
    assert any(not torch.equal(evaluated[1][k], evaluated[2][k]) for k in evaluated[1])
    saved = load_checkpoint(tmp_path)["policy"]
    assert all(torch.equal(saved[k], evaluated[expected][k]) for k in saved)
    assert summary["delivered"] == deliver
    assert summary["delivered_iteration"] == expected + 1
    assert summary["best_iteration"] == returns.index(max(returns)) + 1
    assert summary["best_eval_return"] == max(returns)


def test_a_resumed_run_keeps_its_best_policy(monkeypatch, tmp_path) -> None:
    """Killed during iteration 4 (its checkpoint: iteration 3, best 2), resumed to 5."""
    returns = iter([5.0, 9.0, 3.0, 4.0, 1.0])  # one per evaluation, iterations 1-5
    evaluated: list[dict[str, torch.Tensor]] = []

    def fake_evaluate(policy, config, *, episodes, seed):
        evaluated.append(_flat(policy.state_dict()))
        return {"return": next(returns)}, None

    monkeypatch.setattr(trainer_module, "evaluate_policy", fake_evaluate)
    update = Trainer._update

    def killed(self):
        if self.state.iteration == 4:
            raise KeyboardInterrupt
        return update(self)

    run = _config(total_frames=50, checkpoint_every=1)
    torch.manual_seed(0)
    monkeypatch.setattr(Trainer, "_update", killed)
    with pytest.raises(KeyboardInterrupt):
        Trainer(run, tmp_path).train()
    monkeypatch.setattr(Trainer, "_update", update)
    summary = Trainer(run, tmp_path, resume=True).train()
    assert summary["iterations"] == 5 and summary["delivered_iteration"] == 2
    saved = load_checkpoint(tmp_path)["policy"]
    assert all(torch.equal(saved[k], evaluated[1][k]) for k in saved)


# ------------------------------------------------------------------ warm start
@pytest.fixture(scope="module")
def source_run(tmp_path_factory) -> Path:
    """A finished tiny run at N=2, R=3 (updates ran: its weights are not the init's)."""
    run_dir = tmp_path_factory.mktemp("source")
    torch.manual_seed(1)
    Trainer(_config(), run_dir).train()
    return run_dir


def test_init_from_a_policy_file_at_another_scale_loads_the_actors_alone(source_run, tmp_path):
    policy_file = tmp_path / "policy.pt"
    export_policy(source_run, policy_file)
    weights = load_policy_state(policy_file)["policy"]
    fresh = Trainer(RunConfig.from_mapping({**TINY, "env": {"num_uavs": 3, "num_sensors": 5,
                                                               "episode_length": 5}}),
                    tmp_path / "fresh")
    fresh_critics = _flat(fresh.algo.loss.qvalue_network_params.flatten_keys("."))
    run = RunConfig.from_mapping({**TINY, "env": {"num_uavs": 3, "num_sensors": 5,
                                                   "episode_length": 5},
                                  "train": {**TINY["train"], "init_from": str(policy_file)}})
    started = Trainer(run, tmp_path / "started")
    assert started.state.warm_start == {"actors": len(weights), "critics": 0}
    online = started.algo.policy.state_dict()
    target = started.algo.loss.target_actor_network_params.flatten_keys(".")
    assert all(torch.equal(online[k], weights[k]) for k in weights)
    assert all(torch.equal(target[k], weights[k]) for k in weights)
    # the critics are the fresh run's own (same seed: the same initial weights)
    critics = started.algo.loss.qvalue_network_params.flatten_keys(".")
    assert all(torch.equal(critics[k], fresh_critics[k]) for k in fresh_critics.keys())


def test_init_from_a_run_directory_loads_its_critics_too(source_run, tmp_path) -> None:
    state = load_checkpoint(source_run)
    run = RunConfig.from_mapping({**TINY, "train": {**TINY["train"], "init_from": str(source_run)}})
    started = Trainer(run, tmp_path)
    loss = started.algo.loss.state_dict()
    critic_keys = [k for k in state["loss"] if "qvalue_network_params" in k]
    assert started.state.warm_start == {"actors": len(state["policy"]), "critics": len(critic_keys)}
    assert critic_keys and all(torch.equal(loss[k], state["loss"][k]) for k in critic_keys)
    online = started.algo.policy.state_dict()
    assert all(torch.equal(online[k], state["policy"][k]) for k in state["policy"])
    # the optimizers start fresh: no Adam moments yet
    assert not started.algo.updater.critic_optimizer.state


def test_a_warm_started_run_can_deliver_the_policy_it_started_from(monkeypatch, source_run,
                                                                   tmp_path) -> None:
    """With train.init_from and deliver=best, the started policy is evaluated at iteration
    0, before any update; when training makes it worse (returns set by hand), the run
    delivers the source's weights."""
    weights = load_checkpoint(source_run)["policy"]
    returns = iter([9.0, 5.0, 3.0, 4.0])  # iterations 0 (the start), 1, 2, 3
    evaluated: list[dict[str, torch.Tensor]] = []

    def fake_evaluate(policy, config, *, episodes, seed):
        evaluated.append(_flat(policy.state_dict()))
        return {"return": next(returns)}, None

    monkeypatch.setattr(trainer_module, "evaluate_policy", fake_evaluate)
    torch.manual_seed(0)
    summary = Trainer(_config(init_from=str(source_run)), tmp_path).train()
    assert len(evaluated) == 4 and summary["delivered_iteration"] == 0
    assert all(torch.equal(evaluated[0][k], weights[k]) for k in weights)  # before any update
    assert any(not torch.equal(evaluated[3][k], weights[k]) for k in weights)  # updates ran
    saved = load_checkpoint(tmp_path)["policy"]
    assert all(torch.equal(saved[k], weights[k]) for k in weights)
    rows = (tmp_path / "csv" / "scalars" / "eval_return.csv").read_text().split()
    assert rows[0] == "0,9.0"


def test_init_from_refuses_what_does_not_fit_before_any_work(source_run, tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="no checkpoint at"):
        Trainer(_config(init_from=str(tmp_path / "nowhere")), tmp_path / "a")
    wider = RunConfig.from_mapping({**TINY, "model": {**MODEL, "sensor_actor_cells": [16]},
                                    "train": {**TINY["train"], "init_from": str(source_run)}})
    with pytest.raises(ValueError, match="its actor weights do not fit this run's model"):
        Trainer(wider, tmp_path / "b")
    assert not (tmp_path / "b").exists() or not list((tmp_path / "b").iterdir())


def test_init_from_refuses_a_flat_policy_at_another_scale(tmp_path) -> None:
    flat = {**MODEL, "sensor_actor": "mlp", "uav_actor": "mlp", "offloading_head": "tanh"}
    source = RunConfig.from_mapping({**TINY, "model": flat})
    Trainer(source, tmp_path / "flat").train()
    other = RunConfig.from_mapping({**TINY, "model": flat,
                                    "env": {"num_uavs": 2, "num_sensors": 4, "episode_length": 5},
                                    "train": {**TINY["train"], "init_from": str(tmp_path / "flat")}})
    with pytest.raises(ValueError, match=r"its policy is flat \(model\.sensor_actor='mlp', "
                                         r"model\.uav_actor='mlp'\): trained at N=2, R=3, it "
                                         r"cannot start a run at N=2, R=4"):
        Trainer(other, tmp_path / "other")


# ------------------------------------------------------------------ zero-shot scoring
def test_a_set_based_policy_is_scored_at_another_scale(source_run, tmp_path) -> None:
    summary = evaluate(str(source_run), {"num_uavs": 3, "num_sensors": 6}, episodes=1, seed=0,
                       out_dir=tmp_path, plot_trajectories=False)
    assert summary["transfer"] == {"num_uavs": [2, 3], "num_sensors": [3, 6]}
    assert (summary["env"]["num_uavs"], summary["env"]["num_sensors"]) == (3, 6)
    own = evaluate(str(source_run), {"num_uavs": 2}, episodes=1, seed=0, out_dir=tmp_path,
                   plot_trajectories=False)
    assert own["transfer"] == {}


def test_a_flat_policy_is_refused_at_another_scale(tmp_path) -> None:
    flat = {**MODEL, "sensor_actor": "mlp", "uav_actor": "mlp", "offloading_head": "tanh"}
    Trainer(RunConfig.from_mapping({**TINY, "model": flat}), tmp_path / "flat").train()
    with pytest.raises(ValueError, match=r"env\.num_sensors=4 \(checkpoint: 3\).*policy is flat "
                                         r"\(model\.sensor_actor='mlp', model\.uav_actor='mlp'"):
        evaluate(str(tmp_path / "flat"), ITDTConfig(num_uavs=2, num_sensors=4, episode_length=5),
                 episodes=1, seed=0, out_dir=tmp_path / "out")
    assert not (tmp_path / "out").exists()
