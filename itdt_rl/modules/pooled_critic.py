"""A centralized critic built on the problem's structure: sensor-UAV pairs pooled per UAV.

The utility of a slot is a sum over UAVs of what each UAV's tasks earn, and what they
earn depends on how many tasks share the UAV's makespan. A flat MLP over the 2,825-long
joint vector must learn that from scratch; :class:`PooledCritic` has it in its shape:

1. every (sensor r, UAV n) pair is encoded from the sensor's own features, UAV n's block
   of the sensor observation (x_n, y_n, f_n, d_n,r) and UAV n's step weight for slot r:
   ``h_rn = enc(own_r, uav_rn, a_n[2 + r])``;
2. the pairs are pooled per UAV through the offloading decision:
   ``pool_n = sum_r p_rn h_rn / (R / N)``, where ``p`` is the one-hot of each sensor's
   argmax score forward (exactly the decision the environment takes) and the softmax of
   ``scores / temperature`` backward, so the sensors' actors get a gradient. Where the
   scores need no gradient (the critic's own loss, its targets, the UAVs' actor loss)
   only the R chosen pairs are encoded: the same value at N times less cost;
3. per UAV, ``Q_n = r_n + c / N``: a reward head per UAV and one continuation shared by
   the UAVs, following the slot's order: the offloading and the steps act on this slot's
   reward only, the flight (heading and speed) on the next slots only. The reward head
   sees what the slot's reward depends on, ``r_n = reward(pool_n, (A pool_n) * (B
   pool_n), x_n, y_n, f_n)`` (the products of two projections of the pool give it the
   product of two sums over the UAV's tasks directly: the makespan, a sum, is charged
   once per task, a count). The continuation sees every UAV's flight,
   ``c = continuation(mean_n enc(sg(pool_n), x_n, y_n, f_n, a_n[0:2], q'_n))`` with
   ``q'_n`` the position the flight leads to (eq. 2-5, known to the model) and the pool's
   gradient stopped (``sg``): the actors' gradient for the offloading and the steps comes
   from the reward heads alone, and a UAV's flight is judged by what it does to all UAVs'
   future (where it flies changes which sensors the others get).

It writes the N values ``[*, N]`` as ``"state_action_value"`` and the reward head's
``[*, N]`` as ``"reward_prediction"``; a loss regresses the values on the per-UAV reward
shares (``("uav", "reward_share")``, hybrid reward architecture, van Seijen et al. 2017)
or their sum on the shared reward, and the reward head on the reward itself. It reads the whole state (the sensor observations hold
every sensor's and every UAV's features) and the joint action, so it is centralized; the
UAV observations are functions of those and are not read. It works for any R and N.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule
from torch import Tensor, nn
from torchrl.modules import MLP

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.modules.actors import ACTIVATION, activation_class
from itdt_rl.modules.critics import CRITIC_CELLS
from itdt_rl.modules.entities import (
    SENSOR_OWN,
    UAV_OWN,
    PairEncoder,
    split_sensor_observation,
    split_uav_blocks,
    straight_through_one_hot,
)

#: What a :class:`PooledCritic` reads, in order.
POOLED_CRITIC_IN_KEYS = [("sensor", "observation"), ("sensor", "action"), ("uav", "action")]


class PooledCritic(nn.Module):
    """Per-UAV values from sensor-UAV pair encodings pooled through the offloading.

    Args:
        num_uavs: N.
        uav_features: the length of one UAV block of the sensor observation.
        pair_cells: hidden sizes of the pair encoder.
        head_cells: hidden sizes of the reward heads, the flight encoder and the
            continuation head.
        activation_class: the hidden activation.
        temperature: the softmax temperature of the offloading's backward pass (for
            scores that are not already a one-hot).
        speed_range: ``(v_min, v_max) tau / l``, the distance a flight covers in one slot
            in the observation's units (for the flight's next position).

    The sensor observations must be laid out as the environment builds them: every
    sensor's block of UAV n holds the same ``x_n, y_n, f_n`` (read from the first
    sensor's copy). The library builds it with :func:`make_pooled_critic`
    (``model.critic=pooled``), whose signature holds the defaults.

    Examples:
        >>> critic = PooledCritic(num_uavs=2, uav_features=4, pair_cells=[8], head_cells=[8],
        ...                       activation_class=nn.ReLU, temperature=1.0,
        ...                       speed_range=(0.07, 0.15))
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> obs = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[6],
        ...               seed=0).reset()["sensor", "observation"]
        >>> scores, uav_action = torch.rand(6, 3, 2), torch.rand(6, 2, 5)
        >>> value, reward = critic(obs, scores, uav_action)
        >>> value.shape, reward.shape
        (torch.Size([6, 2]), torch.Size([6, 2]))
        >>> with_grad, _ = critic(obs, scores.requires_grad_(), uav_action)   # all pairs
        >>> torch.allclose(with_grad, value, atol=1e-6)
        True
    """

    def __init__(
        self,
        num_uavs: int,
        uav_features: int,
        pair_cells: Sequence[int],
        head_cells: Sequence[int],
        activation_class: type[nn.Module],
        temperature: float,
        speed_range: tuple[float, float],
    ) -> None:
        super().__init__()
        if not temperature > 0:
            raise ValueError(f"temperature must be positive, got {temperature!r}")
        low, high = speed_range
        if not 0 <= low <= high:
            raise ValueError(f"speed_range must be 0 <= low <= high, got {speed_range!r}")
        self.num_uavs, self.temperature = num_uavs, float(temperature)
        self.value_heads = num_uavs  # one value per UAV: the critic of the per-UAV reward
        self.speed_range = (float(low), float(high))
        # own, then the pair's scalars (d_n,r where present, the step weight), then
        # the UAV's own features: the scalars enter as broadcast products, not matmuls
        scalars = [1] * (uav_features - UAV_OWN + 1)
        self.pair_encoder = PairEncoder([SENSOR_OWN, *scalars, UAV_OWN], pair_cells,
                                        activation_class)
        width = self.pair_encoder.out_features
        self.products = nn.ModuleList(nn.Linear(width, width, bias=False) for _ in range(2))
        self.reward_head = MLP(
            in_features=2 * width + UAV_OWN, out_features=1,
            num_cells=list(head_cells), activation_class=activation_class,
        )
        self.flight_encoder = MLP(
            in_features=width + UAV_OWN + 2 + 2, out_features=list(head_cells)[-1],
            num_cells=list(head_cells)[:-1], activation_class=activation_class,
            activate_last_layer=True,
        )
        self.continuation_head = MLP(
            in_features=list(head_cells)[-1], out_features=1,
            num_cells=list(head_cells), activation_class=activation_class,
        )

    def next_position(self, uav_own: Tensor, motion: Tensor) -> Tensor:
        """Eq. 2-5 in the observation's units: ``clip(q + v tau (cos, sin) / l, 0, 1)``.

        Examples:
            >>> critic = PooledCritic(1, 4, [8], [8], nn.ReLU, 1.0, speed_range=(0.1, 0.1))
            >>> critic.next_position(torch.tensor([[0.5, 0.95, 1.0]]), torch.tensor([[0.5, 0.0]]))
            tensor([[0.5000, 1.0000]])
        """
        low, high = self.speed_range
        motion = motion.clamp(-1.0, 1.0)
        heading, step = motion[..., 0] * math.pi, low + (motion[..., 1] + 1.0) / 2 * (high - low)
        moved = uav_own[..., :2] + step.unsqueeze(-1) * torch.stack([heading.cos(), heading.sin()], -1)
        return moved.clamp(0.0, 1.0)

    def forward(
        self, sensor_observation: Tensor, sensor_action: Tensor, uav_action: Tensor
    ) -> tuple[Tensor, Tensor]:
        """``(Q [*, N], reward head [*, N])``."""
        own, uavs = split_sensor_observation(sensor_observation, self.num_uavs)
        if torch.is_grad_enabled() and sensor_action.requires_grad:
            pooled = self._pool_all_pairs(own, uavs, sensor_action, uav_action)
        else:
            pooled = self._pool_chosen_pairs(own, uavs, sensor_action, uav_action)
        uav_own = uavs[..., 0, :, :UAV_OWN]  # every sensor holds the same UAV features
        products = self.products[0](pooled) * self.products[1](pooled)
        reward = self.reward_head(torch.cat([pooled, products, uav_own], -1)).squeeze(-1)
        motion = uav_action[..., :2]
        flight = torch.cat([pooled.detach(), uav_own, motion, self.next_position(uav_own, motion)], -1)
        continuation = self.continuation_head(self.flight_encoder(flight).mean(-2))  # [*, 1]
        return reward + continuation / self.num_uavs, reward

    def _pool_all_pairs(self, own, uavs, sensor_action, uav_action) -> Tensor:
        """Every (r, n) pair encoded: what the sensors' gradient needs.

        The pairs are laid out ``[*, N, R, H]``, so that pooling them through the choice
        is one batched matrix product (forward and backward) over the R sensors."""
        uav_own, pair = split_uav_blocks(uavs)  # [*, 1, N, 3], [*, R, N, per - 3]
        steps = uav_action[..., 2:].unsqueeze(-1)  # [*, N, R, 1]
        scalars = [pair[..., k].transpose(-1, -2).unsqueeze(-1) for k in range(pair.shape[-1])]
        scalars.append(steps)
        own_n, uav_n = own.unsqueeze(-3), uav_own.transpose(-2, -3)  # [*, 1, R, 5], [*, N, 1, 3]
        needs_graph = any(p.requires_grad for p in self.pair_encoder.parameters()) or any(
            s.requires_grad for s in scalars)
        if torch.is_grad_enabled() and needs_graph:
            pairs = self.pair_encoder(own_n, *scalars, uav_n)  # [*, N, R, H]
        else:  # the actors' loss: the pairs are constants of the scores' gradient
            with torch.no_grad():
                pairs = self._encode_in_place(own_n, scalars, uav_n)
        choice = self._choice(sensor_action)  # [*, R, N]
        share = sensor_action.shape[-2] / self.num_uavs
        pooled = choice.transpose(-1, -2).unsqueeze(-2) @ pairs  # [*, N, 1, H]
        return pooled.squeeze(-2) / share

    def _choice(self, sensor_action: Tensor) -> Tensor:
        """The offloading as a one-hot ``[*, R, N]`` with a gradient to the scores.

        Scores that already are a +-1 one-hot (a straight-through Gumbel head's output,
        which carries its own softmax gradient) give ``(a + 1) / 2`` directly; a second
        softmax would saturate on them. Other scores go through
        :func:`~itdt_rl.modules.entities.straight_through_one_hot`."""
        if bool(((sensor_action == 1.0).sum(-1) == 1).all()) and bool(
                (sensor_action.abs() == 1.0).all()):
            return (sensor_action + 1.0) / 2.0
        return straight_through_one_hot(sensor_action, self.temperature)

    def _encode_in_place(self, own, scalars, uav) -> Tensor:
        """:attr:`pair_encoder` without a graph, with one big buffer updated in place."""
        first = self.pair_encoder.first.parts
        pairs = first[0](own) + first[-1](uav)  # the broadcast: one [*, N, R, H] buffer
        for layer, x in zip(first[1:-1], scalars):
            pairs.addcmul_(x, layer.weight[:, 0])
        return self.pair_encoder.rest(pairs)

    def _pool_chosen_pairs(self, own, uavs, sensor_action, uav_action) -> Tensor:
        """The same forward value from the R chosen pairs alone (no gradient to the
        scores is needed): N times fewer rows."""
        chosen = sensor_action.argmax(-1, keepdim=True)  # [*, R, 1]
        uav = uavs.gather(-2, chosen.unsqueeze(-1).expand(*chosen.shape, uavs.shape[-1]))
        uav = uav.squeeze(-2)  # [*, R, per]: the chosen UAV's block
        steps = uav_action[..., 2:].transpose(-1, -2).gather(-1, chosen)  # [*, R, 1]
        scalars = [uav[..., k: k + 1] for k in range(UAV_OWN, uav.shape[-1])] + [steps]
        pairs = self.pair_encoder(own, *scalars, uav[..., :UAV_OWN])  # [*, R, H]
        # the sum per UAV as a matmul with the one-hot (5x faster than a scatter_add)
        choice = nn.functional.one_hot(chosen.squeeze(-1), self.num_uavs).to(pairs.dtype)
        pooled = choice.transpose(-1, -2) @ pairs  # [*, N, H]
        return pooled / (sensor_action.shape[-2] / self.num_uavs)


def make_pooled_critic(config: ITDTConfig, *, pair_cells: Sequence[int] = (64,),
                       head_cells: Sequence[int] = CRITIC_CELLS, activation: str = ACTIVATION,
                       temperature: float = 1.0) -> TensorDictModule:
    """The critic of ``model.critic=pooled``: a :class:`PooledCritic` for ``config``,
    writing ``"state_action_value"`` and ``"reward_prediction"``, ``[*, N]`` each.

    Keyword Args:
        pair_cells: hidden sizes of the pair encoder (``model.pair_cells``).
        head_cells: hidden sizes of the reward heads, the flight encoder and the
            continuation head (``model.critic_cells``).
        activation: hidden activation (``model.activation``).
        temperature: the softmax temperature of the offloading's backward pass
            (``model.offloading_temperature``).

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> td = env.rand_step(env.reset())
        >>> make_pooled_critic(env.config, pair_cells=[8])(td)["state_action_value"].shape
        torch.Size([4, 2])
        >>> make_pooled_critic(env.config).module.speed_range  # (70, 150) m/s x 1 s / 1000 m
        (0.07, 0.15)
    """
    uav_features = (config.sensor_obs_dim - SENSOR_OWN) // config.num_uavs
    speed = tuple(v * config.slot_length / config.area_size for v in config.uav_speed)
    critic = PooledCritic(config.num_uavs, uav_features, pair_cells, head_cells,
                          activation_class(activation), temperature, speed)
    return TensorDictModule(critic, in_keys=list(POOLED_CRITIC_IN_KEYS),
                            out_keys=["state_action_value", "reward_prediction"])
