"""The PettingZoo forms of the task: PettingZoo's own checks, exactness against ITDTEnv,
the scoring episodes, TorchRL's wrapper, bad input."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
import torch

pytest.importorskip("pettingzoo")

from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test
from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.envs.utils import check_env_specs, step_mdp

from itdt_rl.baselines import GreedyPolicy, SlotOptimumPolicy
from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.envs.pettingzoo import ITDTAECEnv, ITDTParallelEnv, agent_names
from itdt_rl.metrics import evaluate_policy
from itdt_rl.pettingzoo_scoring import JointPolicyActor, score_parallel

SMALL = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4)


def _quiet(check, *args, **kwargs):
    """PettingZoo's checks warn about agents of different sizes (two groups): expected."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check(*args, **kwargs)


# ----------------------------------------------------------------------------- PettingZoo's checks
def test_parallel_api_and_seed_tests_pass():
    _quiet(parallel_api_test, ITDTParallelEnv(SMALL), num_cycles=100)
    _quiet(parallel_seed_test, lambda: ITDTParallelEnv(SMALL), num_cycles=20)


def test_aec_api_and_seed_tests_pass():
    _quiet(api_test, ITDTAECEnv(SMALL), num_cycles=100)
    _quiet(seed_test, lambda: ITDTAECEnv(SMALL), num_cycles=20)


@pytest.mark.parametrize("make", [
    lambda: PettingZooWrapper(ITDTParallelEnv(SMALL)),
    lambda: PettingZooWrapper(ITDTAECEnv(SMALL), use_mask=True),
], ids=["parallel", "aec"])
def test_torchrl_pettingzoo_wrapper_round_trip(make):
    env = make()
    check_env_specs(env)
    rollout = env.rollout(2 * SMALL.episode_length)
    assert rollout.batch_size[0] == 2 * SMALL.episode_length


def test_the_parallel_wrapper_groups_sensors_and_uavs():
    env = PettingZooWrapper(ITDTParallelEnv(SMALL))
    assert env.group_map == {"sensor": ["sensor_0", "sensor_1", "sensor_2"],
                             "uav": ["uav_0", "uav_1"]}
    # 5 + 4N sensor and 3 + 7R UAV features (docs/model.md), and the stage
    assert env.observation_spec["sensor", "observation"].shape == (3, 5 + 4 * 2 + 1)
    assert env.observation_spec["uav", "observation"].shape == (2, 3 + 7 * 3 + 1)
    assert env.action_spec["uav", "action"].shape == (2, 2 + 3)


def test_the_global_state_holds_the_features_and_the_offloading():
    env, gen = ITDTParallelEnv(SMALL), torch.Generator().manual_seed(0)
    obs, _ = env.reset(seed=1)
    r, n = SMALL.num_sensors, SMALL.num_uavs
    state = env.state()
    assert env.state_space.contains(state) and state.shape == (5 * r + 3 * n + r * n + 1,)
    np.testing.assert_allclose(state[: 5 * r], np.stack([obs[f"sensor_{i}"][:5] for i in range(r)]).ravel())
    assert not state[5 * r + 3 * n:].any()  # nothing offloaded yet, stage 0
    sensor, _ = _random_actions(gen, SMALL)
    env.step({f"sensor_{i}": sensor[i].numpy() for i in range(r)})
    chosen = env.state()[5 * r + 3 * n: -1].reshape(r, n)
    np.testing.assert_array_equal(chosen.argmax(1), sensor.argmax(1).numpy())  # n(r) = argmax
    assert chosen.sum() == r and env.state()[-1] == 1.0
    check_env_specs(PettingZooWrapper(ITDTParallelEnv(SMALL), return_state=True))


# ----------------------------------------------------------------------------- exactness
def _random_actions(gen, cfg):
    sensor = torch.rand(cfg.num_sensors, cfg.num_uavs, generator=gen) * 2 - 1
    uav = torch.rand(cfg.num_uavs, cfg.uav_action_dim, generator=gen) * 2 - 1
    return sensor, uav


def _reference_episodes(cfg, seed, episodes, actions):
    """ITDTEnv (batch of 1) driven by ``actions``: per slot the sensor observation, the
    UAV observation built from the slot's sensor actions, and the reward."""
    env, out = ITDTEnv(cfg, batch_size=[1], seed=seed), []
    it = iter(actions)
    for _ in range(episodes):
        td = env.reset()
        for _ in range(cfg.episode_length):
            sensor, uav = next(it)
            td.set(("sensor", "action"), sensor.unsqueeze(0))
            env.uav_observation(td)
            td.set(("uav", "action"), uav.unsqueeze(0))
            step = env.step(td)
            out.append((td.get(("sensor", "observation"))[0].clone(),
                        td.get(("uav", "observation"))[0].clone(),
                        step.get(("next", "reward")).item()))
            td = step_mdp(step)
    return out


@pytest.mark.parametrize("cfg", [SMALL, ITDTConfig(num_uavs=3, num_sensors=7, episode_length=6,
                                                   distance_features=False)],
                         ids=["distance", "no-distance"])
def test_parallel_env_equals_itdt_env_over_whole_episodes(cfg):
    gen, episodes = torch.Generator().manual_seed(3), 3
    actions = [_random_actions(gen, cfg) for _ in range(episodes * cfg.episode_length)]
    expected = iter(_reference_episodes(cfg, 11, episodes, actions))
    env, it = ITDTParallelEnv(cfg), iter(actions)
    for episode in range(episodes):
        obs, _ = env.reset(seed=11) if episode == 0 else env.reset()
        for slot in range(cfg.episode_length):
            sensor, uav = next(it)
            sensor_obs, uav_obs, reward = next(expected)
            for r in range(cfg.num_sensors):
                np.testing.assert_allclose(obs[f"sensor_{r}"][:-1], sensor_obs[r], atol=1e-6)
                assert obs[f"sensor_{r}"][-1] == 0.0
            obs, rewards, _, truncations, infos = env.step(
                {f"sensor_{r}": sensor[r].numpy() for r in range(cfg.num_sensors)})
            assert set(rewards.values()) == {0.0} and not any(truncations.values())
            for n in range(cfg.num_uavs):  # the UAVs see the slot's offloaded tasks
                np.testing.assert_allclose(obs[f"uav_{n}"][:-1], uav_obs[n], atol=1e-6)
                assert obs[f"uav_{n}"][-1] == 1.0
            obs, rewards, terminations, truncations, infos = env.step(
                {f"uav_{n}": uav[n].numpy() for n in range(cfg.num_uavs)})
            assert rewards == pytest.approx(dict.fromkeys(agent_names(cfg), reward), rel=1e-6)
            last = slot == cfg.episode_length - 1
            assert all(v == last for v in truncations.values()) and not any(terminations.values())
            info = infos["uav_0"]  # the spec's r_t = U_t - sum_r rho_r
            assert info["reward"] == pytest.approx(info["utility"] - info["penalty"], abs=1e-3)
            shares = sum(infos[f"uav_{n}"]["reward_share"] for n in range(cfg.num_uavs))
            assert shares == pytest.approx(reward, rel=1e-4, abs=1e-3)
        assert env.agents == []


def test_aec_env_equals_itdt_env_over_whole_episodes():
    cfg, gen, episodes = SMALL, torch.Generator().manual_seed(5), 2
    actions = [_random_actions(gen, cfg) for _ in range(episodes * cfg.episode_length)]
    expected = _reference_episodes(cfg, 7, episodes, actions)
    env = ITDTAECEnv(cfg)
    for episode in range(episodes):
        env.reset(seed=7) if episode == 0 else env.reset()
        for slot in range(cfg.episode_length):
            (sensor, uav), (sensor_obs, uav_obs, reward) = (
                actions[episode * cfg.episode_length + slot],
                expected[episode * cfg.episode_length + slot])
            for r in range(cfg.num_sensors):
                assert env.agent_selection == f"sensor_{r}"
                np.testing.assert_allclose(env.observe(f"sensor_{r}"), sensor_obs[r], atol=1e-6)
                env.step(sensor[r].numpy())
            for n in range(cfg.num_uavs):
                assert env.agent_selection == f"uav_{n}"
                np.testing.assert_allclose(env.observe(f"uav_{n}"), uav_obs[n], atol=1e-6)
                env.step(uav[n].numpy())
            for agent in env.agents:  # every agent's reward of the slot
                assert env._cumulative_rewards[agent] == pytest.approx(reward, rel=1e-6)
        assert all(env.truncations.values())
        for agent in list(env.agents):
            assert env.last()[3]  # truncated
            env.step(None)
        assert env.agents == []


def test_reset_seed_starts_the_seeds_first_episode_and_reset_the_next():
    env = ITDTParallelEnv(SMALL)
    first, _ = env.reset(seed=4)
    second, _ = env.reset()
    again, _ = env.reset(seed=4)
    reference = ITDTEnv(SMALL, batch_size=[1], seed=4)
    for obs in (first, again):
        np.testing.assert_allclose(obs["sensor_1"][:-1],
                                   reference.reset()["sensor", "observation"][0, 1], atol=1e-6)
        reference.set_seed(4)
    assert not np.allclose(first["sensor_1"], second["sensor_1"])


# ----------------------------------------------------------------------------- scoring episodes
def test_greedy_scores_the_16_scoring_episodes_like_evaluate():
    cfg = ITDTConfig()  # N=5, R=40: +423.6 per slot through ITDTEnv (docs/references.md)
    metrics, rollout = evaluate_policy(GreedyPolicy(cfg), cfg, episodes=16, seed=12345)
    score = score_parallel(JointPolicyActor(GreedyPolicy(cfg)), cfg)
    assert metrics["utility"] == pytest.approx(423.6, abs=0.05)
    assert score["utility_mean"] == pytest.approx(metrics["utility"], abs=0.01)
    per_episode = rollout.get(("next", "utility")).squeeze(-1).double().mean(-1)
    returns = rollout.get(("next", "reward")).squeeze(-1).double().sum(-1)
    for row in score["episodes"]:
        assert row["utility"] == pytest.approx(per_episode[row["episode"]].item(), abs=1e-3)
        assert row["return"] == pytest.approx(returns[row["episode"]].item(), rel=1e-5)


def test_a_replayed_episode_is_its_lane_of_the_batched_env_to_the_last_observation():
    cfg, lanes = SMALL, 3
    batched = ITDTEnv(cfg, batch_size=[lanes], seed=5)
    td = batched.reset()
    sensor_obs, rewards = [td.get(("sensor", "observation")).clone()], []
    for _ in range(cfg.episode_length):  # zero actions: every sensor to UAV 0, w = 0.5
        td.set(("sensor", "action"), torch.zeros(lanes, cfg.num_sensors, cfg.num_uavs))
        td.set(("uav", "action"), torch.zeros(lanes, cfg.num_uavs, cfg.uav_action_dim))
        td = batched.step(td)
        rewards.append(td.get(("next", "reward")).squeeze(-1).clone())
        td = step_mdp(td)
        sensor_obs.append(td.get(("sensor", "observation")).clone())
    for lane in range(lanes):
        env = ITDTParallelEnv(cfg)
        obs, _ = env.reset(seed=5, options={"episode": lane, "episodes": lanes})
        for slot in range(cfg.episode_length + 1):
            for r in range(cfg.num_sensors):
                np.testing.assert_allclose(obs[f"sensor_{r}"][:-1], sensor_obs[slot][lane, r],
                                           atol=1e-6)
            if slot == cfg.episode_length:
                break
            env.step(_valid(env, env.possible_agents))
            obs, reward, _, _, _ = env.step(_valid(env, env.possible_agents))
            assert reward["uav_0"] == pytest.approx(rewards[slot][lane].item(), rel=1e-5)


def test_the_optimum_drives_the_env_like_itdt_env():
    cfg = ITDTConfig(num_uavs=2, num_sensors=4, episode_length=3)
    metrics, _ = evaluate_policy(SlotOptimumPolicy(cfg), cfg, episodes=2, seed=1)
    score = score_parallel(JointPolicyActor(SlotOptimumPolicy(cfg)), cfg, episodes=2, seed=1)
    assert score["utility_mean"] == pytest.approx(metrics["utility"], rel=1e-5, abs=1e-3)


@pytest.mark.parametrize("options, message", [
    ({"episode": 16, "episodes": 16}, "0 <= episode < episodes"),
    ({"episode": 0, "episodes": 0}, "0 <= episode < episodes"),
    ({"episode": 1.5, "episodes": 4}, "'episode' must be an integer"),
])
def test_bad_reset_options_are_refused_and_change_nothing(options, message):
    env, clean = ITDTParallelEnv(SMALL), ITDTParallelEnv(SMALL)
    env.reset(seed=0, options={"episode": 1, "episodes": 2})  # a replayed episode runs
    clean.reset(seed=0, options={"episode": 1, "episodes": 2})
    with pytest.raises((ValueError, TypeError), match=message):
        env.reset(seed=0, options=options)
    for _ in range(2 * SMALL.episode_length):  # it goes on as if nothing happened
        after = env.step(_valid(env, env.possible_agents))
        expected = clean.step(_valid(clean, clean.possible_agents))
        assert after[1] == expected[1]
        for agent in after[0]:
            np.testing.assert_array_equal(after[0][agent], expected[0][agent])


def test_replayed_episodes_need_their_seed():
    with pytest.raises(ValueError, match="needs the episodes' seed"):
        ITDTParallelEnv(SMALL).reset(options={"episode": 0, "episodes": 2})


# ----------------------------------------------------------------------------- bad input
def _valid(env, agents):
    return {a: np.zeros(env.action_space(a).shape, np.float32) for a in agents}


@pytest.mark.parametrize("change, message", [
    (lambda a: a.update(sensor_1=np.zeros(3)), r"agent 'sensor_1' has shape \(3,\), expected \(2,\)"),
    (lambda a: a.update(sensor_7=np.zeros(2)), r"unknown agent 'sensor_7'"),
    (lambda a: a.update(sensor_2=np.array([0.0, np.nan])), r"agent 'sensor_2' is not finite at index \[1\]"),
    (lambda a: a.pop("sensor_0"), r"no action for agents \['sensor_0'\]"),
    (lambda a: a.update(uav_1="left"), r"agent 'uav_1' is not an array of numbers"),
])
def test_bad_parallel_actions_name_the_agent_and_change_nothing(change, message):
    env, clean = ITDTParallelEnv(SMALL), ITDTParallelEnv(SMALL)
    obs, _ = env.reset(seed=2)
    clean.reset(seed=2)
    kept = {a: o.copy() for a, o in obs.items()}
    actions = _valid(env, env.agents)
    change(actions)
    with pytest.raises((ValueError, KeyError, TypeError), match=message):
        env.step(actions)
    for agent, o in obs.items():  # what was returned is unchanged
        np.testing.assert_array_equal(o, kept[agent])
    after, _, _, _, _ = env.step(_valid(env, env.agents))  # and the env is as before
    expected, _, _, _, _ = clean.step(_valid(clean, clean.agents))
    for agent in after:
        np.testing.assert_array_equal(after[agent], expected[agent])


def test_step_after_the_episode_ended_is_refused():
    env = ITDTParallelEnv(SMALL)
    with pytest.raises(RuntimeError, match="step before reset"):
        env.step({})
    env.reset(seed=0)
    for _ in range(2 * SMALL.episode_length):
        env.step(_valid(env, env.possible_agents))
    with pytest.raises(RuntimeError, match=r"step after the episode ended \(slot 4 of 4\)"):
        env.step(_valid(env, env.possible_agents))


def test_bad_aec_actions_name_the_agent():
    env = ITDTAECEnv(SMALL)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"agent 'sensor_0' has shape \(5,\), expected \(2,\)"):
        env.step(np.zeros(5))
    with pytest.raises(ValueError, match=r"agent 'sensor_0' is not finite"):
        env.step(np.array([np.inf, 0.0]))
    assert env.agent_selection == "sensor_0"  # nothing moved on
    with pytest.raises(KeyError, match="unknown agent 'drone_0'"):
        env.observe("drone_0")
    while env.agents:
        agent = env.agent_selection
        done = any(env.last()[2:4])
        if done:
            with pytest.raises(ValueError, match=f"agent '{agent}' is done"):
                env.step(np.zeros(env.action_space(agent).shape))
        env.step(None if done else np.zeros(env.action_space(agent).shape, np.float32))
    with pytest.raises(RuntimeError, match="step after the episode ended"):
        env.step(None)
