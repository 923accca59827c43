"""The slot of the ITDT model as batched tensor functions (spec steps 1-8).

Each function takes tensors with any leading batch dimensions ``*B`` and does one step
of the model's "One slot t" (docs/model.md); none loops over environments or agents.
:func:`evaluate_slot` chains steps 1-7; :func:`move_uavs` is step 8.

The step path is written for CPU throughput at large B: every per-sensor quantity is a
contiguous ``[*B, R]`` tensor (x and y are handled apart rather than as ``[..., 2]``
pairs, whose size-2 inner dimension defeats vectorization), temporaries are updated in
place, and the squared distance to each sensor's own UAV is computed once per slot for
both the rate and the UAV observation.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import Tensor

from itdt_rl.envs.config import ITDTConfig


def offloading_decision(sensor_action: Tensor) -> Tensor:
    """Step 1: each sensor offloads to the UAV of its highest score (ties: lowest index).

    Args:
        sensor_action: scores ``[*B, R, N]``.

    Returns:
        n(r), ``[*B, R]`` (int64).

    Examples:
        >>> offloading_decision(torch.tensor([[0.1, 0.9], [0.5, 0.5]]))
        tensor([1, 0])
    """
    # Both return the first maximal index. On CPU, max(dim).indices is ~1.5x faster on big
    # inputs, but opens a thread-parallel region even for tiny ones, which costs a whole
    # scheduler slice (ms) when the cores are busy; argmax does not.
    if sensor_action.numel() >= 1 << 16:
        return sensor_action.max(dim=-1).indices
    return sensor_action.argmax(dim=-1)


def assignment_matrix(uav_index: Tensor, num_uavs: int) -> Tensor:
    """alpha_{n,r} as a float ``[*B, N, R]`` matrix from n(r) ``[*B, R]``.

    Examples:
        >>> assignment_matrix(torch.tensor([1, 0, 1]), 2)
        tensor([[0., 1., 0.],
                [1., 0., 1.]])
    """
    uavs = torch.arange(num_uavs, device=uav_index.device)
    return (uav_index.unsqueeze(-2) == uavs.unsqueeze(-1)).to(torch.get_default_dtype())


def per_uav_sum(values: Tensor, uav_index: Tensor, num_uavs: int) -> Tensor:
    """Sums per-sensor ``values [*B, R]`` over each UAV's tasks: ``[*B, N]``.

    Examples:
        >>> per_uav_sum(torch.tensor([1.0, 2.0, 4.0]), torch.tensor([1, 0, 1]), 2)
        tensor([2., 5.])
    """
    out = values.new_zeros(*values.shape[:-1], num_uavs)
    return out.scatter_add_(-1, uav_index, values)


def distances(uav_position: Tensor, sensor_position: Tensor, altitude: float) -> Tensor:
    """3-D distances ``[*B, N, R]`` between UAVs at altitude H and ground sensors.

    Examples:
        >>> distances(torch.tensor([[0.0, 0.0]]), torch.tensor([[3.0, 4.0]]), 12.0)
        tensor([[13.]])
    """
    dx = uav_position[..., 0].unsqueeze(-1) - sensor_position[..., 0].unsqueeze(-2)
    dy = uav_position[..., 1].unsqueeze(-1) - sensor_position[..., 1].unsqueeze(-2)
    return dx.square_().add_(dy.square_()).add_(altitude**2).sqrt_()


def own_squared_distance(
    uav_position: Tensor, sensor_position: Tensor, uav_index: Tensor, altitude: float
) -> Tensor:
    """d^2_{n(r),r}: the squared 3-D distance of each sensor to its own UAV, ``[*B, R]``.

    Examples:
        >>> own_squared_distance(torch.tensor([[0.0, 0.0], [10.0, 0.0]]),
        ...                      torch.tensor([[3.0, 4.0]]), torch.tensor([0]), 12.0)
        tensor([169.])
    """
    dx = uav_position[..., 0].gather(-1, uav_index).sub_(sensor_position[..., 0])
    dy = uav_position[..., 1].gather(-1, uav_index).sub_(sensor_position[..., 1])
    return dx.square_().addcmul_(dy, dy).add_(altitude**2)


def _snr_at_1m(config: ITDTConfig) -> float:
    return config.transmit_power * config.channel_gain / config.noise_power


def _rate_from_squared_distance(squared_distance: Tensor, config: ITDTConfig) -> Tensor:
    # B log2(1 + c / d^2) = B / ln 2 * log1p(c / d^2); log1p keeps precision at small SNR.
    snr = _snr_at_1m(config) / squared_distance
    return snr.log1p_().mul_(config.bandwidth / math.log(2.0))


def channel_rate(distance: Tensor, config: ITDTConfig) -> Tensor:
    """Step 5: R = B log2(1 + P_r h0 d^-2 / sigma_0^2) in bits/s.

    Examples:
        >>> cfg = ITDTConfig()
        >>> rate = channel_rate(torch.tensor([100.0]), cfg)  # SNR = 0.1*1e-5/1e4/1e-13 = 1000
        >>> round(rate.item())  # 50e3 * log2(1001)
        498361
    """
    return _rate_from_squared_distance(distance.square(), config)


def allocate_steps(weight: Tensor, uav_index: Tensor, s_max: Tensor, config: ITDTConfig) -> Tensor:
    """Step 3: the inference steps S~_r of each task, ``[*B, R]``.

    Args:
        weight: w_{n(r),r} in [0, 1] of each sensor's task on its own UAV, ``[*B, R]``.
        uav_index: n(r), ``[*B, R]``.
        s_max: S_r^max, ``[*B, R]``.
        config: the environment config (allocation option, S^min, S_n).

    Examples:
        >>> cfg = ITDTConfig(num_uavs=1, num_sensors=2, uav_step_budget=600.0)
        >>> allocate_steps(torch.tensor([1.0, 0.5]), torch.tensor([0, 0]),
        ...                torch.tensor([400.0, 400.0]), cfg)  # 400 + 200 > 600: scaled
        tensor([400., 200.])
    """
    n, s_min = config.num_uavs, config.sensor_min_steps
    if config.allocation == "clipped":
        requested = (weight * (s_max - s_min)).add_(s_min) if s_min else weight * s_max
        total = per_uav_sum(requested, uav_index, n)
        scale = (config.uav_step_budget / total.clamp_min_(1e-12)).clamp_max_(1.0)
        return requested.mul_(scale.gather(-1, uav_index))
    # "normalized": the paper's eq. 20 literally; all-zero weights split evenly.
    total = per_uav_sum(weight, uav_index, n).gather(-1, uav_index)
    count = per_uav_sum(torch.ones_like(weight), uav_index, n).gather(-1, uav_index)
    share = torch.where(total > 0, weight / total.clamp_min(1e-12), 1.0 / count)
    return share.mul_(config.uav_step_budget)


def fidelity(steps: Tensor, s_max: Tensor, f_max: Tensor, config: ITDTConfig) -> Tensor:
    """Step 4: F_r = F^max clip((S~ - S^min)/(S^max - S^min), 0, 1).

    Examples:
        >>> fidelity(torch.tensor([250.0, 900.0]), torch.tensor([500.0, 500.0]),
        ...          torch.tensor([100.0, 100.0]), ITDTConfig())
        tensor([ 50., 100.])
    """
    s_min = config.sensor_min_steps
    if s_min:
        fraction = (steps - s_min).div_(s_max - s_min)
    else:
        fraction = steps / s_max
    return fraction.clamp_(0.0, 1.0).mul_(f_max)


class SlotOutcome(NamedTuple):
    """Per-slot diagnostics in SI units (the spec's public keys).

    Examples:
        >>> SlotOutcome._fields[:3]
        ('uav_index', 'steps', 'fidelity')
    """

    uav_index: Tensor  # [*B, R] n(r)
    steps: Tensor  # [*B, R] S~_r
    fidelity: Tensor  # [*B, R] F_r
    rate: Tensor  # [*B, R] R_{n(r),r} (bits/s)
    delay: Tensor  # [*B, R] D_r (s)
    penalty: Tensor  # [*B, R] rho_r
    makespan: Tensor  # [*B, N] D_n (s)
    utility: Tensor  # [*B, 1] U_t
    reward: Tensor  # [*B, 1] U_t - sum_r rho_r
    reward_share: Tensor  # [*B, N] sum over UAV n's tasks of phi1 F_r - phi2 D_r - rho_r


def evaluate_slot(
    sensor_action: Tensor,
    uav_action: Tensor,
    sensor_position: Tensor,
    uav_position: Tensor,
    frequency: Tensor,
    data_size: Tensor,
    s_max: Tensor,
    f_max: Tensor,
    config: ITDTConfig,
    uav_index: Tensor | None = None,
) -> SlotOutcome:
    """Steps 1-7 of a slot at the UAV positions of the slot.

    Args:
        sensor_action: a_r, ``[*B, R, N]`` in [-1, 1].
        uav_action: a_n, ``[*B, N, 2 + R]``; the weights are clipped to [-1, 1].
        sensor_position: q_r, ``[*B, R, 2]`` (m).
        uav_position: q_n,t, ``[*B, N, 2]`` (m).
        frequency: f_n, ``[*B, N]`` (steps/s).
        data_size: s_r,t, ``[*B, R]`` (bits).
        s_max: S_r^max, ``[*B, R]``.
        f_max: F_r^max, ``[*B, R]``.
        config: the environment config.
        uav_index: n(r) if the caller has already taken the offloading decision.

    Examples:
        >>> cfg = ITDTConfig(num_uavs=1, num_sensors=1)
        >>> out = evaluate_slot(torch.ones(1, 1), torch.ones(1, 3), torch.zeros(1, 2),
        ...                     torch.zeros(1, 2), torch.tensor([250.0]),
        ...                     torch.tensor([0.0]), torch.tensor([500.0]),
        ...                     torch.tensor([100.0]), cfg)
        >>> out.fidelity, out.delay  # 500 steps at 250 steps/s, no data to send
        (tensor([100.]), tensor([2.]))
        >>> out.utility  # 1 * 100 - 5 * 2
        tensor([90.])
    """
    if uav_index is None:
        uav_index = offloading_decision(sensor_action)
    squared = own_squared_distance(uav_position, sensor_position, uav_index, config.altitude)
    return _evaluate_slot(
        uav_index, squared, uav_action, frequency, data_size, s_max, f_max, config
    )


def _evaluate_slot(
    uav_index: Tensor,
    squared_distance: Tensor,
    uav_action: Tensor,
    frequency: Tensor,
    data_size: Tensor,
    s_max: Tensor,
    f_max: Tensor,
    config: ITDTConfig,
) -> SlotOutcome:
    """Steps 2-7 given n(r) and the squared distance of each sensor to its own UAV."""
    n = config.num_uavs
    weight = uav_action[..., 2:].gather(-2, uav_index.unsqueeze(-2)).squeeze(-2)
    weight = weight.clamp(-1.0, 1.0).add_(1.0).mul_(0.5)  # w = (a + 1) / 2 in [0, 1]
    steps = allocate_steps(weight, uav_index, s_max, config)
    fid = fidelity(steps, s_max, f_max, config)

    rate = _rate_from_squared_distance(squared_distance, config)
    task_delay = (data_size / rate).add_(steps / frequency.gather(-1, uav_index))
    makespan = per_uav_sum(task_delay, uav_index, n)
    delay = makespan.gather(-1, uav_index) if config.delay == "makespan" else task_delay

    penalty = (delay - config.deadline).clamp_min_(0.0)
    penalty.add_((config.sensor_min_fidelity - fid).clamp_min_(0.0))
    term = torch.mul(fid, config.phi_fidelity).sub_(delay, alpha=config.phi_delay)
    utility = term.sum(-1, keepdim=True)
    reward = utility - penalty.sum(-1, keepdim=True)
    share = per_uav_sum(term.sub_(penalty), uav_index, n)  # sums to the reward over n
    return SlotOutcome(uav_index, steps, fid, rate, delay, penalty, makespan, utility, reward, share)


def move_uavs(uav_action: Tensor, uav_position: Tensor, config: ITDTConfig) -> Tensor:
    """Step 8: theta = pi a[0], v = v_min + (a[1]+1)/2 (v_max - v_min), clipped to the area.

    Actions outside [-1, 1] are clipped first, so that v stays in [v_min, v_max].

    Examples:
        >>> cfg = ITDTConfig(num_uavs=1, num_sensors=1, uav_speed=(100.0, 100.0))
        >>> move_uavs(torch.tensor([[0.0, 0.0, 0.0]]), torch.tensor([[950.0, 10.0]]), cfg)
        tensor([[1000.,   10.]])
    """
    v_min, v_max = config.uav_speed
    action = uav_action[..., :2].clamp(-1.0, 1.0)
    heading = action[..., 0] * math.pi
    speed = action[..., 1].add(1.0).mul_(0.5 * (v_max - v_min)).add_(v_min)
    step = speed.mul_(config.slot_length)
    moved = uav_position + torch.stack((step * heading.cos(), step * heading.sin()), dim=-1)
    return moved.clamp_(0.0, config.area_size)
