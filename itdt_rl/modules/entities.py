"""Entity views of the flat observations, and the layers that structured networks share.

The environment's observations are flat vectors (the spec's eq. 15 and 18). Networks
built on the problem's structure read them as entities instead:

- a sensor observation ``[*, R, 5 + per * N]`` is the sensor's own features ``[*, R, 5]``
  (S^max, F^max, x_r, y_r, s_r,t) and one block per UAV ``[*, R, N, per]``
  (x_n, y_n, f_n and, with distance features, d_n,r);
- a UAV observation ``[*, N, 3 + per * R]`` is the UAV's own features ``[*, N, 3]``
  (x_n, y_n, f_n) and one block per sensor slot ``[*, N, R, per]`` (alpha_n,r, S^max,
  F^max, x_r, y_r, s_r,t and, with distance features, d_n,r).

These are views (no copy). :class:`FactorizedLinear` is the first layer of a network over
pairs of entities: a linear map of the concatenated features, computed as a sum of one
linear map per entity, each on its own (smaller) tensor and broadcast, so a pair encoder
over R x N pairs costs R + N rows for its first layer instead of R x N.
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn

from itdt_rl.envs.config import SENSOR_OWN, UAV_OWN


def split_sensor_observation(observation: Tensor, num_uavs: int) -> tuple[Tensor, Tensor]:
    """A sensor observation as ``(own [*, R, 5], per_uav [*, R, N, per])``.

    Examples:
        >>> own, per_uav = split_sensor_observation(torch.arange(13.0).view(1, 13), 2)
        >>> own.tolist(), per_uav.tolist()
        ([[0.0, 1.0, 2.0, 3.0, 4.0]], [[[5.0, 6.0, 7.0, 8.0], [9.0, 10.0, 11.0, 12.0]]])
    """
    return _split(observation, SENSOR_OWN, num_uavs, "a sensor", "UAV")


def split_uav_observation(observation: Tensor, num_sensors: int) -> tuple[Tensor, Tensor]:
    """A UAV observation as ``(own [*, N, 3], per_sensor [*, N, R, per])``.

    Examples:
        >>> own, per_sensor = split_uav_observation(torch.arange(7.0).view(1, 7), 2)
        >>> own.tolist(), per_sensor.tolist()
        ([[0.0, 1.0, 2.0]], [[[3.0, 4.0], [5.0, 6.0]]])
    """
    return _split(observation, UAV_OWN, num_sensors, "a UAV", "sensor")


def _split(observation: Tensor, own: int, blocks: int, whose: str, block: str) -> tuple:
    """``(observation[..., :own], the rest as [*, blocks, per])``, or a ValueError."""
    rest = observation.shape[-1] - own
    if rest <= 0 or rest % blocks:
        raise ValueError(
            f"{whose} observation of length {observation.shape[-1]} does not hold "
            f"{own} own features and {blocks} equal {block} blocks"
        )
    return observation[..., :own], observation[..., own:].unflatten(-1, (blocks, rest // blocks))


def split_uav_blocks(per_uav: Tensor) -> tuple[Tensor, Tensor]:
    """The UAV blocks of a sensor observation ``[*, R, N, per]`` as what every sensor sees
    alike, the UAVs' own ``[x_n, y_n, f_n]`` ``[*, 1, N, 3]`` (taken from the first sensor's
    copy: the environment writes the same values for every sensor), and the pair-specific
    rest ``[*, R, N, per - 3]`` (d_n,r with distance features, else empty).

    Examples:
        >>> own, pair = split_uav_blocks(torch.arange(16.0).view(2, 2, 4))  # R = N = 2
        >>> own.tolist(), pair.squeeze(-1).tolist()
        ([[[0.0, 1.0, 2.0], [4.0, 5.0, 6.0]]], [[3.0, 7.0], [11.0, 15.0]])
    """
    return per_uav[..., :1, :, :UAV_OWN], per_uav[..., UAV_OWN:]


class FactorizedLinear(nn.Module):
    """``W [x_1, ..., x_k] + b`` for parts that broadcast against each other, computed as
    ``sum_i W_i x_i + b`` on each part's own shape (parts of one shape: one matmul of
    their concatenation).

    Args:
        in_features: the feature length of each part.
        out_features: the output length.

    Examples:
        >>> layer = FactorizedLinear([2, 3], 4)
        >>> a, b = torch.rand(5, 1, 2), torch.rand(1, 6, 3)   # 5 x 6 pairs
        >>> joint = torch.cat([a.expand(5, 6, 2), b.expand(5, 6, 3)], -1)
        >>> weight = torch.cat([layer.parts[0].weight, layer.parts[1].weight], -1)
        >>> torch.allclose(layer(a, b), joint @ weight.T + layer.parts[0].bias, atol=1e-6)
        True
    """

    def __init__(self, in_features: Sequence[int], out_features: int) -> None:
        super().__init__()
        if not in_features or any(int(f) <= 0 for f in in_features):
            raise ValueError(f"in_features must be positive integers, got {list(in_features)!r}")
        self.parts = nn.ModuleList(
            nn.Linear(int(f), out_features, bias=i == 0) for i, f in enumerate(in_features)
        )
        # one fan-in for the whole layer, as nn.Linear over the concatenation would have
        bound = 1.0 / sum(int(f) for f in in_features) ** 0.5
        for part in self.parts:
            nn.init.uniform_(part.weight, -bound, bound)
        nn.init.uniform_(self.parts[0].bias, -bound, bound)

    def forward(self, *parts: Tensor) -> Tensor:
        if len(parts) != len(self.parts):
            raise ValueError(f"expected {len(self.parts)} parts, got {len(parts)}")
        if len({x.shape[:-1] for x in parts}) == 1:  # nothing to broadcast: one matmul
            weight = torch.cat([layer.weight for layer in self.parts], -1)
            return nn.functional.linear(torch.cat(parts, -1), weight, self.parts[0].bias)
        out = self.parts[0](parts[0])
        for layer, x in zip(self.parts[1:], parts[1:]):
            # ``out`` is this call's own buffer: once it has the full broadcast shape the
            # parts are added into it in place (no new buffer per part; autograd-safe, as
            # neither addition needs it for its gradient)
            in_place = out.shape == torch.broadcast_shapes(out.shape, x.shape[:-1] + out.shape[-1:])
            if layer.in_features == 1:  # a fused broadcast x * w: a matmul over K=1 is slow
                w = layer.weight[:, 0]
                out = out.addcmul_(x, w) if in_place else torch.addcmul(out, x, w)
            else:
                out = out.add_(layer(x)) if in_place else out + layer(x)
        return out


class PairEncoder(nn.Module):
    """An MLP over pairs of entities whose first layer is a :class:`FactorizedLinear`.

    Args:
        in_features: the feature length of each part.
        num_cells: hidden sizes; the output has ``num_cells[-1]`` features, after the
            activation.
        activation_class: the hidden activation.

    Examples:
        >>> encoder = PairEncoder([5, 4], [16, 8], nn.ReLU)
        >>> encoder(torch.rand(3, 7, 1, 5), torch.rand(3, 7, 2, 4)).shape
        torch.Size([3, 7, 2, 8])
    """

    def __init__(
        self, in_features: Sequence[int], num_cells: Sequence[int], activation_class: type[nn.Module]
    ) -> None:
        super().__init__()
        cells = list(num_cells)
        if not cells:
            raise ValueError("num_cells must name at least one hidden layer")
        self.first = FactorizedLinear(in_features, cells[0])
        layers: list[nn.Module] = [activation_class()]
        for a, b in zip(cells[:-1], cells[1:]):
            layers += [nn.Linear(a, b), activation_class()]
        self.rest = nn.Sequential(*layers)
        self.out_features = cells[-1]

    def forward(self, *parts: Tensor) -> Tensor:
        return self.rest(self.first(*parts))


def own_slot_encodings(encoder: PairEncoder, own: Tensor, slots: Tensor) -> tuple[Tensor, Tensor]:
    """``(alpha [*, N, R], e [*, R, H])``: each sensor's slot encoded at its own UAV,
    ``e_r = encoder(own_n(r), slot_n(r),r)``, from a UAV observation split into ``own``
    ``[*, N, 3]`` and ``slots`` ``[*, N, R, per]`` (:func:`split_uav_observation`).

    A sensor's block is non-zero in its own UAV's observation only (alpha_n,r, the
    block's first entry, is 1 there and every entry 0 elsewhere), so the encoder runs on
    the R own slots, found from alpha, rather than on all N x R: the same function, N
    times fewer rows. ``alpha @ e`` sums the encodings of each UAV's own sensors.

    Examples:
        >>> encoder = PairEncoder([3, 2], [4], nn.ReLU)
        >>> own = torch.rand(1, 2, 3)
        >>> slots = torch.zeros(1, 2, 3, 2)
        >>> slots[0, 0, 0] = slots[0, 1, 1] = slots[0, 1, 2] = torch.tensor([1.0, 0.5])
        >>> alpha, encoded = own_slot_encodings(encoder, own, slots)
        >>> alpha.tolist(), encoded.shape
        ([[[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]]], torch.Size([1, 3, 4]))
        >>> torch.allclose(encoded[0, 2], encoder(own[0, 1], slots[0, 1, 2]))
        True
    """
    # contiguous, as batched matmuls over a strided operand fall back to one copy per
    # batch entry
    alpha = slots[..., 0].contiguous()
    return alpha, encoder(alpha.transpose(-1, -2) @ own, slots.sum(-3))


def softmax_over_choices(scores: Tensor) -> Tensor:
    """``torch.softmax(scores, -1)`` for a short last dimension (the N UAVs a sensor
    chooses from), computed over the transposed view: on the CPU a softmax over a
    dimension of a few entries runs one short row at a time, over a strided dimension
    it is vectorized across the rows (docs/learning.md, "Speed", measures the two).

    Examples:
        >>> scores = torch.tensor([[0.0, 1.0, 2.0], [5.0, 5.0, 5.0]])
        >>> softmax_over_choices(scores)   # each row: exp(s_k) / sum_j exp(s_j)
        tensor([[0.0900, 0.2447, 0.6652],
                [0.3333, 0.3333, 0.3333]])
    """
    if scores.dim() < 2:
        return torch.softmax(scores, -1)
    return torch.softmax(scores.transpose(-1, -2), -2).transpose(-1, -2)


def one_hot_choice(scores: Tensor) -> Tensor:
    """The one-hot of ``argmax(scores, -1)`` in the scores' dtype (ties: the lowest index).

    Examples:
        >>> one_hot_choice(torch.tensor([[0.2, 0.9, -0.1], [1.0, 1.0, 0.0]]))
        tensor([[0., 1., 0.],
                [1., 0., 0.]])
    """
    return nn.functional.one_hot(scores.argmax(-1), scores.shape[-1]).to(scores.dtype)


def straight_through_one_hot(scores: Tensor, temperature: float) -> Tensor:
    """The one-hot of ``argmax(scores)`` forward, the gradient of
    ``softmax(scores / temperature)`` backward (ties: the lowest index, as the
    environment's offloading decision).

    Examples:
        >>> scores = torch.tensor([[0.2, 0.9, -0.1]], requires_grad=True)
        >>> out = straight_through_one_hot(scores, 1.0)
        >>> out
        tensor([[0., 1., 0.]], grad_fn=<AddBackward0>)
        >>> (out * torch.tensor([1.0, 2.0, 3.0])).sum().backward()
        >>> soft = torch.softmax(scores.detach(), -1)  # d/ds of sum_k c_k softmax_k
        >>> expected = soft * (torch.tensor([1.0, 2.0, 3.0]) - (soft * torch.tensor([1.0, 2.0, 3.0])).sum())
        >>> torch.allclose(scores.grad, expected)
        True
    """
    if not temperature > 0:
        raise ValueError(f"temperature must be positive, got {temperature!r}")
    soft = softmax_over_choices(scores / temperature)
    return one_hot_choice(scores) - soft.detach() + soft
