"""TorchRL's contract bare and under wrappers, and the mid-slot UAV observation through them.

``("uav", "observation")`` is a state entry built by whoever picks the actions (a policy
pipeline, ``rand_action``, or the bare env's step for hand-set actions); these tests check
that ``check_env_specs`` passes with and without transforms, and that every stored
transition of a rollout or a collector carries the observation of its own sensor actions.
"""
from __future__ import annotations

import pytest
import torch
from torchrl.collectors import Collector
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv
from torchrl.envs.utils import check_env_specs

from itdt_rl.baselines import GreedyPolicy, RandomPolicy
from itdt_rl.envs import ITDTConfig, ITDTEnv, UAVObservation
from itdt_rl.envs.observation import uav_observation_before_offloading

CFG = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=3)
KEY = ("uav", "observation")

WRAPPERS = {
    "bare": lambda env: env,
    "no transform": lambda env: TransformedEnv(env),
    "StepCounter": lambda env: TransformedEnv(env, StepCounter()),
    "RewardSum": lambda env: TransformedEnv(env, RewardSum()),
    "Compose": lambda env: TransformedEnv(env, Compose(StepCounter(), RewardSum())),
}


def make(wrapper: str, batch: int = 4):
    return WRAPPERS[wrapper](ITDTEnv(CFG, batch_size=[batch], seed=0))


def assert_own_uav_observations(data) -> None:
    """Every transition's root UAV observation is the one built from its sensor actions."""
    rebuilt = UAVObservation(CFG)(data.exclude("next", KEY))
    # rebuilt over the whole [B, T] batch, built by the env a step [B] at a time
    torch.testing.assert_close(rebuilt[KEY], data[KEY], rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("wrapper", list(WRAPPERS))
def test_check_env_specs(wrapper):
    check_env_specs(make(wrapper), seed=0)


def test_check_env_specs_through_truncation_and_partial_resets():
    env = TransformedEnv(ITDTEnv(CFG, batch_size=[3], seed=0), StepCounter())
    check_env_specs(env, seed=0, break_when_any_done="both")


@pytest.mark.parametrize("wrapper", list(WRAPPERS))
@pytest.mark.parametrize("policy", [None, "random", "greedy"])
def test_rollouts_carry_the_observation_of_their_own_sensor_actions(wrapper, policy):
    policy = {None: None, "random": RandomPolicy(CFG, seed=1), "greedy": GreedyPolicy(CFG)}[
        policy
    ]
    data = make(wrapper).rollout(7, policy, break_when_any_done=False)  # crosses 2 resets
    assert data["next", "truncated"].any()
    assert_own_uav_observations(data)


@pytest.mark.parametrize("wrapper", ["bare", "Compose"])
def test_collector_stores_the_observation_of_its_own_sensor_actions(wrapper):
    collector = Collector(make(wrapper), GreedyPolicy(CFG), frames_per_batch=16,
                          total_frames=32, init_random_frames=16,  # random, then greedy
                          auto_register_policy_transforms=False)
    try:
        for data in collector:
            assert data.shape == (4, 4)
            assert_own_uav_observations(data)
    finally:
        collector.shutdown()


def test_collector_without_a_policy_runs():
    # TorchRL's own RandomPolicy samples the action spec only, so it cannot build the
    # mid-slot observation: the entry is there (reset's, then carried by step_mdp), and a
    # consistent random collection passes itdt_rl.baselines.RandomPolicy instead.
    collector = Collector(make("bare"), None, frames_per_batch=8, total_frames=8,
                          auto_register_policy_transforms=False)
    try:
        (data,) = list(collector)
        assert data[KEY].shape == (4, 2, 2, CFG.uav_obs_dim)  # [B, frames / B, N, dim]
    finally:
        collector.shutdown()


def test_reset_outputs_the_observation_before_offloading():
    td = make("StepCounter").reset()
    expected = uav_observation_before_offloading(td["uav", "position"], td["uav", "frequency"],
                                                 CFG)
    torch.testing.assert_close(td[KEY], expected, rtol=1e-5, atol=1e-6)
    assert not td[KEY][..., 3:].any()  # no sensor has offloaded yet: every alpha is zero
