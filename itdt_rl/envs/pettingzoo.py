"""The ITDT task in PettingZoo's multi-agent API (``pip install itdt_rl[pettingzoo]``).

Agents ``sensor_0 .. sensor_{R-1}`` and ``uav_0 .. uav_{N-1}``. One slot of the task has
two stages: the sensors choose a UAV, then the UAVs, seeing the tasks offloaded to them
in that slot, choose heading, speed and step weights. Two forms keep both stages:

- :class:`ITDTAECEnv`, PettingZoo's AEC API: the sensors act in turn, then the UAVs;
  each agent acts once per slot and sees exactly what it sees in :class:`ITDTEnv`.
- :class:`ITDTParallelEnv`, a ``ParallelEnv`` that makes the two stages two steps: every
  agent acts at every step, only the sensors' actions count on the first (offloading)
  step and only the UAVs' on the second (the slot's end, where the reward comes). Each
  observation carries the stage as its last entry (0: offloading, 1: UAVs).
  What it costs: two steps per slot (a discount of gamma per slot is gamma^(1/2) per
  step), half of each step's actions ignored, and one observation feature more.

Both wrap one :class:`~itdt_rl.envs.ITDTEnv` (batch of 1), so the slot is computed by
the same code: the same seed and the same actions give the same observations and
rewards. ``reset(seed=s)`` starts episode 0 of seed ``s`` (the first episode of
``ITDTEnv(seed=s)``); ``reset()`` the next one. ``reset(seed=s, options={"episode": i,
"episodes": E})`` replays episode i of the E episodes that
:func:`itdt_rl.metrics.evaluate_policy` runs with that seed (its environment is batched,
so its episode i is not the batch-1 episode of any seed): the 16 scoring episodes of
``python -m itdt_rl.evaluate`` are ``seed=12345, episodes=16``. The episode's random
draws do not depend on the actions, so they are drawn once by that batched environment.

Every agent receives the shared team reward r_t; episodes are truncated (never
terminated) after ``episode_length`` slots. ``infos`` carry, for every agent, the slot's
``utility`` (U_t), ``reward`` (r_t), mean task ``fidelity`` and ``delay`` and summed
``penalty``; for a sensor its own task's ``task_fidelity``, ``task_delay``,
``task_penalty`` and ``uav_index``; for a UAV its ``reward_share`` and ``makespan``
(zeros before a slot's end). Actions outside [-1, 1] are clipped, as in ``ITDTEnv``.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from tensordict import TensorDictBase

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.pettingzoo_slot import (
    SENSOR,
    UAV,
    Slot,
    agent_names,
    group_index,
)


def _box(spec) -> spaces.Box:
    """The Gymnasium Box of one agent's entry of a TorchRL spec ``[1, agents, dim]``."""
    low, high = spec.space.low[0, 0], spec.space.high[0, 0]
    return spaces.Box(low.numpy(), high.numpy(), dtype=np.float32)


class _Agents:
    """Names, spaces and action checks shared by both APIs."""

    def _setup(self, config: ITDTConfig | None, stage_feature: bool) -> None:
        self._slots = Slot(config)
        self.config = self._slots.config
        self.possible_agents = agent_names(self.config)
        self.agents: list[str] = []
        self._groups = {SENSOR: self.possible_agents[: self.config.num_sensors],
                        UAV: self.possible_agents[self.config.num_sensors:]}
        env = self._slots.env
        obs = {SENSOR: _box(env.observation_spec[SENSOR, "observation"]),
               UAV: _box(env.state_spec[UAV, "observation"])}
        if stage_feature:
            obs = {g: spaces.Box(np.append(b.low, 0.0).astype(np.float32),
                                 np.append(b.high, 1.0).astype(np.float32), dtype=np.float32)
                   for g, b in obs.items()}
        act = {SENSOR: _box(env.action_spec[SENSOR, "action"]),
               UAV: _box(env.action_spec[UAV, "action"])}
        self.observation_spaces = {a: obs[group_index(a)[0]] for a in self.possible_agents}
        self.action_spaces = {a: act[group_index(a)[0]] for a in self.possible_agents}

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[self._known(agent)]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[self._known(agent)]

    def _known(self, agent) -> str:
        if agent not in self.action_spaces:
            raise KeyError(f"unknown agent {agent!r}; the agents are sensor_0..sensor_"
                           f"{self.config.num_sensors - 1} and uav_0..uav_{self.config.num_uavs - 1}")
        return agent

    def _check_action(self, agent: str, action) -> np.ndarray:
        """The action as float32, or a ValueError naming the agent (nothing is changed)."""
        space = self.action_space(agent)
        try:
            value = np.asarray(action, dtype=np.float32)
        except (TypeError, ValueError) as error:
            raise TypeError(f"action of agent {agent!r} is not an array of numbers: "
                             f"{action!r}") from error
        if value.shape != space.shape:
            raise ValueError(f"action of agent {agent!r} has shape {value.shape}, expected "
                             f"{space.shape}")
        if not np.isfinite(value).all():
            raise ValueError(f"action of agent {agent!r} is not finite at index "
                             f"{np.flatnonzero(~np.isfinite(value)).tolist()}: {value.tolist()}")
        return value

    def _check_not_over(self) -> None:
        if self._slots.td is None:
            raise RuntimeError("step before reset: call reset() first")
        if self._slots.over or not self.agents:
            raise RuntimeError(f"step after the episode ended (slot {self._slots.slot} of "
                               f"{self.config.episode_length}): call reset()")

    def state_tensordict(self) -> TensorDictBase:
        """The current slot as an ``ITDTEnv`` tensordict (batch of 1), a copy.

        The references (:mod:`itdt_rl.baselines`) and this library's joint policies read
        it and write ``("sensor", "action")`` and ``("uav", "action")``:
        :func:`tensordict_actions` splits those into the agents' actions.
        """
        return self._slots.state_tensordict()


def tensordict_actions(td: TensorDictBase) -> dict[str, np.ndarray]:
    """The agents' actions from a joint policy's output (batch of 1).

    Examples:
        >>> from itdt_rl.baselines import GreedyPolicy
        >>> env = ITDTParallelEnv(ITDTConfig(num_uavs=2, num_sensors=3))
        >>> _ = env.reset(seed=0)
        >>> actions = tensordict_actions(GreedyPolicy(env.config)(env.state_tensordict()))
        >>> sorted(actions) == sorted(env.agents), actions["uav_1"].shape
        (True, (5,))
    """
    out = {}
    for group in (SENSOR, UAV):
        for i, row in enumerate(td.get((group, "action"))[0].detach().cpu().numpy()):
            out[f"{group}_{i}"] = row
    return out


class ITDTParallelEnv(_Agents, ParallelEnv):
    """The ITDT task as a PettingZoo ``ParallelEnv``: two steps per slot (see the module).

    Args:
        config: the environment config (default: the spec's defaults).

    Examples:
        >>> env = ITDTParallelEnv(ITDTConfig(num_uavs=2, num_sensors=3, episode_length=2))
        >>> obs, infos = env.reset(seed=0)
        >>> obs["uav_0"].shape, float(obs["uav_0"][-1])  # 3 + 7R features and the stage
        ((25,), 0.0)
        >>> steps = 0
        >>> while env.agents:
        ...     actions = {a: env.action_space(a).sample() for a in env.agents}
        ...     obs, rewards, terminations, truncations, infos = env.step(actions)
        ...     steps += 1
        >>> steps, truncations["sensor_0"], rewards["uav_1"] == infos["uav_1"]["reward"]
        (4, True, True)
    """

    metadata: ClassVar[dict] = {"name": "itdt_parallel_v0", "render_modes": []}

    def __init__(self, config: ITDTConfig | None = None) -> None:
        self._setup(config, stage_feature=True)
        self.render_mode = None
        self._stage = 0
        r, n = self.config.num_sensors, self.config.num_uavs
        self.state_space = spaces.Box(0.0, 1.0, (5 * r + 3 * n + r * n + 1,), np.float32)

    @property
    def stage(self) -> int:
        """The stage of the next step: 0 (the sensors offload) or 1 (the UAVs act)."""
        return self._stage

    def state(self) -> np.ndarray:
        """The global state, for centralized critics (``state_space``): the normalized
        features of every sensor ``[R, 5]`` and UAV ``[N, 3]``, the slot's offloading
        one-hot ``[R, N]`` (zeros at the offloading step) and the stage."""
        return self._slots.global_state(self._stage)

    def reset(self, seed: int | None = None, options: dict | None = None):
        self._slots.reset(seed, options)
        self.agents, self._stage = list(self.possible_agents), 0
        return self._observations(), self._slots.infos(self.agents)

    def _observations(self) -> dict[str, np.ndarray]:
        out = {}
        for group, agents in self._groups.items():
            obs = np.concatenate((self._slots.observations(group),
                                  np.full((len(agents), 1), self._stage, np.float32)), axis=1)
            out.update(zip(agents, obs))
        return out

    def step(self, actions: Mapping[str, np.ndarray]):
        self._check_not_over()
        if not isinstance(actions, Mapping):
            raise TypeError(f"actions must be a dict agent -> action, got {type(actions)}")
        for agent in actions:
            self._known(agent)
        acting = self._groups[SENSOR if self._stage == 0 else UAV]
        missing = [a for a in acting if a not in actions]
        if missing:
            raise ValueError(f"no action for agents {missing} (stage {self._stage}: the "
                             f"{'sensors' if self._stage == 0 else 'UAVs'} act)")
        checked = {a: self._check_action(a, v) for a, v in actions.items()}
        joint = np.stack([checked[a] for a in acting])
        reward, over = 0.0, False
        if self._stage == 0:
            self._slots.offload(joint)
            self._stage, infos = 1, self._slots.infos(self.agents)
        else:
            self._slots.finish(joint)
            reward, over = self._slots.outcome["common"]["reward"], self._slots.over
            infos, self._stage = self._slots.infos(self.agents), 0
        obs = self._observations()
        agents = self.agents
        rewards = dict.fromkeys(agents, reward)
        terminations = dict.fromkeys(agents, False)
        truncations = dict.fromkeys(agents, over)
        if over:
            self.agents = []
        return obs, rewards, terminations, truncations, infos


class ITDTAECEnv(_Agents, AECEnv):
    """The ITDT task in PettingZoo's AEC API: the sensors in turn, then the UAVs.

    A UAV observes the slot's offloaded tasks once every sensor has acted (before that,
    ``observe`` gives its observation before offloading, with every task entry zero).
    The team reward r_t goes to every agent when the last UAV has acted.

    Args:
        config: the environment config (default: the spec's defaults).

    Examples:
        >>> env = ITDTAECEnv(ITDTConfig(num_uavs=2, num_sensors=3, episode_length=2))
        >>> env.reset(seed=0)
        >>> turns = []
        >>> for agent in env.agent_iter():
        ...     observation, reward, termination, truncation, info = env.last()
        ...     done = termination or truncation
        ...     env.step(None if done else env.action_space(agent).sample())
        ...     turns.append(agent)
        >>> turns[:6]
        ['sensor_0', 'sensor_1', 'sensor_2', 'uav_0', 'uav_1', 'sensor_0']
        >>> len(turns)  # 2 slots of 5 agents, then each agent's last turn after truncation
        15
    """

    metadata: ClassVar[dict] = {"name": "itdt_aec_v0", "render_modes": [], "is_parallelizable": False}

    def __init__(self, config: ITDTConfig | None = None) -> None:
        super().__init__()
        self._setup(config, stage_feature=False)
        self.render_mode = None

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        self._slots.reset(seed, options)
        self.agents = list(self.possible_agents)
        self.rewards = dict.fromkeys(self.agents, 0.0)
        self._cumulative_rewards = dict.fromkeys(self.agents, 0.0)
        self.terminations = dict.fromkeys(self.agents, False)
        self.truncations = dict.fromkeys(self.agents, False)
        self.infos = self._slots.infos(self.agents)
        self._sensor_action = np.zeros((self.config.num_sensors, self.config.num_uavs),
                                       np.float32)
        self._uav_action = np.zeros((self.config.num_uavs, self.config.uav_action_dim),
                                    np.float32)
        self._refresh_observations()
        self.agent_selection = self.agents[0]

    def _refresh_observations(self) -> None:
        self._obs = {}
        for group, agents in self._groups.items():
            self._obs.update(zip(agents, self._slots.observations(group)))

    def observe(self, agent: str) -> np.ndarray:
        return self._obs[self._known(agent)]

    def step(self, action) -> None:
        agent = self.agent_selection
        if self.agents and (self.terminations[agent] or self.truncations[agent]):
            if action is not None:
                raise ValueError(f"agent {agent!r} is done: its step takes action None, "
                                 f"got {action!r}")
            self._was_dead_step(action)
            return
        self._check_not_over()
        value = self._check_action(agent, action)
        group, i = group_index(agent)
        self._cumulative_rewards[agent] = 0.0
        self.rewards = dict.fromkeys(self.agents, 0.0)
        if group == SENSOR:
            self._sensor_action[i] = value
            if i == self.config.num_sensors - 1:  # the last sensor: the UAVs observe
                self._slots.offload(self._sensor_action.copy())
                self._obs.update(zip(self._groups[UAV], self._slots.observations(UAV)))
        else:
            self._uav_action[i] = value
            if i == self.config.num_uavs - 1:  # the last UAV: the slot is evaluated
                self._end_slot()
        position = self.possible_agents.index(agent)
        self.agent_selection = self.possible_agents[(position + 1) % len(self.possible_agents)]
        self._accumulate_rewards()

    def _end_slot(self) -> None:
        self._slots.finish(self._uav_action.copy())
        reward = self._slots.outcome["common"]["reward"]
        self.rewards = dict.fromkeys(self.agents, reward)
        self.infos = self._slots.infos(self.agents)
        over = self._slots.over
        self.truncations = dict.fromkeys(self.agents, over)
        self._refresh_observations()
