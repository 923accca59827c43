"""Sensor actors that can coordinate: a sensor's scores over the N UAVs depend on what the
other sensors observe or choose, not on its own observation alone.

The per-sensor actor (:class:`~itdt_rl.modules.set_actors.PerUAVScoreActor`,
``model.sensor_actor=per_uav``) scores UAV n for sensor r from sensor r's observation
only, so sensors that see the same UAV as best all choose it, while the per-slot
optimum's assignment is joint (a UAV's makespan depends on every task it takes). Each
class here starts from the same pair features ``h_rn`` and scores (that actor's
:meth:`~itdt_rl.modules.set_actors.PerUAVScoreActor.pair_encoding`) and adds a path
through which the sensors' decisions meet:

- :class:`AttentionScoreActor` (``attention``): Transformer blocks over the pair features,
  each sensor-UAV pair attending over the other sensors' pairs with the same UAV;
- :class:`TwoRoundScoreActor` (``two_round``): the sensors send soft requests, each UAV
  publishes a price vector computed from the requests it receives, the sensors rescore;
- :class:`SequentialScoreActor` (``sequential``): the sensors choose one after the other
  (in index order), each seeing the load that the earlier choices put on every UAV.

Every class maps ``[*B, R, obs]`` to scores ``[*B, R, N]``, like the per-sensor actor, so
the offloading heads (the straight-through Gumbel one, the soft actor-critic's
categorical) and the losses use it unchanged; each coordination path's last layer starts
at zero, so a new actor of any class scores exactly as the per-sensor actor it is built
on. ``docs/learning.md`` ("Policy classes that coordinate") says what every agent
observes in each, and what each holds of the optimum.

Each is a config option of the sensor actor, ``model.sensor_actor=attention``,
``two_round`` or ``sequential`` (:data:`~itdt_rl.modules.builders.NETWORKS`), built by
:func:`~itdt_rl.modules.builders.build_joint_policy` as every network is; each factory
has the actor-part signature ``factory(env_config, group, **args)``, and its own
arguments (such as ``rounds``) are set by naming it by ``_target_``
(:meth:`~itdt_rl.modules.builders.ModelConfig.with_arguments`).
"""
from __future__ import annotations

import inspect
from collections.abc import Sequence
from typing import TYPE_CHECKING

import torch
from torch import Tensor, nn
from torchrl.modules import MLP

from itdt_rl.modules.actors import ACTIVATION, ACTOR_CELLS
from itdt_rl.modules.entities import (
    UAV_OWN,
    PairEncoder,
    one_hot_choice,
    softmax_over_choices,
    split_sensor_observation,
)
from itdt_rl.modules.set_actors import PerUAVScoreActor, per_uav_score_actor

if TYPE_CHECKING:
    from itdt_rl.envs.config import ITDTConfig

#: The per-sensor actor's distance prior, the default of every class built on it.
DISTANCE_PRIOR = inspect.signature(per_uav_score_actor).parameters["distance_prior"].default


def _positive_int(name: str, value, least: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    return value


def _check_observation(observation: Tensor) -> None:
    if observation.dim() < 2:
        raise ValueError("a coordinating sensor actor reads the observations of all R "
                         f"sensors, [*B, R, obs]; got shape {list(observation.shape)}")


def _zero_(layer: nn.Linear) -> nn.Linear:
    """``layer`` with weight and bias zero: a residual branch that starts as nothing."""
    nn.init.zeros_(layer.weight)
    if layer.bias is not None:
        nn.init.zeros_(layer.bias)
    return layer


def _attend(attention: nn.MultiheadAttention, x: Tensor, axis: int) -> Tensor:
    """Self-attention along ``axis`` of ``x [*, R, N, H]``, every other axis a batch."""
    moved = x.movedim(axis, -2)
    flat = moved.reshape(-1, *moved.shape[-2:])
    out, _ = attention(flat, flat, flat, need_weights=False)
    return out.reshape(moved.shape).movedim(-2, axis)


class SensorAttentionBlock(nn.Module):
    """A pre-norm Transformer block over sensor-UAV pair features ``x [*, R, N, W]``, the
    attention across the sensors: ``x += attn(LN x)``, each pair (r, n) attending over
    the pairs (j, n) of every sensor j with the same UAV n, then ``x += FF(LN x)``. Each
    branch's output layer starts at zero (the block starts as the identity). Equivariant
    under permutations of the sensors and of the UAVs.

    Args:
        width: W.
        heads: attention heads (must divide W).
        activation_class: the feed-forward activation.

    Examples:
        >>> block = SensorAttentionBlock(8, 2, nn.ReLU)
        >>> x = torch.rand(3, 4, 2, 8)
        >>> torch.equal(block(x), x)    # a new block is the identity
        True
    """

    def __init__(self, width: int, heads: int, activation_class: type[nn.Module]) -> None:
        super().__init__()
        if width % _positive_int("heads", heads):
            raise ValueError(f"heads must divide the attention width {width}, got {heads}")
        self.attention_norm, self.ff_norm = nn.LayerNorm(width), nn.LayerNorm(width)
        self.attention = nn.MultiheadAttention(width, heads, batch_first=True)
        _zero_(self.attention.out_proj)
        self.ff = nn.Sequential(nn.Linear(width, 2 * width), activation_class(),
                                _zero_(nn.Linear(2 * width, width)))

    def forward(self, x: Tensor) -> Tensor:
        x = x + _attend(self.attention, self.attention_norm(x), -3)
        return x + self.ff(self.ff_norm(x))


class AttentionScoreActor(nn.Module):
    """Sensor actor: ``score_rn = s1_rn + out(blocks(proj(h))_rn)``, ``s1`` and ``h`` the
    per-sensor actor's scores and pair features, projected to ``width`` features and
    passed through ``layers`` :class:`SensorAttentionBlock` s (attention across the
    sensors, per UAV), so every sensor's scores depend on every sensor's observation.
    Equivariant under permutations of the sensors and of the UAVs; any R and N.

    Args:
        pairs: the per-sensor actor whose pair features, scores and distance lean this
            one builds on (its parameters are this actor's).
        layers: the number of blocks (>= 1).
        heads: attention heads per block (must divide ``width``).
        width: the features of a pair inside the blocks.

    Examples:
        >>> pairs = PerUAVScoreActor(num_uavs=2, uav_features=4, num_cells=[8],
        ...                          activation_class=nn.ReLU, distance_prior=1.0)
        >>> actor = AttentionScoreActor(pairs, layers=1, heads=2, width=4)
        >>> obs = torch.rand(6, 3, 13)
        >>> actor(obs).shape    # [batch, R, N]
        torch.Size([6, 3, 2])
        >>> torch.allclose(actor(obs), pairs(obs))    # a new actor scores as its pairs
        True
    """

    def __init__(self, pairs: PerUAVScoreActor, layers: int = 1, heads: int = 2,
                 width: int = 16) -> None:
        super().__init__()
        _positive_int("layers", layers)
        _positive_int("width", width)
        self.pairs = pairs
        self.project = nn.Linear(pairs.encoder.out_features, width)
        self.blocks = nn.ModuleList(
            SensorAttentionBlock(width, heads, type(pairs.encoder.rest[0])) for _ in range(layers))
        self.out = _zero_(nn.Linear(width, 1))

    def forward(self, observation: Tensor) -> Tensor:
        _check_observation(observation)
        hidden, lean = self.pairs.pair_encoding(observation)
        x = self.project(hidden)
        for block in self.blocks:
            x = block(x)
        return self.pairs.out(hidden).squeeze(-1) + lean + self.out(x).squeeze(-1)


class TwoRoundScoreActor(nn.Module):
    """Sensor actor of a slot in rounds: requests, prices, rescoring.

    Round 1 is the per-sensor actor: scores ``s1_rn``, sent as soft requests
    ``p_rn = softmax_n(s1_rn)``. Each UAV n then gathers what it receives, ``m_n = [sum_r
    p_rn, sum_r p_rn v(h_rn)] / (R / N)`` (how much is asked of it, and by whom), and
    publishes a price vector ``pi_n = price([uav_n, m_n])`` of ``price_features`` numbers.
    Each sensor rescores: ``s2_rn = s1_rn + out(enc(h_rn, pi_n))``. With ``rounds`` > 2 the
    new scores are sent as requests again, with new weights each round. Equivariant under
    permutations of the sensors and of the UAVs; any R and N.

    Args:
        pairs: the per-sensor actor of round 1 (its parameters are this actor's).
        rounds: 2 or more: a round of requests and prices per round after the first.
        price_features: the length of a UAV's published price vector.

    Examples:
        >>> pairs = PerUAVScoreActor(num_uavs=2, uav_features=4, num_cells=[8],
        ...                          activation_class=nn.ReLU, distance_prior=1.0)
        >>> actor = TwoRoundScoreActor(pairs, rounds=2, price_features=3)
        >>> obs = torch.rand(6, 3, 13)
        >>> actor(obs).shape, actor.prices(obs)[0].shape    # scores, one round's prices
        (torch.Size([6, 3, 2]), torch.Size([6, 2, 3]))
        >>> torch.allclose(actor(obs), pairs(obs))    # a new actor scores as its pairs
        True
    """

    def __init__(self, pairs: PerUAVScoreActor, rounds: int = 2, price_features: int = 4) -> None:
        super().__init__()
        _positive_int("rounds", rounds, least=2)
        _positive_int("price_features", price_features)
        self.pairs = pairs
        width = pairs.encoder.out_features
        activation = type(pairs.encoder.rest[0])
        publishes = range(rounds - 1)
        self.message = nn.ModuleList(nn.Linear(width, width) for _ in publishes)
        self.price = nn.ModuleList(
            MLP(in_features=UAV_OWN + 1 + width, out_features=price_features,
                num_cells=[width], activation_class=activation) for _ in publishes)
        self.rescore = nn.ModuleList(
            PairEncoder([width, price_features], [width], activation) for _ in publishes)
        self.rescore_out = nn.ModuleList(_zero_(nn.Linear(width, 1)) for _ in publishes)

    def _rounds(self, observation: Tensor) -> tuple[Tensor, list[Tensor]]:
        _check_observation(observation)
        hidden, lean = self.pairs.pair_encoding(observation)  # [*, R, N, H]
        scores = self.pairs.out(hidden).squeeze(-1) + lean
        _, uavs = split_sensor_observation(observation, self.pairs.num_uavs)
        uav_own = uavs[..., 0, :, :UAV_OWN]  # [*, N, 3]: alike in every sensor's copy
        share = hidden.shape[-3] / hidden.shape[-2]
        prices = []
        for message, price, rescore, out in zip(self.message, self.price, self.rescore,
                                                self.rescore_out):
            requests = softmax_over_choices(scores).unsqueeze(-1)  # [*, R, N, 1]
            received = torch.cat([requests, requests * message(hidden)], -1).sum(-3) / share
            prices.append(price(torch.cat([uav_own, received], -1)))  # [*, N, P]
            scores = scores + out(rescore(hidden, prices[-1].unsqueeze(-3))).squeeze(-1)
        return scores, prices

    def forward(self, observation: Tensor) -> Tensor:
        return self._rounds(observation)[0]

    def prices(self, observation: Tensor) -> list[Tensor]:
        """The price vectors the UAVs publish, ``[*, N, price_features]`` per round."""
        return self._rounds(observation)[1]


class SequentialScoreActor(nn.Module):
    """Sensor actor of an assignment made in sequence (autoregressive over the sensors).

    The sensors choose in index order r = 0, 1, ..., R-1. Sensor r scores ``s_rn = s1_rn +
    out(enc(h_rn, load_n))``, ``s1`` and ``h`` the per-sensor actor's scores and pair
    features, ``load_n = [k_n, sum_j u(h_jn)] / (R / N)`` over the earlier sensors j < r
    that chose UAV n (k_n of them), and chooses ``argmax_n s_rn``. That choice is fixed
    (no gradient through it) before sensor r + 1 scores; the scores keep their gradient
    through ``enc``, ``u`` and the pair features. Equivariant under permutations of the
    UAVs; not of the sensors (the order is the sensors' index). Any R and N.

    Under a stochastic head the later sensors see the earlier sensors' modes (the argmax
    of their scores), not their sampled choices.

    Args:
        pairs: the per-sensor actor this one builds on (its parameters are this actor's).

    Examples:
        >>> pairs = PerUAVScoreActor(num_uavs=2, uav_features=4, num_cells=[8],
        ...                          activation_class=nn.ReLU, distance_prior=1.0)
        >>> actor = SequentialScoreActor(pairs)
        >>> obs = torch.rand(6, 3, 13)
        >>> actor(obs).shape    # [batch, R, N]
        torch.Size([6, 3, 2])
        >>> torch.allclose(actor(obs), pairs(obs))    # a new actor scores as its pairs
        True
    """

    def __init__(self, pairs: PerUAVScoreActor) -> None:
        super().__init__()
        self.pairs = pairs
        width = pairs.encoder.out_features
        activation = type(pairs.encoder.rest[0])
        self.contribution = nn.Linear(width, width)
        self.update = PairEncoder([width, 1 + width], [width], activation)
        self.update_out = _zero_(nn.Linear(width, 1))

    def forward(self, observation: Tensor) -> Tensor:
        _check_observation(observation)
        hidden, lean = self.pairs.pair_encoding(observation)  # [*, R, N, H]
        first = self.pairs.out(hidden).squeeze(-1) + lean  # [*, R, N]
        own_term = self.update.first.parts[0](hidden)  # the pair's part of enc's first layer
        added = nn.functional.pad(self.contribution(hidden), (1, 0), value=1.0)  # [1, u(h)]
        num_sensors, share = hidden.shape[-3], hidden.shape[-3] / hidden.shape[-2]
        load = hidden.new_zeros(*added.shape[:-3], *added.shape[-2:])  # [*, N, 1 + H]
        scores = []
        for r in range(num_sensors):
            first_layer = own_term[..., r, :, :] + self.update.first.parts[1](load / share)
            delta = self.update_out(self.update.rest(first_layer)).squeeze(-1)
            scores.append(first[..., r, :] + delta)
            chosen = one_hot_choice(scores[-1].detach()).unsqueeze(-1)  # [*, N, 1]
            load = load + chosen * added[..., r, :, :]
        return torch.stack(scores, -2)


def _pairs(env_config: ITDTConfig, group: str, factory: str, num_cells, activation,
           distance_prior) -> PerUAVScoreActor:
    if group != "sensor":
        raise ValueError(f"{factory} is a sensor actor, got group {group!r}")
    return per_uav_score_actor(env_config, group, num_cells=num_cells, activation=activation,
                               distance_prior=distance_prior)


def attention_score_actor(env_config: ITDTConfig, group: str, *,
                          num_cells: Sequence[int] = ACTOR_CELLS["sensor"],
                          activation: str = ACTIVATION,
                          distance_prior: float = DISTANCE_PRIOR,
                          layers: int = 1, heads: int = 2,
                          width: int = 16) -> AttentionScoreActor:
    """The sensor actor body ``attention``: an :class:`AttentionScoreActor` for
    ``env_config`` (``group`` must be ``"sensor"``).

    Keyword Args:
        num_cells: hidden sizes of the pair network (``model.sensor_actor_cells``).
        activation: hidden activation (``model.activation``).
        distance_prior: the initial weight of ``-d_n,r`` (``model.distance_prior``).
        layers: Transformer blocks.
        heads: attention heads (must divide ``width``).
        width: the features of a pair inside the blocks.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> actor = attention_score_actor(ITDTConfig(num_uavs=2, num_sensors=3), "sensor")
        >>> len(actor.blocks), actor.project.out_features
        (1, 16)
    """
    pairs = _pairs(env_config, group, "attention_score_actor", num_cells, activation,
                   distance_prior)
    return AttentionScoreActor(pairs, layers=layers, heads=heads, width=width)


def two_round_score_actor(env_config: ITDTConfig, group: str, *,
                          num_cells: Sequence[int] = ACTOR_CELLS["sensor"],
                          activation: str = ACTIVATION,
                          distance_prior: float = DISTANCE_PRIOR,
                          rounds: int = 2, price_features: int = 4) -> TwoRoundScoreActor:
    """The sensor actor body ``two_round``: a :class:`TwoRoundScoreActor` for ``env_config``
    (``group`` must be ``"sensor"``).

    Keyword Args:
        num_cells: hidden sizes of the pair network (``model.sensor_actor_cells``).
        activation: hidden activation (``model.activation``).
        distance_prior: the initial weight of ``-d_n,r`` (``model.distance_prior``).
        rounds: rounds of the slot (>= 2).
        price_features: the length of a UAV's price vector.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> actor = two_round_score_actor(ITDTConfig(num_uavs=2, num_sensors=3), "sensor")
        >>> len(actor.price)    # one publication of prices
        1
    """
    pairs = _pairs(env_config, group, "two_round_score_actor", num_cells, activation,
                   distance_prior)
    return TwoRoundScoreActor(pairs, rounds=rounds, price_features=price_features)


def sequential_score_actor(env_config: ITDTConfig, group: str, *,
                           num_cells: Sequence[int] = ACTOR_CELLS["sensor"],
                           activation: str = ACTIVATION,
                           distance_prior: float = DISTANCE_PRIOR) -> SequentialScoreActor:
    """The sensor actor body ``sequential``: a :class:`SequentialScoreActor` for
    ``env_config`` (``group`` must be ``"sensor"``).

    Keyword Args:
        num_cells: hidden sizes of the pair network (``model.sensor_actor_cells``).
        activation: hidden activation (``model.activation``).
        distance_prior: the initial weight of ``-d_n,r`` (``model.distance_prior``).

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> actor = sequential_score_actor(ITDTConfig(num_uavs=2, num_sensors=3), "sensor")
        >>> actor.update.out_features
        32
    """
    pairs = _pairs(env_config, group, "sequential_score_actor", num_cells, activation,
                   distance_prior)
    return SequentialScoreActor(pairs)
