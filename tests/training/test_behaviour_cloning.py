"""Behaviour cloning before the RL updates (train.clone_from): the fitted actors take the
reference's decisions, which are worked out here from its rule (greedy offloads each task
to its nearest UAV), not from the code's own output."""
from __future__ import annotations

import json
import math

import pytest
import torch

from itdt_rl.baselines import nearest_uav
from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.modules import ModelConfig, actor_network, build_joint_policy
from itdt_rl.objectives import BehaviourRegularizer, behaviour_losses
from itdt_rl.training.behaviour_cloning import clone_actors, reference_rollouts, uav_action_error
from itdt_rl.training.config import RunConfig, TrainConfig
from itdt_rl.training.trainer import Trainer

ENV = ITDTConfig(num_uavs=3, num_sensors=6, episode_length=10)
MODEL = ModelConfig([32], [32], sensor_actor_cells=[32])


def _nearest_share(policy, seed: int) -> float:
    """How often the sensor actor's highest score is the sensor's nearest UAV, on fresh
    states of another seed (every slot of an episode)."""
    env = ITDTEnv(ENV, batch_size=[8], seed=seed)
    td, hits, total = env.reset(), 0, 0
    body = actor_network(policy.sensor_actor, "sensor").body
    for _ in range(ENV.episode_length):
        with torch.no_grad():
            choice = body(td["sensor", "observation"]).argmax(-1)
        hits += int((choice == nearest_uav(td, ENV)).sum())
        total += choice.numel()
        td = env.rand_step(td)["next"]
    return hits / total


def test_the_cloned_sensors_offload_to_their_nearest_uav_as_greedy_does():
    torch.manual_seed(0)
    policy = build_joint_policy(ENV, ModelConfig([32], [32], sensor_actor_cells=[32],
                                                 distance_prior=0.0))
    before = _nearest_share(policy, seed=11)
    data = reference_rollouts("greedy", ENV, 2_000, num_envs=16, seed=0)
    assert data.numel() == 2_080  # whole episodes: 13 x 16 envs x 10 slots
    losses = clone_actors(policy, data, steps=300, batch_size=64, seed=0)
    after = _nearest_share(policy, seed=11)
    assert before < 0.6 < 0.9 < after, (before, after)
    assert losses["sensor"] < 0.5 * math.log(ENV.num_uavs)  # half a uniform choice's


def test_the_cloned_uavs_take_greedys_actions():
    torch.manual_seed(1)
    policy = build_joint_policy(ENV, MODEL)
    data = reference_rollouts("greedy", ENV, 2_000, num_envs=16, seed=0)
    held_out = reference_rollouts("greedy", ENV, 400, num_envs=8, seed=5)
    uav = actor_network(policy.uav_actor, "uav")

    def error() -> float:
        with torch.no_grad():
            return float(((uav(held_out["uav", "observation"]) - held_out["uav", "action"]) ** 2).mean())

    untrained = error()
    clone_actors(policy, data, steps=300, batch_size=64, seed=0)
    assert error() < 0.25 * untrained, (untrained, error())


def test_the_uav_clone_error_wraps_the_heading_and_not_the_other_actions():
    """Headings -0.95 and +0.95 (171 and -171 degrees) are 0.1 apart, as 0.95 - 0.85
    are; speeds and step weights do not wrap: -0.95 against +0.95 is 1.9 apart."""
    actions = torch.tensor([[-0.95, -0.95, 0.2], [0.95, 0.0, 0.0]])
    reference = torch.tensor([[0.95, 0.95, 0.2], [0.85, 0.0, 0.0]])
    expected = (0.1 ** 2 + 1.9 ** 2 + 0.0 + 0.1 ** 2 + 0.0 + 0.0) / 6
    assert uav_action_error(actions, reference).item() == pytest.approx(expected, abs=1e-6)


def test_a_run_cloned_from_greedy_starts_from_it_and_reports_the_fit(tmp_path):
    run = RunConfig.from_mapping({
        "env": {"num_uavs": 2, "num_sensors": 4, "episode_length": 5},
        "model": {"actor_cells": [16], "sensor_actor_cells": [16], "critic_cells": [8],
                  "pair_cells": [8]},
        "algo": {"exploration": {"warmup_frames": 0}},
        "replay": {"capacity": 1000, "batch_size": 16},
        "train": {"num_envs": 4, "total_frames": 20, "updates_per_iteration": 2,
                  "eval_every": 1, "eval_episodes": 2, "progress": False,
                  "clone_from": "greedy", "clone_frames": 100, "clone_steps": 50}})
    trainer = Trainer(run, tmp_path)
    assert len(trainer.replay) == 100  # 5 episodes of 4 envs x 5 slots, before any collection
    target = trainer.algo.loss.target_actor_network_params
    own = dict(trainer.algo.policy.named_parameters())
    for key, value in target.items(True, True):  # the target actors start at the fit
        torch.testing.assert_close(value, own[".".join(key)].detach(), rtol=0, atol=0)
    trainer.train()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["clone"]["reference_frames"] == 100
    assert summary["clone"]["seconds"] > 0 and summary["clone"]["loss_sensor"] >= 0


def test_the_reference_rolls_out_in_clone_envs_environments(tmp_path):
    run = RunConfig.from_mapping({
        "env": {"num_uavs": 2, "num_sensors": 4, "episode_length": 5},
        "model": {"actor_cells": [16], "sensor_actor_cells": [16], "critic_cells": [8],
                  "pair_cells": [8]},
        "replay": {"capacity": 1000, "batch_size": 16},
        "train": {"num_envs": 4, "progress": False, "clone_from": "greedy",
                  "clone_frames": 25, "clone_envs": 2, "clone_steps": 5}})
    # episodes of 2 envs x 5 slots = 10 frames: whole episodes up to >= 25 frames is 30
    assert len(Trainer(run, tmp_path).replay) == 30


@pytest.mark.parametrize("bad, message", [
    ({"clone_from": "random"}, "train.clone_from must be one of ['greedy', 'optimum'] or null, got 'random'"),
    ({"clone_steps": 0}, "train.clone_steps must be a positive integer, got 0"),
    ({"clone_frames": -5}, "train.clone_frames must be a positive integer, got -5"),
    ({"clone_envs": 0}, "train.clone_envs must be a positive integer, got 0"),
])
def test_a_bad_clone_setting_is_refused_by_name(bad, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        TrainConfig(**bad)


# ------------------------------------------------------------------ TD3+BC after the fit

def _small_run(**train) -> RunConfig:
    return RunConfig.from_mapping({
        "env": {"num_uavs": 2, "num_sensors": 4, "episode_length": 5},
        "model": {"actor_cells": [16], "sensor_actor_cells": [16], "critic_cells": [8],
                  "pair_cells": [8]},
        "algo": {"exploration": {"warmup_frames": 0}, "updater": {"policy_delay": 1}},
        "replay": {"capacity": 1000, "batch_size": 16},
        "train": {"num_envs": 4, "updates_per_iteration": 4, "eval_every": 100,
                  "progress": False, "clone_from": "greedy", "clone_frames": 40,
                  "clone_steps": 5, **train}})


def test_the_regularized_loss_weighs_the_actor_loss_by_alpha_over_mean_abs_q():
    data = reference_rollouts("greedy", ENV, 40, num_envs=4, seed=0)
    policy = build_joint_policy(ENV, MODEL)
    q = torch.tensor([-2.0, 6.0, -4.0, 4.0])  # mean |Q| = 4
    with_loss = BehaviourRegularizer(data, alpha=2.5, batch_size=8, seed=3)
    without = BehaviourRegularizer(data, alpha=2.5, batch_size=8, seed=3)  # the same draws
    for group in ("sensor", "uav"):
        difference = (with_loss(policy, torch.tensor(1.0), q, group)
                      - without(policy, torch.tensor(0.0), q, group))
        assert difference.item() == pytest.approx(2.5 / 4, abs=1e-6)


def test_the_fit_term_is_zero_on_the_actors_own_uav_decisions():
    policy = build_joint_policy(ENV, MODEL)
    env = ITDTEnv(ENV, batch_size=[4], seed=0)
    from torchrl.envs.utils import ExplorationType, set_exploration_type
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        own = env.rollout(3, policy.eval()).reshape(-1)
    assert behaviour_losses(policy, own, ["uav"])["uav"].item() == pytest.approx(0.0, abs=1e-10)
    # and the sensors' cross-entropy is lowest on their own highest-scoring choice
    with torch.no_grad():
        scores = actor_network(policy.sensor_actor, "sensor").body(own["sensor", "observation"])
        own["sensor", "action"] = torch.nn.functional.one_hot(scores.argmax(-1), ENV.num_uavs)
        lowest = behaviour_losses(policy, own, ["sensor"])["sensor"].item()
        own["sensor", "action"] = torch.nn.functional.one_hot(scores.argmin(-1), ENV.num_uavs)
        assert behaviour_losses(policy, own, ["sensor"])["sensor"].item() > lowest


def test_with_a_small_alpha_the_actor_updates_pull_toward_the_reference(tmp_path):
    # alpha 1e-6: the critic's term is negligible, so the actor steps are the fit's
    trainer = Trainer(_small_run(clone_regularization=1e-6, total_frames=20), tmp_path)
    behaviour = trainer.algo.updater.behaviour
    assert behaviour is not None and behaviour.frames.numel() == 40
    before = behaviour_losses(trainer.algo.policy, behaviour.frames)
    trainer.train()
    after = behaviour_losses(trainer.algo.policy, behaviour.frames)
    assert after["sensor"] < before["sensor"] and after["uav"] < before["uav"]
    assert Trainer(_small_run(total_frames=20), tmp_path / "off").algo.updater.behaviour is None


def test_a_resumed_regularized_run_ends_where_an_uninterrupted_one_does(monkeypatch, tmp_path):
    run = _small_run(clone_regularization=2.5, total_frames=60, checkpoint_every=1)
    torch.manual_seed(0)
    whole = Trainer(run, tmp_path / "whole")
    whole.train()
    update = Trainer._update

    def killed(self):
        if self.state.iteration == 2:
            raise KeyboardInterrupt
        return update(self)

    monkeypatch.setattr(Trainer, "_update", killed)
    torch.manual_seed(0)
    with pytest.raises(KeyboardInterrupt):
        Trainer(run, tmp_path / "cut").train()
    monkeypatch.setattr(Trainer, "_update", update)
    resumed = Trainer(run, tmp_path / "cut", resume=True)
    frames = resumed.algo.updater.behaviour.frames  # rolled out again: the same frames
    torch.testing.assert_close(frames["uav", "action"],
                               whole.algo.updater.behaviour.frames["uav", "action"])
    resumed.train()  # the draws of reference frames continue where the checkpoint left them
    for (name, a), b in zip(whole.algo.policy.state_dict().items(),
                            resumed.algo.policy.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b, msg=name)


@pytest.mark.parametrize("bad, message", [
    ({"clone_from": "greedy", "clone_regularization": 0},
     "train.clone_regularization must be positive or null, got 0"),
    ({"clone_regularization": 2.5},
     ("train.clone_regularization=2.5 keeps the actors near the cloned reference's decisions, "
      "and train.clone_from is null")),
])
def test_a_bad_regularization_is_refused_by_name(bad, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        TrainConfig(**bad)
