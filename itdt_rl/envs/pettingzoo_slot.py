"""The ITDT slot behind the PettingZoo forms (:mod:`itdt_rl.envs.pettingzoo`): one
:class:`~itdt_rl.envs.ITDTEnv` (batch of 1) stepped in the slot's two stages (the
sensors offload, then the UAVs act), the replay of a batched evaluation episode, and
the per-agent infos of a slot's outcome."""
from __future__ import annotations

import functools
import warnings
from collections.abc import Mapping

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import step_mdp

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.itdt_env import ITDTEnv
from itdt_rl.envs.observation import (
    STATE_KEYS,
    sensor_observation,
    uav_observation_before_offloading,
)
from itdt_rl.envs.physics import offloading_decision

SENSOR, UAV = "sensor", "uav"
_COMMON_INFO = ("utility", "reward", "fidelity", "delay", "penalty")
_SENSOR_INFO = {"task_fidelity": "fidelity", "task_delay": "delay",
                "task_penalty": "penalty", "uav_index": "uav_index"}
_UAV_INFO = {"reward_share": "reward_share", "makespan": "makespan"}
#: The option keys of ``reset(options=...)``.
RESET_OPTIONS = ("episode", "episodes")


def agent_names(config: ITDTConfig) -> list[str]:
    """The agents of the task: the sensors, then the UAVs (their order of play).

    Examples:
        >>> agent_names(ITDTConfig(num_uavs=2, num_sensors=3))
        ['sensor_0', 'sensor_1', 'sensor_2', 'uav_0', 'uav_1']
    """
    return ([f"{SENSOR}_{r}" for r in range(config.num_sensors)]
            + [f"{UAV}_{n}" for n in range(config.num_uavs)])


@functools.lru_cache(maxsize=4096)
def group_index(agent: str) -> tuple[str, int]:
    group, _, index = agent.rpartition("_")
    return group, int(index)



@functools.lru_cache(maxsize=8)
def _batched_episodes(config: ITDTConfig, seed: int, episodes: int) -> TensorDictBase:
    """The random draws of the ``episodes`` episodes of ``ITDTEnv(batch_size=[episodes],
    seed=seed)``'s first reset: the state at reset and the data sizes of every slot,
    ``[episodes, T + 1]`` (they do not depend on the actions, so any actions do)."""
    env = ITDTEnv(config, batch_size=[episodes], seed=seed)
    td = env.reset()
    frames = [td.select(*STATE_KEYS.values())]
    for _ in range(config.episode_length):
        td = step_mdp(env.step(env.rand_action(td)))
        frames.append(td.select(*STATE_KEYS.values()))
    return torch.stack(frames, dim=1)


class Slot:
    """The ITDT slot behind both APIs: one ``ITDTEnv`` (batch of 1) and its tensordict.

    Examples:
        >>> slot = Slot(ITDTConfig(num_uavs=2, num_sensors=3))
        >>> slot.reset(seed=0, options=None)
        >>> slot.observations("sensor").shape, slot.slot, slot.over
        ((3, 13), 0, False)
    """

    def __init__(self, config: ITDTConfig | None) -> None:
        self.env = ITDTEnv(config, batch_size=[1])
        self.config = self.env.config
        self.td: TensorDictBase | None = None
        self.replay: TensorDictBase | None = None  # [T + 1] draws of a batched episode
        self.uav_index: torch.Tensor | None = None  # n(r) of the slot, once offloaded
        self.outcome: dict[str, dict] | None = None

    # ------------------------------------------------------------------ episodes
    def reset(self, seed: int | None, options: Mapping | None) -> None:
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            warnings.warn(f"reset: ignoring unknown options {unknown} (known: {RESET_OPTIONS})",
                          stacklevel=3)
        episode, episodes = options.get("episode"), options.get("episodes")
        replay = None  # everything is checked before the env changes
        if episode is not None or episodes is not None:
            replay = self._replay(seed, episode, episodes)
        elif seed is not None:
            self.env.set_seed(_check_seed(seed))
        self.replay = replay
        self.td = self.env.reset()
        if self.replay is not None:
            self._overwrite_draws(0)
        self.outcome = None

    def _replay(self, seed, episode, episodes) -> TensorDictBase:
        if seed is None:
            raise ValueError("reset(options={'episode': ...}) needs the episodes' seed: "
                             "reset(seed=..., options=...)")
        for name, value in (("episodes", episodes), ("episode", episode)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise TypeError(f"reset option {name!r} must be an integer, got {value!r}")
        if episodes <= 0 or not 0 <= episode < episodes:
            raise ValueError(f"reset options need 0 <= episode < episodes, got episode="
                             f"{episode!r}, episodes={episodes!r}")
        return _batched_episodes(self.config, _check_seed(seed), int(episodes))[int(episode)]

    def _overwrite_draws(self, slot: int) -> None:
        """Puts the replayed episode's draws of ``slot`` in place of the env's own."""
        frame = self.replay[slot]
        keys = list(STATE_KEYS.values()) if slot == 0 else [(SENSOR, "data_size")]
        for key in keys:
            self.td.set(key, frame.get(key).unsqueeze(0).clone())
        state = {name: self.td.get(key) for name, key in STATE_KEYS.items()}
        self.td.set((SENSOR, "observation"), sensor_observation(config=self.config, **state))
        if slot == 0:
            self.td.set((UAV, "observation"), uav_observation_before_offloading(
                state["uav_position"], state["frequency"], self.config))

    @property
    def slot(self) -> int:
        return int(self.td.get("slot"))

    @property
    def over(self) -> bool:
        return self.td is not None and self.slot >= self.config.episode_length

    # ------------------------------------------------------------------ the two stages
    def observations(self, group: str) -> np.ndarray:
        """``[agents, dim]`` float32, a fresh array (the env never writes into it)."""
        return self.td.get((group, "observation"))[0].numpy().copy()

    def offload(self, sensor_action: np.ndarray) -> None:
        """Stage 1: the sensors' scores; the UAV observation is rebuilt from them."""
        self.td.set((SENSOR, "action"), torch.as_tensor(sensor_action).unsqueeze(0))
        self.uav_index = offloading_decision(self.td.get((SENSOR, "action")))
        self.env.uav_observation(self.td, uav_index=self.uav_index)
        self.outcome = None  # the slot is not evaluated yet

    def finish(self, uav_action: np.ndarray) -> None:
        """Stage 2: the UAVs' actions; the slot is evaluated and the next one starts."""
        self.td.set((UAV, "action"), torch.as_tensor(uav_action).unsqueeze(0))
        nxt = self.env.step(self.td).get("next")
        self.outcome = _outcome(nxt)
        self.td = step_mdp(self.td.set("next", nxt), exclude_action=True)
        if self.replay is not None:  # the last observation too (frame T)
            self._overwrite_draws(self.slot)

    def state_tensordict(self) -> TensorDictBase:
        """A copy of the current slot's ``ITDTEnv`` tensordict (batch of 1)."""
        return self.td.clone()

    def global_state(self, stage: int) -> np.ndarray:
        """The normalized sensor features ``[R, 5]``, UAV features ``[N, 3]``, the slot's
        offloading one-hot ``[R, N]`` (zeros before the sensors chose) and the stage."""
        r, n = self.config.num_sensors, self.config.num_uavs
        sensor = self.td.get((SENSOR, "observation"))[0, :, :5]
        uav = self.td.get((UAV, "observation"))[0, :, :3]
        chosen = torch.zeros(r, n)
        if stage == 1:
            chosen[torch.arange(r), self.uav_index[0]] = 1.0
        return torch.cat((sensor.flatten(), uav.flatten(), chosen.flatten(),
                          torch.tensor([float(stage)]))).numpy()

    def infos(self, agents: list[str]) -> dict[str, dict]:
        outcome = self.outcome or _zero_outcome(self.config)
        values = {group: {k: outcome[group][v].tolist() for k, v in names.items()}
                  for group, names in ((SENSOR, _SENSOR_INFO), (UAV, _UAV_INFO))}
        out = {}
        for agent in agents:
            group, i = group_index(agent)
            out[agent] = {**outcome["common"], **{k: v[i] for k, v in values[group].items()}}
        return out


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an integer or None, got {seed!r}")
    return int(seed)


def _outcome(nxt: TensorDictBase) -> dict:
    sensor = {k: nxt.get((SENSOR, k))[0] for k in ("fidelity", "delay", "penalty", "uav_index")}
    uav = {k: nxt.get((UAV, k))[0] for k in ("reward_share", "makespan")}
    common = {"utility": nxt.get("utility").item(), "reward": nxt.get("reward").item(),
              "fidelity": sensor["fidelity"].mean().item(),
              "delay": sensor["delay"].mean().item(),
              "penalty": sensor["penalty"].sum().item()}
    return {"common": common, SENSOR: sensor, UAV: uav}


def _zero_outcome(config: ITDTConfig) -> dict:
    r, n = config.num_sensors, config.num_uavs
    sensor = {k: torch.zeros(r) for k in ("fidelity", "delay", "penalty")}
    sensor["uav_index"] = torch.zeros(r, dtype=torch.int64)
    return {"common": dict.fromkeys(_COMMON_INFO, 0.0), SENSOR: sensor,
            UAV: {k: torch.zeros(n) for k in _UAV_INFO.values()}}
