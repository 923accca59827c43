"""Actors built on the problem's structure: one shared head per UAV or per sensor slot.

- :class:`PerUAVScoreActor` (sensors): the score of UAV n comes from one network applied
  to (the sensor's own features, UAV n's block, the mean UAV block), so it is the same
  function for every UAV (permutation-equivariant over UAVs) and works for any N.
- :class:`PerSensorStepActor` (UAVs): every sensor slot's step weight comes from one
  network applied to (the slot's encoding, the UAV's pooled load), and the heading and
  speed from the UAV's own features and that pooled load (the heading as the angle of a
  direction vector, so that "fly toward the sensors" is easy to represent). The pooled load is the sum of
  the encodings of the sensors that offloaded to this UAV, so the step of one task can
  depend on how many others share the UAV's makespan (the bang-bang rule of the greedy
  reference needs exactly that), for any R.

:class:`PerUAVScoreActor` returns raw scores, to which
:func:`~itdt_rl.modules.actors.make_group_actor` adds the head (tanh, or the
straight-through Gumbel one-hot); :class:`PerSensorStepActor` returns actions in [-1, 1]
(``bounded_output``), so no head is added.

The library builds them through their factories, :func:`per_uav_score_actor`
(``model.sensor_actor=per_uav``) and :func:`per_sensor_step_actor`
(``model.uav_actor=per_sensor``), whose signatures hold the defaults; the classes take
every hyperparameter explicitly.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import torch
from torch import Tensor, nn
from torchrl.modules import MLP

from itdt_rl.envs.config import UAV_SLOT_POSITION
from itdt_rl.modules.actors import ACTIVATION, ACTOR_CELLS, activation_class
from itdt_rl.modules.chunked import chunked
from itdt_rl.modules.entities import (
    SENSOR_OWN,
    UAV_OWN,
    PairEncoder,
    own_slot_encodings,
    split_sensor_observation,
    split_uav_blocks,
    split_uav_observation,
)

if TYPE_CHECKING:
    from itdt_rl.envs.config import ITDTConfig


class PerUAVScoreActor(nn.Module):
    """Sensor actor: ``score_n = g(own_r, uav_n, mean_m uav_m)`` for every UAV n.

    Args:
        num_uavs: N.
        uav_features: the length of one UAV block of the sensor observation (4 with
            distance features, else 3).
        num_cells: hidden sizes of g.
        activation_class: the hidden activation.
        distance_prior: the initial ``beta`` of a learnable term ``-beta d_n,r`` added to
            every score (0: none). With it a new policy offloads each task to (about)
            its nearest UAV, which spreads the load over the UAVs; without it every
            sensor starts from nearly the same preference, herds onto one UAV, and the
            critic's congestion signal then moves the herd as a whole.
        pair_chunks: compute the ``[*, R, N, cells]`` pair path on this many slices of
            the leading dimension, recomputed in the backward pass
            (:func:`~itdt_rl.modules.chunked.chunked`): the same scores and gradients,
            less peak memory, more time. 1: in one piece.

    Examples:
        >>> actor = PerUAVScoreActor(num_uavs=2, uav_features=4, num_cells=[8],
        ...                          activation_class=nn.ReLU, distance_prior=0.0)
        >>> actor(torch.rand(6, 3, 13)).shape    # [batch, R, N]
        torch.Size([6, 3, 2])
        >>> obs = torch.rand(1, 1, 13)  # one sensor
        >>> swapped = torch.cat([obs[..., :5], obs[..., 9:], obs[..., 5:9]], -1)
        >>> torch.allclose(actor(swapped), actor(obs).flip(-1))   # equivariant in the UAVs
        True
    """

    def __init__(
        self,
        num_uavs: int,
        uav_features: int,
        num_cells: Sequence[int],
        activation_class: type[nn.Module],
        distance_prior: float,
        pair_chunks: int = 1,
    ) -> None:
        super().__init__()
        self.num_uavs, self.pair_chunks = num_uavs, pair_chunks
        has_distance = uav_features > UAV_OWN
        if distance_prior and not has_distance:
            raise ValueError("distance_prior needs the distance features (distance_features=true)")
        self.distance_weight = nn.Parameter(torch.tensor(-float(distance_prior)))
        parts = [SENSOR_OWN, uav_features, UAV_OWN] + [1] * (uav_features - UAV_OWN)
        self.encoder = PairEncoder(parts, num_cells, activation_class)
        self.out = nn.Linear(self.encoder.out_features, 1)

    def forward(self, observation: Tensor) -> Tensor:
        return chunked(self._scores, observation, chunks=self.pair_chunks)

    def _scores(self, observation: Tensor) -> Tensor:
        hidden, lean = self.pair_encoding(observation)
        return self.out(hidden).squeeze(-1) + lean

    def pair_encoding(self, observation: Tensor) -> tuple[Tensor, Tensor | float]:
        """``(g's hidden features of every sensor-UAV pair [*, R, N, cells], the
        distance lean w d_n,r [*, R, N], or 0 without distance features)``: the scores
        are ``out(hidden) + lean``. Coordinating sensor actors
        (:mod:`itdt_rl.modules.coordinated_sensors`) build on these pair features."""
        own, uavs = split_sensor_observation(observation, self.num_uavs)
        uav_own, pair = split_uav_blocks(uavs)  # the pair part (d_n,r) is one feature
        context = uavs.mean(-2, keepdim=True)
        pair_parts = [pair[..., k: k + 1] for k in range(pair.shape[-1])]
        hidden = self.encoder(own.unsqueeze(-2), context, uav_own, *pair_parts)
        if not pair.shape[-1]:
            return hidden, 0.0
        return hidden, self.distance_weight * pair[..., 0]  # a learnable lean toward the nearest UAV


class PerSensorStepActor(nn.Module):
    """UAV actor: ``[heading, speed]`` from (own, load) and ``w_r`` from (e_r, load).

    ``e_r = enc(own_n, slot_r)`` encodes each sensor slot; ``load = sum_r alpha_n,r e_r
    / (R / N)`` pools the slots of the sensors that offloaded to this UAV (a sum, so it
    counts them; scaled by the even share R / N); ``w_r = step(e_r, load)``.

    The encoder runs on each sensor's own slot (:func:`~itdt_rl.modules.entities.own_slot_encodings`)
    plus one empty slot per UAV, rather than on all N x R slots: the same function, N
    times fewer rows. The input must be built that way (as the environment's
    :class:`~itdt_rl.envs.observation.UAVObservation` does).

    Args:
        num_sensors: R.
        num_uavs: N (for the scale of the pooled load).
        sensor_features: the length of one sensor block of the UAV observation (7 with
            distance features, else 6); its first entry is alpha_n,r.
        num_cells: hidden sizes of the slot encoder and of both heads.
        activation_class: the hidden activation.
        centroid_prior: the initial ``beta`` of a learnable term ``beta u_n`` added to the
            flight direction, ``u_n`` the unit vector from the UAV toward the centroid of
            its own sensors (0: none). With it a new policy flies each UAV toward its sensors, which
            keeps the UAVs apart (Lloyd's iteration, with the nearest-UAV offloading of
            :class:`PerUAVScoreActor`'s ``distance_prior``); without it every UAV starts
            with nearly the same heading and they gather at one edge.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.envs.observation import UAVObservation
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> td = ITDTEnv(cfg, batch_size=[6], seed=0).reset()
        >>> td["sensor", "action"] = torch.rand(6, 3, 2)
        >>> obs = UAVObservation(cfg)(td)["uav", "observation"]
        >>> actor = PerSensorStepActor(num_sensors=3, num_uavs=2, sensor_features=7,
        ...                            num_cells=[8], activation_class=nn.ReLU, centroid_prior=0.0)
        >>> actor(obs).shape    # [batch, N, 2 + R]
        torch.Size([6, 2, 5])
        >>> torch.allclose(actor(obs), actor.forward_all_slots(obs), atol=1e-6)
        True
    """

    def __init__(
        self,
        num_sensors: int,
        num_uavs: int,
        sensor_features: int,
        num_cells: Sequence[int],
        activation_class: type[nn.Module],
        centroid_prior: float,
    ) -> None:
        super().__init__()
        cells = list(num_cells)
        self.num_sensors, self.sensor_features = num_sensors, sensor_features
        self.centroid_weight = nn.Parameter(torch.tensor(float(centroid_prior)))
        self.share = num_sensors / num_uavs
        self.encoder = PairEncoder([UAV_OWN, sensor_features], cells, activation_class)
        width = self.encoder.out_features
        self.step_encoder = PairEncoder([width, width], cells, activation_class)
        self.step_out = nn.Linear(cells[-1], 1)
        self.motion_head = MLP(  # a direction (x, y) and a speed, see _motion
            in_features=UAV_OWN + width, out_features=3, num_cells=cells,
            activation_class=activation_class,
        )

    #: The outputs are already actions in [-1, 1]: no tanh head after this body.
    bounded_output = True

    @staticmethod
    def _motion(raw: Tensor) -> Tensor:
        """``[heading, speed]`` actions from ``[u_x, u_y, s]``: the heading of the
        direction (u_x, u_y), ``atan2(u_y, u_x) / pi``, so that flying toward a point
        is a linear function of where it lies (no wrap-around at +-pi to learn), and
        the speed ``tanh(s)``."""
        heading = torch.atan2(raw[..., 1], raw[..., 0]) / math.pi
        return torch.stack([heading, torch.tanh(raw[..., 2])], -1)

    def _steps(self, encoded: Tensor, load_term: Tensor) -> Tensor:
        """``tanh(step(e_r, load))`` from the slot encodings and the load's part of the
        step encoder's first layer (computed once per UAV, not once per slot)."""
        first = self.step_encoder.first.parts[0](encoded) + load_term
        return torch.tanh(self.step_out(self.step_encoder.rest(first)).squeeze(-1))

    def forward(self, observation: Tensor) -> Tensor:
        own, slots = split_uav_observation(observation, self.num_sensors)  # [*, N, R, per]
        alpha, encoded = own_slot_encodings(self.encoder, own, slots)  # [*, N, R], [*, R, H]
        load = alpha @ encoded / self.share  # [*, N, H]
        load_term = self.step_encoder.first.parts[1](load)  # [*, N, H]
        steps = self._steps(encoded, alpha.transpose(-1, -2) @ load_term)  # [*, R]
        empty = self.encoder(own, own.new_zeros(*own.shape[:-1], self.sensor_features))
        empty_steps = self._steps(empty, load_term).unsqueeze(-1)  # [*, N, 1]: empty slots
        all_steps = empty_steps + alpha * (steps.unsqueeze(-2) - empty_steps)  # [*, N, R]
        motion = self._motion(self._direction(own, slots, alpha) + self.motion_head(
            torch.cat([own, load], -1)))
        return torch.cat([motion, all_steps], -1)

    def _direction(self, own: Tensor, slots: Tensor, alpha: Tensor) -> Tensor:
        """``beta u_n``, ``u_n`` the unit vector toward the centroid of the UAV's own
        sensors (zero for a UAV without one, or on it): the learnable lean of the
        direction, ``[*, N, 3]`` (no speed part)."""
        count = alpha.sum(-1, keepdim=True)  # [*, N, 1]
        centroid = (alpha.unsqueeze(-1) * slots[..., UAV_SLOT_POSITION]).sum(-2) / count.clamp_min(1.0)
        toward = torch.where(count > 0, centroid - own[..., :2], torch.zeros_like(centroid))
        toward = toward / toward.norm(dim=-1, keepdim=True).clamp_min(1e-3)
        return nn.functional.pad(self.centroid_weight * toward, (0, 1))

    def forward_all_slots(self, observation: Tensor) -> Tensor:
        """The same function on all N x R slots (the reference :meth:`forward` matches)."""
        own, slots = split_uav_observation(observation, self.num_sensors)
        encoded = self.encoder(own.unsqueeze(-2), slots)  # [*, N, R, H]
        load = (slots[..., :1] * encoded).sum(-2) / self.share  # [*, N, H]
        steps = self._steps(encoded, self.step_encoder.first.parts[1](load).unsqueeze(-2))
        motion = self._motion(self._direction(own, slots, slots[..., 0]) + self.motion_head(
            torch.cat([own, load], -1)))
        return torch.cat([motion, steps], -1)


def _only(group: str, expected: str, factory: str) -> None:
    if group != expected:
        raise ValueError(f"{factory} is a {expected} actor, got group {group!r}")


def per_uav_score_actor(env_config: ITDTConfig, group: str, *,
                        num_cells: Sequence[int] = ACTOR_CELLS["sensor"],
                        activation: str = ACTIVATION,
                        distance_prior: float = 20.0,
                        pair_chunks: int = 1) -> PerUAVScoreActor:
    """The sensor actor body of ``model.sensor_actor=per_uav``: a :class:`PerUAVScoreActor`
    for ``env_config`` (``group`` must be ``"sensor"``).

    Keyword Args:
        num_cells: hidden sizes of the score network (``model.sensor_actor_cells``).
        activation: hidden activation (``model.activation``).
        distance_prior: the initial weight of ``-d_n,r`` in the scores
            (``model.distance_prior``).
        pair_chunks: slices of the batch for the pair path, recomputed in the backward
            pass (a cost setting: the same scores and gradients; see
            :class:`PerUAVScoreActor`). Named by ``_target_`` only.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> actor = per_uav_score_actor(ITDTConfig(num_uavs=2, num_sensors=3), "sensor")
        >>> actor.encoder.out_features, actor.distance_weight.item()
        (32, -20.0)
    """
    _only(group, "sensor", "per_uav_score_actor")
    uav_features = (env_config.sensor_obs_dim - SENSOR_OWN) // env_config.num_uavs
    return PerUAVScoreActor(env_config.num_uavs, uav_features, num_cells,
                            activation_class(activation), distance_prior, pair_chunks)


def per_sensor_step_actor(env_config: ITDTConfig, group: str, *,
                          num_cells: Sequence[int] = ACTOR_CELLS["uav"],
                          activation: str = ACTIVATION,
                          centroid_prior: float = 5.0) -> PerSensorStepActor:
    """The UAV actor body of ``model.uav_actor=per_sensor``: a :class:`PerSensorStepActor`
    for ``env_config`` (``group`` must be ``"uav"``).

    Keyword Args:
        num_cells: hidden sizes of the slot encoder and both heads (``model.actor_cells``).
        activation: hidden activation (``model.activation``).
        centroid_prior: the initial weight of the direction toward the UAV's sensors
            (``model.centroid_prior``).

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> actor = per_sensor_step_actor(ITDTConfig(num_uavs=2, num_sensors=3), "uav")
        >>> actor.encoder.out_features, actor.centroid_weight.item()
        (64, 5.0)
    """
    _only(group, "uav", "per_sensor_step_actor")
    sensor_features = (env_config.uav_obs_dim - UAV_OWN) // env_config.num_sensors
    return PerSensorStepActor(env_config.num_sensors, env_config.num_uavs, sensor_features,
                              num_cells, activation_class(activation), centroid_prior)
