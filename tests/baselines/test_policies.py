"""The reference controllers: greedy by hand, the optimum against the env and the bound."""
from __future__ import annotations

import math

import pytest
import torch
from torchrl.envs.utils import step_mdp

from itdt_rl.baselines import (
    BASELINES,
    GreedyPolicy,
    RandomPolicy,
    SlotOptimumPolicy,
    UpperBoundPolicy,
    episode_upper_bound,
    make_baseline,
    upper_bound,
)
from itdt_rl.envs import ITDTConfig, ITDTEnv, UAVObservation
from itdt_rl.envs.physics import per_uav_sum


def _reward(env: ITDTEnv, td, policy) -> torch.Tensor:
    """The env's reward [B] (float64) of ``policy``'s actions in the slot of ``td``."""
    return env.step(policy(td.clone()))["next", "reward"].squeeze(-1).double()


def _hand_case():
    cfg = ITDTConfig(num_uavs=2, num_sensors=3)
    env = ITDTEnv(cfg, batch_size=[1], seed=0)
    td = env.reset()
    td["sensor", "position"] = torch.tensor([[[100.0, 100.0], [200.0, 100.0], [900.0, 900.0]]])
    td["sensor", "s_max"] = torch.tensor([[500.0, 500.0, 500.0]])
    td["sensor", "f_max"] = torch.tensor([[100.0, 100.0, 20.0]])
    td["uav", "position"] = torch.tensor([[[0.0, 0.0], [1000.0, 1000.0]]])
    td["uav", "frequency"] = torch.tensor([[100.0, 100.0]])
    return cfg, env, td


def test_greedy_hand_checked_case() -> None:
    cfg, env, td = _hand_case()
    out = GreedyPolicy(cfg)(td.clone())
    # Sensors 0 and 1 are nearest to UAV 0, sensor 2 to UAV 1: one-hot scores.
    assert out["sensor", "action"].tolist() == [[[1.0, -1.0], [1.0, -1.0], [-1.0, 1.0]]]
    # UAV 0: centroid (150, 100) is 180.3 m away -> v_max; heading atan2(100, 150) / pi.
    # UAV 1: centroid (900, 900) is 141.4 m away -> v = 141.42, a1 = 2 (141.42 - 70) / 80 - 1.
    # Weights: UAV 0 has k=2 tasks at f=100: 5 * 2 / 100 = 0.1 < 100 / 500 = 0.2 -> w = 1;
    # UAV 1 has k=1: 5 / 100 = 0.05 > 20 / 500 = 0.04 -> w = 0 (a = -1).
    expected = torch.tensor([[[0.187167, 1.0, 1.0, 1.0, -1.0],
                              [-0.75, 0.785534, -1.0, -1.0, -1.0]]])
    torch.testing.assert_close(out["uav", "action"], expected, atol=1e-5, rtol=0)
    nxt = env.step(out)["next"]
    torch.testing.assert_close(nxt["uav", "position"],
                               torch.tensor([[[124.808, 83.205], [900.0, 900.0]]]), atol=2e-3, rtol=0)
    assert nxt["sensor", "uav_index"].tolist() == [[0, 0, 1]]
    torch.testing.assert_close(nxt["sensor", "steps"], torch.tensor([[500.0, 500.0, 0.0]]))


def test_greedy_ties_and_idle_uav() -> None:
    cfg = ITDTConfig(num_uavs=2, num_sensors=1)
    td = ITDTEnv(cfg, batch_size=[2], seed=0).reset()
    td["sensor", "position"] = torch.tensor([[[100.0, 0.0]], [[100.0, 0.0]]])
    td["uav", "position"] = torch.tensor([[[0.0, 0.0], [200.0, 0.0]]] * 2)
    td["slot"] = torch.tensor([[0], [1]])
    out = GreedyPolicy(cfg)(td)
    assert out["sensor", "action"].argmax(-1).tolist() == [[0], [0]]  # tie: lowest index
    # The idle UAV 1 flies at v_min east on even slots, west on odd ones.
    assert out["uav", "action"][:, 1, :2].tolist() == [[0.0, -1.0], [1.0, -1.0]]
    # UAV 0 is 100 m from its sensor: v = 100 m/s, heading 0.
    torch.testing.assert_close(out["uav", "action"][:, 0, :2], torch.tensor([[0.0, -0.25]] * 2))


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_every_baseline_writes_a_consistent_joint_action(name: str) -> None:
    cfg = ITDTConfig(num_uavs=2, num_sensors=4, episode_length=2)
    env = ITDTEnv(cfg, batch_size=[3], seed=1)
    policy = make_baseline(name, cfg, seed=0)
    assert type(policy) is BASELINES[name]
    rollout = env.rollout(2, policy)
    assert rollout["sensor", "action"].shape == (3, 2, 4, 2)
    assert rollout["uav", "action"].shape == (3, 2, 2, 6)
    assert rollout["uav", "action"].abs().max() <= 1 and rollout["sensor", "action"].abs().max() <= 1
    rebuilt = UAVObservation(cfg)(rollout.clone())["uav", "observation"]
    torch.testing.assert_close(rollout["uav", "observation"], rebuilt)


def test_random_policy_is_seeded() -> None:
    cfg = ITDTConfig(num_uavs=2, num_sensors=3)
    td = ITDTEnv(cfg, batch_size=[2], seed=0).reset()
    a, b, c = (RandomPolicy(cfg, seed=s)(td.clone()) for s in (5, 5, 6))
    assert torch.equal(a["uav", "action"], b["uav", "action"])
    assert torch.equal(a["sensor", "action"], b["sensor", "action"])
    assert not torch.equal(a["uav", "action"], c["uav", "action"])


def test_make_baseline_unknown_name() -> None:
    with pytest.raises(ValueError, match=r"unknown baseline 'smart'.*'greedy'.*'upper_bound'"):
        make_baseline("smart", ITDTConfig())


@pytest.mark.parametrize("allocation, delay", [("clipped", "makespan"), ("clipped", "per_task"),
                                               ("normalized", "makespan"),
                                               ("normalized", "per_task")])
def test_optimum_reward_is_the_program_objective_and_dominates(allocation, delay) -> None:
    cfg = ITDTConfig(num_uavs=2, num_sensors=4, episode_length=3, allocation=allocation,
                     delay=delay)
    env = ITDTEnv(cfg, batch_size=[3], seed=7)
    optimum, greedy = SlotOptimumPolicy(cfg), GreedyPolicy(cfg)
    td = env.reset()
    for slot in range(2):
        out = env.step(optimum(td.clone()))
        assert optimum.statuses[-3:] == ["optimal"] * 3
        objective = torch.tensor([sol.objective for sol in optimum.solutions], dtype=torch.float64)
        reward = out["next", "reward"].squeeze(-1).double()
        torch.testing.assert_close(reward, objective, rtol=1e-4, atol=1e-3)
        bound = upper_bound(td, cfg)
        tol = 1e-6 * objective.abs().max()
        assert (bound >= objective - tol).all()
        assert (objective >= _reward(env, td, greedy) - tol).all()
        assert (objective >= _reward(env, td, RandomPolicy(cfg, seed=slot)) - tol).all()
        td = step_mdp(out)


def test_program_actions_meet_c1_and_c3() -> None:
    # A budget of 700 steps per UAV binds (S^max in [400, 600], fast UAVs want them all).
    cfg = ITDTConfig(num_uavs=2, num_sensors=4, uav_step_budget=700.0,
                     uav_frequency=(400.0, 400.0))
    env = ITDTEnv(cfg, batch_size=[4], seed=3)
    td = env.reset()
    policy = SlotOptimumPolicy(cfg)
    nxt = env.step(policy(td.clone()))["next"]
    index, steps = nxt["sensor", "uav_index"], nxt["sensor", "steps"]
    expected = torch.stack([torch.as_tensor(sol.uav_index) for sol in policy.solutions])
    assert torch.equal(index, expected)  # C1: every task on exactly the program's UAV
    used = per_uav_sum(steps, index, cfg.num_uavs)
    assert (used <= cfg.uav_step_budget * (1 + 1e-5)).all()  # C3
    assert (used.max(-1).values > 0.99 * cfg.uav_step_budget).all()  # it binds
    assert ((steps >= 0) & (steps <= td["sensor", "s_max"] * (1 + 1e-6))).all()
    objective = torch.tensor([sol.objective for sol in policy.solutions], dtype=torch.float64)
    torch.testing.assert_close(nxt["reward"].squeeze(-1).double(), objective, rtol=1e-4, atol=1e-3)
    assert (objective >= _reward(env, td, GreedyPolicy(cfg)) - 1e-6).all()


def test_upper_bound_ignores_uav_positions_and_bounds_episodes() -> None:
    cfg = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=3)
    td = ITDTEnv(cfg, batch_size=[2], seed=4).reset()
    moved = td.clone()
    moved["uav", "position"] = torch.rand(2, 2, 2) * cfg.area_size
    torch.testing.assert_close(upper_bound(td, cfg), upper_bound(moved, cfg))

    def episode_returns(policy):
        env = ITDTEnv(cfg, batch_size=[2], seed=9)
        rollout = env.rollout(3, policy, break_when_any_done=False)
        return rollout, rollout["next", "reward"].squeeze(-1).double().sum(-1)

    bound_rollout, _ = episode_returns(UpperBoundPolicy(cfg))
    bound = episode_upper_bound(bound_rollout, cfg)
    for policy in (SlotOptimumPolicy(cfg), GreedyPolicy(cfg), RandomPolicy(cfg, seed=0)):
        rollout, returns = episode_returns(policy)
        assert (bound >= returns - 1e-6 * bound.abs()).all(), type(policy).__name__
        # The bound of any policy's rollout of the same episodes is the same.
        torch.testing.assert_close(episode_upper_bound(rollout, cfg), bound, rtol=1e-6, atol=1e-3)
    assert all(math.isfinite(v) for v in bound.tolist())
