"""State-value networks for the on-policy learners: centralized (MAPPO) or local (IPPO).

:class:`PooledValue` is the pooled critic's structure (:mod:`itdt_rl.modules.pooled_critic`)
without the actions: every (sensor r, UAV n) pair is encoded from the sensor's own
features and UAV n's block of its observation, ``h_rn = enc(own_r, pair_rn, uav_n)``; the
pairs are pooled per UAV through a learned soft assignment, ``w_rn = softmax_n(s(h_rn))``
(where the critic uses the offloading actually chosen, a state value has only the
policy's expected one), ``pool_n = sum_r w_rn h_rn / (R / N)``; a head per UAV gives
``v_n = head(pool_n, x_n, y_n, f_n)`` and the state's value is ``V = sum_n v_n``; the
per-UAV values ``v_n`` are written too, the value of each UAV's own return of reward
shares (the on-policy learners' ``reward=per_uav``). It reads
the sensor observations alone, which hold every sensor's and every UAV's features: the
whole state, so it is centralized, for any R and N.
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule
from torch import Tensor, nn
from torchrl.modules import MLP, MultiAgentMLP

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.modules.actors import ACTIVATION, activation_class, group_dims
from itdt_rl.modules.critics import CRITIC_CELLS
from itdt_rl.modules.entities import (
    SENSOR_OWN,
    UAV_OWN,
    PairEncoder,
    own_slot_encodings,
    split_sensor_observation,
    split_uav_blocks,
    split_uav_observation,
)

#: Where a centralized value writes its per-UAV terms (one head per UAV).
PER_UAV_VALUE = ("uav", "state_value")
#: Where the UAVs' baseline of their own tasks writes (:class:`OwnTasksValue`).
OWN_TASKS_VALUE = ("uav", "own_tasks_value")


class PooledValue(nn.Module):
    """``(V(s) [*, 1], v_n(s) [*, N, 1])``: the state's value and its per-UAV terms,
    from sensor-UAV pair encodings pooled per UAV (see the module).

    Args:
        num_uavs: N.
        uav_features: the length of one UAV block of the sensor observation.
        pair_cells: hidden sizes of the pair encoder.
        head_cells: hidden sizes of the per-UAV value head.
        activation_class: the hidden activation.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> value = PooledValue(num_uavs=2, uav_features=4, pair_cells=[8], head_cells=[8],
        ...                     activation_class=nn.ReLU)
        >>> obs = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[6],
        ...               seed=0).reset()["sensor", "observation"]
        >>> total, per_uav = value(obs)
        >>> total.shape, per_uav.shape
        (torch.Size([6, 1]), torch.Size([6, 2, 1]))
        >>> torch.allclose(per_uav.sum(-2), total)
        True
        >>> swapped = obs[:, [2, 0, 1]]   # the sensors' order does not matter
        >>> torch.allclose(value(swapped)[0], total, atol=1e-6)
        True
    """

    def __init__(self, num_uavs: int, uav_features: int, pair_cells: Sequence[int],
                 head_cells: Sequence[int], activation_class: type[nn.Module]) -> None:
        super().__init__()
        if uav_features < UAV_OWN:
            raise ValueError(f"uav_features must be at least {UAV_OWN}, got {uav_features!r}")
        self.num_uavs = num_uavs
        parts = [SENSOR_OWN, UAV_OWN] + ([uav_features - UAV_OWN] if uav_features > UAV_OWN else [])
        self.pair_encoder = PairEncoder(parts, pair_cells, activation_class)
        width = self.pair_encoder.out_features
        self.assignment = nn.Linear(width, 1)
        self.head = MLP(in_features=width + UAV_OWN, out_features=1,
                        num_cells=list(head_cells), activation_class=activation_class)

    def forward(self, sensor_observation: Tensor) -> tuple[Tensor, Tensor]:
        own, uavs = split_sensor_observation(sensor_observation, self.num_uavs)
        uav_own, pair = split_uav_blocks(uavs)  # [*, 1, N, 3], [*, R, N, per - 3]
        parts = [own.unsqueeze(-2), uav_own] + ([pair] if pair.shape[-1] else [])
        pairs = self.pair_encoder(*parts)  # [*, R, N, H]
        weight = torch.softmax(self.assignment(pairs), dim=-2)  # over the UAVs
        share = own.shape[-2] / self.num_uavs
        pooled = (weight * pairs).sum(-3) / share  # [*, N, H]
        per_uav = self.head(torch.cat([pooled, uav_own.squeeze(-3)], -1))  # [*, N, 1]
        return per_uav.sum(-2), per_uav


class OwnTasksValue(nn.Module):
    """``b_n(o_n)`` ``[*, N, 1]``: a value of UAV n's own observation, built after the
    sensors' choices: its own features and the encodings of the sensors that offloaded
    to it, pooled, ``b_n = head(own_n, sum_r alpha_n,r e_r / (R / N))`` with ``e_r =
    enc(own_n, slot_r)`` (:func:`~itdt_rl.modules.entities.own_slot_encodings`), the
    structure of :class:`~itdt_rl.modules.set_actors.PerSensorStepActor`'s flight head.

    What it is for: the on-policy learners' baseline of a UAV's share of its slot's
    reward (``algo.objective.weights_advantage=slot``). Given the UAV's observation the
    share is a function of the UAV's own step weights alone (its tasks, their data and
    its position are observed; the other agents' actions do not enter it, and its flight
    acts from the next slot on), so the share minus this baseline credits the weights
    with nothing but their own effect.

    Args:
        num_sensors: R.
        num_uavs: N (for the scale of the pooled load).
        sensor_features: the length of one sensor block of the UAV observation.
        pair_cells: hidden sizes of the slot encoder.
        head_cells: hidden sizes of the head.
        activation_class: the hidden activation.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.envs.observation import UAVObservation
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> td = ITDTEnv(cfg, batch_size=[4], seed=0).reset()
        >>> td["sensor", "action"] = torch.rand(4, 3, 2)
        >>> obs = UAVObservation(cfg)(td)["uav", "observation"]
        >>> value = OwnTasksValue(3, 2, sensor_features=7, pair_cells=[8], head_cells=[8],
        ...                       activation_class=nn.ReLU)
        >>> value(obs).shape
        torch.Size([4, 2, 1])
        >>> fewer = obs.clone()   # sensor 0's task taken from UAV 0: UAV 1's value stays
        >>> fewer[:, 0, 3:10] = 0.0
        >>> torch.allclose(value(fewer)[:, 1], value(obs)[:, 1])
        True
    """

    def __init__(self, num_sensors: int, num_uavs: int, sensor_features: int,
                 pair_cells: Sequence[int], head_cells: Sequence[int],
                 activation_class: type[nn.Module]) -> None:
        super().__init__()
        self.num_sensors, self.share = num_sensors, num_sensors / num_uavs
        self.encoder = PairEncoder([UAV_OWN, sensor_features], pair_cells, activation_class)
        self.head = MLP(in_features=UAV_OWN + self.encoder.out_features, out_features=1,
                        num_cells=list(head_cells), activation_class=activation_class)

    def forward(self, observation: Tensor) -> Tensor:
        own, slots = split_uav_observation(observation, self.num_sensors)
        alpha, encoded = own_slot_encodings(self.encoder, own, slots)
        return self.head(torch.cat([own, alpha @ encoded / self.share], -1))


def make_own_tasks_value(config: ITDTConfig, *, pair_cells: Sequence[int] = (16,),
                         head_cells: Sequence[int] = CRITIC_CELLS,
                         activation: str = ACTIVATION) -> TensorDictModule:
    """An :class:`OwnTasksValue` for ``config`` reading ``("uav", "observation")`` and
    writing :data:`OWN_TASKS_VALUE` ``[*, N, 1]``.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> from itdt_rl.envs.observation import UAVObservation
        >>> config = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> td = ITDTEnv(config, batch_size=[4], seed=0).reset()
        >>> td["sensor", "action"] = torch.rand(4, 3, 2)
        >>> td = make_own_tasks_value(config, pair_cells=[8])(UAVObservation(config)(td))
        >>> td[OWN_TASKS_VALUE].shape
        torch.Size([4, 2, 1])
    """
    sensor_features = (config.uav_obs_dim - UAV_OWN) // config.num_sensors
    value = OwnTasksValue(config.num_sensors, config.num_uavs, sensor_features, pair_cells,
                          head_cells, activation_class(activation))
    return TensorDictModule(value, in_keys=[("uav", "observation")], out_keys=[OWN_TASKS_VALUE])


def make_pooled_value(config: ITDTConfig, *, pair_cells: Sequence[int] = (16,),
                      head_cells: Sequence[int] = CRITIC_CELLS,
                      activation: str = ACTIVATION) -> TensorDictModule:
    """MAPPO's centralized value by default: a :class:`PooledValue` for ``config`` reading
    ``("sensor", "observation")`` and writing ``"state_value"`` ``[*, 1]`` and the
    per-UAV values ``("uav", "state_value")`` ``[*, N, 1]`` (:data:`PER_UAV_VALUE`).

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> out = make_pooled_value(env.config, pair_cells=[8])(env.reset())
        >>> out["state_value"].shape, out["uav", "state_value"].shape
        (torch.Size([4, 1]), torch.Size([4, 2, 1]))
    """
    uav_features = (config.sensor_obs_dim - SENSOR_OWN) // config.num_uavs
    value = PooledValue(config.num_uavs, uav_features, pair_cells, head_cells,
                        activation_class(activation))
    return TensorDictModule(value, in_keys=[("sensor", "observation")],
                            out_keys=["state_value", PER_UAV_VALUE])


def make_local_value(config: ITDTConfig, group: str, *, num_cells: Sequence[int] = CRITIC_CELLS,
                     activation: str = ACTIVATION, share_params: bool = True) -> TensorDictModule:
    """IPPO's per-agent value on each agent's own observation: a TorchRL
    :class:`~torchrl.modules.MultiAgentMLP` reading ``(group, "observation")`` and writing
    ``(group, "state_value")`` ``[*, n_agents, 1]``.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> make_local_value(env.config, "sensor")(env.reset())["sensor", "state_value"].shape
        torch.Size([4, 3, 1])
    """
    n_agents, observation_dim, _ = group_dims(config, group)
    mlp = MultiAgentMLP(n_agent_inputs=observation_dim, n_agent_outputs=1, n_agents=n_agents,
                        centralized=False, share_params=share_params, depth=len(num_cells),
                        num_cells=list(num_cells), activation_class=activation_class(activation))
    return TensorDictModule(mlp, in_keys=[(group, "observation")],
                            out_keys=[(group, "state_value")])


def make_local_values(config: ITDTConfig, *, num_cells: Sequence[int] = CRITIC_CELLS,
                      activation: str = ACTIVATION, share_params: bool = True
                      ) -> dict[str, TensorDictModule]:
    """IPPO's values: :func:`make_local_value` for each group, by group.

    Examples:
        >>> sorted(make_local_values(ITDTConfig(num_uavs=2, num_sensors=3), num_cells=[8]))
        ['sensor', 'uav']
    """
    return {group: make_local_value(config, group, num_cells=num_cells, activation=activation,
                                    share_params=share_params) for group in ("sensor", "uav")}
