"""The on-policy learners (``algo=mappo``, ``ippo``, ``happo``) as normal runs of the
trainer: the counts of a run worked out from B, T and the frame budget, the logs, the
checkpoint and the delivered policy, a resume in the middle of an episode that is
bit-exact against the uninterrupted run, export and evaluate of the policy's mode, a warm
start, and the keys an on-policy run refuses before any work."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import torch
from omegaconf import OmegaConf

from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.evaluate import evaluate
from itdt_rl.export import export_policy
from itdt_rl.metrics import VALIDATION_SEED, evaluate_policy
from itdt_rl.train import train
from itdt_rl.training.checkpoint import load_checkpoint
from itdt_rl.training.config import RunConfig
from itdt_rl.training.divergence import DivergenceError
from itdt_rl.training.logs import read_scalars, scalar_dir
from itdt_rl.training.policy_file import load_policy
from itdt_rl.training.trainer import Trainer

from .test_configs import assert_refused_before_any_work, composed
from .test_training import Interrupted, assert_same

#: Tiny on-policy runs: N=2, R=3, episodes of 5 slots, B=2 environments x T=3 slots (6
#: frames an iteration: an episode spans iterations), 2 epochs x 2 minibatches.
TINY_ON_POLICY = [
    "env.num_uavs=2", "env.num_sensors=3", "env.episode_length=5",
    "model.actor_cells=[8]", "model.sensor_actor_cells=[8]", "model.critic_cells=[8]",
    "model.pair_cells=[8]", "train.num_envs=2", "algo.updater.steps=3",
    "algo.updater.epochs=2", "algo.updater.minibatches=2", "train.total_frames=18",
    "train.eval_every=1", "train.eval_episodes=2", "train.checkpoint_every=1",
    "train.threads=1", "train.progress=false", "seed=3",
]
#: What an on-policy run logs beside the collected slots' metrics and the evaluation's.
PPO_DIAGNOSTICS = ["loss_actor", "loss_critic", "explained_variance", "sigma",
                   *[f"{m}_{g}" for m in ("loss_actor", "entropy", "kl_approx", "clip_fraction")
                     for g in ("sensor", "uav")]]


def on_policy_config(algo: str, *overrides: str) -> dict:
    return OmegaConf.to_container(composed(f"algo={algo}", *TINY_ON_POLICY, *overrides),
                                  resolve=True)


@pytest.mark.parametrize("algo", ["mappo", "ippo", "happo"])
def test_a_seeded_run_writes_logs_checkpoint_and_the_best_policy(algo, tmp_path):
    summary = train(on_policy_config(algo), run_dir=tmp_path)
    # 18 frames / (B=2 x T=3 = 6 a batch) = 3 iterations, one update (epochs x
    # minibatches) each: no warm-up on-policy
    assert (summary["algo"], summary["iterations"], summary["frames"], summary["updates"]) == (
        algo, 3, 18, 3)
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    scalars = read_scalars(tmp_path)
    for metric in ["return", "utility", "eval_return", "frames", *PPO_DIAGNOSTICS]:
        assert scalars[metric][0] == [1, 2, 3], metric
    assert scalars["frames"][1] == [6.0, 12.0, 18.0]
    # group units, as many minibatch records each: the mean loss is the groups' mean
    for total, sensor, uav in zip(*(scalars[f"loss_actor{g}"][1] for g in ("", "_sensor", "_uav"))):
        assert total == pytest.approx((sensor + uav) / 2, rel=1e-6, abs=1e-9)
    if algo == "happo":  # the weight of the last unit: a product of positive ratios
        assert all(w > 0 for w in scalars["happo_weight_mean"][1])
    # two groups' categorical / Gaussian entropies: at most log N = log 2 for a sensor
    assert all(0 < e <= torch.log(torch.tensor(2.0)).item() + 1e-6
               for e in scalars["entropy_sensor"][1])
    state = load_checkpoint(tmp_path)
    assert state["replay"] is None and state["iteration"] == 3
    assert state["collection"]["frames"] == 18
    # deliver=best: the saved policy is the mode of the iteration with the best
    # validation return, and scores that return again on the validation episodes
    returns = scalars["eval_return"][1]
    assert summary["best_iteration"] == 1 + returns.index(max(returns))
    policy, env = load_policy(tmp_path)
    again, _ = evaluate_policy(policy, env, episodes=2, seed=VALIDATION_SEED)
    assert again["return"] == pytest.approx(max(returns), rel=1e-5)


def test_ippo_builds_a_value_per_group(tmp_path):
    trainer = Trainer(RunConfig.from_mapping(on_policy_config("ippo")), tmp_path)
    assert sorted(trainer.algo.loss.value_losses) == ["sensor", "uav"]
    assert not trainer.algo.loss.central
    assert trainer.replay is None and trainer.frames_per_iteration == 6


@pytest.mark.parametrize("credit", [
    [],
    # the split credit with the weights on their slot's share: a third network, the
    # weights' baseline, whose weights and optimizer state the checkpoint must carry
    ["algo.objective.uav_advantage=split", "algo.objective.weights_advantage=slot"],
], ids=["own", "split_slot"])
def test_a_resume_mid_episode_is_bit_exact(tmp_path, monkeypatch, credit):
    config = on_policy_config("happo", "train.total_frames=36", "train.checkpoint_every=2",
                              "algo.updater.unit=agent", *credit)
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    summary = train(config, run_dir=whole)
    assert summary["iterations"] == 6  # 36 / 6

    iterate = Trainer._run_iteration

    def crash(self):
        if self.state.iteration == 5:
            raise Interrupted("killed during iteration 6")
        return iterate(self)

    monkeypatch.setattr(Trainer, "_run_iteration", crash)
    with pytest.raises(Interrupted):
        train(config, run_dir=parts)
    monkeypatch.undo()
    state = load_checkpoint(parts)
    # the checkpoint of iteration 4: 4 x 3 = 12 slots per env, episodes of 5: the
    # environments stand at slot 12 - 10 = 2 of their third episode
    assert state["iteration"] == 4
    carry = state["collection"]["carry"]
    assert carry["slot"].flatten().tolist() == [2, 2]
    assert state["collection"]["env_rng"]["episodes"] == 3
    assert read_scalars(parts)["return"][0] == [1, 2, 3, 4, 5]
    resumed = train({"resume": str(parts)})
    assert resumed["iterations"] == 6

    files = sorted(p.relative_to(scalar_dir(whole)) for p in scalar_dir(whole).glob("*.csv"))
    assert files == sorted(p.relative_to(scalar_dir(parts)) for p in scalar_dir(parts).glob("*.csv"))
    for name in files:
        a, b = ((d / name).read_bytes() for d in (scalar_dir(whole), scalar_dir(parts)))
        if name.stem == "frames_per_s":  # wall clock: only the steps agree
            a, b = ([row.split(b",")[0] for row in x.splitlines()] for x in (a, b))
        assert a == b, name
    final_whole, final_parts = load_checkpoint(whole), load_checkpoint(parts)
    for final in (final_whole, final_parts):
        final.pop("elapsed")
    assert_same(final_whole, final_parts)
    summary.pop("wall_seconds"), resumed.pop("wall_seconds")
    assert summary == resumed


def test_the_env_generator_state_restores_mid_episode():
    env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3, episode_length=5), batch_size=[2], seed=0)
    td = env.rand_step(env.reset())
    state = env.get_rng_state()
    first = env.rand_step(td.get("next").clone())["next", "sensor", "data_size"]
    env.set_rng_state(state)
    again = env.rand_step(td.get("next").clone())["next", "sensor", "data_size"]
    assert torch.equal(first, again)  # the slot's new data sizes are drawn again
    env.set_rng_state({"seed": state["seed"], "episodes": state["episodes"]})  # old form
    assert env.get_rng_state()["episodes"] == state["episodes"]


def test_export_and_evaluate_score_the_policy_mode(tmp_path):
    run_dir = tmp_path / "run"
    train(on_policy_config("mappo", "train.deliver=last"), run_dir=run_dir)
    path = export_policy(run_dir, tmp_path / "mappo.pt")
    policy, env = load_policy(path)
    expected, _ = evaluate_policy(policy, env, episodes=2, seed=0)
    summary = evaluate(str(path), episodes=2, seed=0, out_dir=tmp_path / "eval",
                       plot_trajectories=False)
    assert summary["return_mean"] == pytest.approx(expected["return"], rel=1e-5)
    # the mode is deterministic: the same episodes score the same
    assert evaluate(str(run_dir), episodes=2, seed=0, out_dir=tmp_path / "eval2",
                    plot_trajectories=False)["return_mean"] == summary["return_mean"]


def test_init_from_an_on_policy_run_starts_actors_and_values(tmp_path):
    source = tmp_path / "source"
    train(on_policy_config("mappo"), run_dir=source)
    summary = train(on_policy_config("mappo", f"train.init_from={source}",
                                     "train.total_frames=6"), run_dir=tmp_path / "run")
    saved = load_checkpoint(source)["loss"]
    # mappo.yaml's values: the centralized one and the UAVs' weights' baseline
    values = {name: [k for k in saved if k.startswith(f"value_losses.{name}.critic_network.")]
              for name in ("central", "own_tasks")}
    assert summary["warm_start"] == {"actors": len(load_checkpoint(source)["policy"]),
                                     "critics": sum(map(len, values.values()))}
    assert all(len(keys) > 0 for keys in values.values())
    # the started policy is evaluated at iteration 0 (deliver=best)
    assert read_scalars(tmp_path / "run")["eval_return"][0] == [0, 1]


BAD_ON_POLICY = [  # (override, the key named, the value as shown)
    ("train.clone_from=greedy", "train.clone_from", "'greedy'"),
    ("train.compile=true", "train.compile", "True"),
    ("algo.updater.steps=0", "algo.updater.steps", "got 0"),
    ("algo.updater.epochs=-1", "algo.updater.epochs", "got -1"),
    ("algo.updater.minibatches=7", "algo.updater.minibatches", "= 6 samples"),
    ("algo.objective.value=mlp", "algo.objective.value", "got 'mlp'"),
    ("algo.objective.clip_epsilon=1.5", "algo.objective.clip_epsilon", "got 1.5"),
    ("algo.objective.log_std_init=high", "algo.objective.log_std_init", "got 'high'"),
    ("algo.objective.sensor_temperature=0", "algo.objective.sensor_temperature", "got 0"),
    ("+algo.objective.num_critics=2", "algo.objective.num_critics", "not an argument"),
    ("+algo.updater.policy_delay=2", "algo.updater.policy_delay", "not an argument"),
]


@pytest.mark.parametrize("override,key,shown", BAD_ON_POLICY, ids=[b[0] for b in BAD_ON_POLICY])
def test_a_bad_on_policy_key_is_refused_before_any_work(override, key, shown, tmp_path):
    assert_refused_before_any_work(on_policy_config("mappo", override), tmp_path / "run", key,
                                   shown)


@pytest.mark.parametrize("group", ["algo/updater=sequential", "algo/exploration=gaussian"])
def test_an_off_policy_part_in_an_on_policy_algorithm_is_refused(group, tmp_path):
    # mappo.yaml's adaptive_kl is no argument of an off-policy updater (refused by name
    # first); without it, the mix itself is what is refused
    drop = ["~algo.updater.adaptive_kl"] if "updater" in group else []
    config = OmegaConf.to_container(composed("algo=mappo", group, *drop), resolve=True)
    with pytest.raises(ValueError, match=f"algo.objective.kind=ppo is on-policy and "
                                         f"{group.split('=')[0].replace('/', '.')} .* off-policy"):
        train(config, run_dir=tmp_path / "run")
    assert not (tmp_path / "run").exists()


def _command(tmp_path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HYDRA_FULL_ERROR": "1"}
    done = subprocess.run(  # noqa: PLW1510 (the return code is checked below)
        [sys.executable, "-m", "itdt_rl.train", *args], cwd=tmp_path, env=env,
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return done


def test_the_train_command_runs_mappo_and_shows_every_value(tmp_path):
    _command(tmp_path, "algo=mappo", *TINY_ON_POLICY, "hydra.run.dir=run")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert (summary["algo"], summary["frames"], summary["status"]) == ("mappo", 18, "finished")
    shown = _command(tmp_path, "algo=ippo", "--cfg", "job").stdout
    for line in ("value: local", "steps: 50", "epochs: 5", "minibatches: 2", "log_std_init: -1.0",
                 "_target_: itdt_rl.updaters.SimultaneousPPOUpdater"):
        assert line in shown, line


def test_a_non_finite_value_loss_stops_the_run_naming_the_rate(tmp_path):
    # Adam's first step moves every weight by about its rate: after the first minibatch
    # of iteration 1 the value's weights are near 1e30, and the next minibatch's squared
    # error (at least (1e30)^2 > float32's 3.4e38) is infinite; the iteration's mean
    # value loss is then not finite, and no checkpoint is written
    with pytest.raises(DivergenceError, match=r"iteration 1: loss_critic is .*"
                                              r"algo\.updater\.critic_lr=1e\+30 may be too high"):
        train(on_policy_config("mappo", "algo.updater.critic_lr=1e30"), run_dir=tmp_path)
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "diverged"
    assert not (tmp_path / "checkpoints" / "last.pt").exists()


def test_the_budget_ends_the_run_after_the_iteration_that_crosses_it(tmp_path):
    summary = train(on_policy_config("mappo", "train.max_minutes=1e-6"), run_dir=tmp_path)
    # the first iteration takes more than 60 microseconds: it is the last, evaluated
    # and checkpointed
    assert (summary["iterations"], summary["frames"]) == (1, 6)
    assert read_scalars(tmp_path)["eval_return"][0] == [1]
    assert load_checkpoint(tmp_path)["iteration"] == 1
