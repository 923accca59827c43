"""What each sensor is credited with under the PPO objective, as tensor functions of
GAE's and the slot model's outputs (:class:`~itdt_rl.objectives.ppo.MultiGroupPPOLoss`
reads the batch and calls these; the choices are
:data:`~itdt_rl.objectives.ppo_arguments.SENSOR_ADVANTAGES`).

Shapes: ``chosen`` is each sensor's sampled UAV n(r) ``[*B, R, 1]``, ``per_uav`` GAE's
per-UAV advantage ``[*B, N, 1]``, ``rewards`` the slot's counterfactual rewards
``[*B, R, N]`` (:class:`~itdt_rl.envs.counterfactual.SlotModel`).
"""
from __future__ import annotations

from torch import Tensor


def standardized(advantage: Tensor) -> Tensor:
    """Zero mean, unit standard deviation over the whole batch (MAPPO's normalization).

    Examples:
        >>> import torch
        >>> standardized(torch.tensor([1.0, 3.0])).tolist()
        [-0.7071067690849304, 0.7071067690849304]
    """
    return (advantage - advantage.mean()) / advantage.std().clamp_min(1e-4)


def credit_from_uavs(per_uav: Tensor, chosen: Tensor, kind: str,
                     mode: Tensor | None = None) -> Tensor:
    """Each sensor's advantage ``[*B, R, 1]`` from the UAVs' ``per_uav``: the team's
    (``"team"``, the sum over the UAVs), its offloaded UAV's (``"offloaded"``), or that
    plus the collecting policy's ``mode`` UAV's where the sample left it (``"pair"``).

    Examples:
        Two UAVs with advantages 1 and 10; sensor 0 sampled UAV 1, sensor 1 UAV 0, and
        the mode of both is UAV 0:

        >>> import torch
        >>> per_uav, chosen = torch.tensor([[1.0], [10.0]]), torch.tensor([[1], [0]])
        >>> credit_from_uavs(per_uav, chosen, "team").tolist()
        [[11.0], [11.0]]
        >>> credit_from_uavs(per_uav, chosen, "offloaded").tolist()
        [[10.0], [1.0]]
        >>> credit_from_uavs(per_uav, chosen, "pair", mode=torch.tensor([[0], [0]])).tolist()
        [[11.0], [1.0]]
    """
    if kind == "team":
        return per_uav.sum(-2, keepdim=True).expand_as(chosen)
    per_uav = per_uav.squeeze(-1).unsqueeze(-2).expand(*chosen.shape[:-1], per_uav.shape[-2])
    advantage = per_uav.gather(-1, chosen)
    if kind == "pair":  # and the mode's, where the sample left it
        advantage = advantage + (chosen != mode) * per_uav.gather(-1, mode)
    return advantage


def difference_credit(rewards: Tensor, probs: Tensor, chosen: Tensor) -> Tensor:
    """``U(n(r)) - sum_m pi_r(m) U(m)`` ``[*B, R, 1]``: the slot's reward as it was minus
    its expectation over sensor r's own choice under ``probs`` ``[*B, R, N]``, every other
    action held (a difference reward).

    Examples:
        One sensor, rewards 4 and 8 had it offloaded to UAV 0 or 1, a policy of 3/4 on
        UAV 0 (expectation 5): choosing UAV 1 is worth +3, UAV 0 -1.

        >>> import torch
        >>> rewards, probs = torch.tensor([[4.0, 8.0]]), torch.tensor([[0.75, 0.25]])
        >>> difference_credit(rewards, probs, torch.tensor([[1]])).tolist()
        [[3.0]]
        >>> difference_credit(rewards, probs, torch.tensor([[0]])).tolist()
        [[-1.0]]
    """
    return rewards.gather(-1, chosen) - (probs * rewards).sum(-1, keepdim=True)
