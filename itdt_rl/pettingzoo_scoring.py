"""Scores a policy of the PettingZoo form on the scoring episodes of ``itdt_rl.evaluate``.

:func:`score_parallel` runs the episodes that :func:`itdt_rl.metrics.evaluate_policy`
runs (``seed``, ``episodes``; by default the 16 scoring episodes) through
:class:`~itdt_rl.envs.pettingzoo.ITDTParallelEnv`, one episode after another, so a peer
library's policy, which sees the agents' observations only, is scored on the same
situations as this library's policies. :class:`JointPolicyActor` lets a TensorDict joint
policy (a reference of :mod:`itdt_rl.baselines`, a trained joint policy) drive it.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
from tensordict.nn import TensorDictModuleBase

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.pettingzoo import ITDTParallelEnv, tensordict_actions
from itdt_rl.evaluate import summarize
from itdt_rl.metrics import SCORING_SEED, ScoringConfig

#: ``actor(env, observations) -> actions``: the actions of the agents for the env's stage.
Actor = Callable[[ITDTParallelEnv, dict], dict]


class JointPolicyActor:
    """A TensorDict joint policy as an :data:`Actor` of :class:`ITDTParallelEnv`.

    The policy reads the slot's state (``env.state_tensordict()``) at the offloading
    step and writes both groups' actions; the UAV step reuses that slot's UAV actions,
    so the policy runs (an optimum solves) once per slot.

    Args:
        policy: a module writing ``("sensor", "action")`` and ``("uav", "action")``.

    Examples:
        >>> from itdt_rl.baselines import GreedyPolicy
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=3)
        >>> score = score_parallel(JointPolicyActor(GreedyPolicy(cfg)), cfg, episodes=2, seed=0)
        >>> len(score["episodes"]), sorted(score["episodes"][0])
        (2, ['episode', 'return', 'utility'])
    """

    def __init__(self, policy: TensorDictModuleBase) -> None:
        self.policy = policy
        self._actions: dict | None = None

    def __call__(self, env: ITDTParallelEnv, observations: dict) -> dict:
        if env.stage == 0:
            self._actions = tensordict_actions(self.policy(env.state_tensordict()))
        return self._actions


def score_parallel(actor: Actor, config: ITDTConfig | None = None, *,
                   episodes: int = ScoringConfig.episodes, seed: int = SCORING_SEED) -> dict:
    """The utility per slot and the return of ``actor`` on the seeded episodes.

    Returns:
        ``episodes``: one row per episode (``utility`` per slot, ``return``), and the
        summary of :func:`itdt_rl.evaluate.summarize` (``utility_mean``,
        ``utility_ci95``, ``return_mean`` ...), the same statistics as
        ``python -m itdt_rl.evaluate``'s ``summary.json``.

    Examples:
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=3)
        >>> def still(env, observations):  # every score 0: sensor r picks UAV 0
        ...     return {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}
        >>> score = score_parallel(still, cfg, episodes=3, seed=0)
        >>> len(score["episodes"]), score["utility_ci95"] > 0
        (3, True)
    """
    env = ITDTParallelEnv(config)
    rows = []
    for episode in range(episodes):
        observations, _ = env.reset(seed=seed, options={"episode": episode, "episodes": episodes})
        utilities, rewards = [], []
        while env.agents:
            slot_ends = env.stage == 1
            observations, _, _, _, infos = env.step(actor(env, observations))
            if slot_ends:
                any_agent = next(iter(infos.values()))
                utilities.append(any_agent["utility"])
                rewards.append(any_agent["reward"])
        rows.append({"episode": episode, "utility": float(np.mean(utilities)),
                     "return": float(np.sum(rewards))})
    return {"episodes": rows, **summarize(rows)}
