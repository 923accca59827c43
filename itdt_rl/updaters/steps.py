"""Optimizer steps that the off-policy and on-policy updaters share."""
from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn


def group_learning_rates(actor_lr: float, sensor_actor_lr: float | None, critic_lr: float,
                         groups: tuple[str, ...] = ("sensor", "uav")) -> dict[str, float]:
    """Each group's actor rate (the sensors' own where given), after checking that every
    rate is positive; ``critic_lr`` is only checked.

    Examples:
        >>> group_learning_rates(1e-4, 3e-4, 1e-3)
        {'sensor': 0.0003, 'uav': 0.0001}
        >>> group_learning_rates(1e-4, None, 0.0)
        Traceback (most recent call last):
        ...
        ValueError: critic_lr must be positive, got 0.0
    """
    lrs = dict.fromkeys(groups, actor_lr)
    if sensor_actor_lr is not None:
        lrs["sensor"] = sensor_actor_lr
    for name, value in (("actor_lr", actor_lr), ("critic_lr", critic_lr),
                        ("sensor_actor_lr", lrs["sensor"])):
        if not value > 0:
            raise ValueError(f"{name} must be positive, got {value!r}")
    return lrs


def check_round_options(shuffle: bool, max_grad_norm: float | None) -> None:
    """Refuses a ``shuffle`` that is not a boolean (``"no"`` would be truthy: shuffled
    rounds) and a ``max_grad_norm`` that is not positive (``clip_grad_norm_`` with a
    negative norm flips the gradients' sign: ascent).

    Examples:
        >>> check_round_options(True, None)
        >>> check_round_options(False, -1.0)
        Traceback (most recent call last):
        ...
        ValueError: max_grad_norm must be positive or None, got -1.0
    """
    if not isinstance(shuffle, bool):
        raise ValueError(  # noqa: TRY004 (a config error: ValueError, like every config error)
            f"shuffle must be a boolean, got {shuffle!r}")
    if max_grad_norm is not None and not max_grad_norm > 0:
        raise ValueError(f"max_grad_norm must be positive or None, got {max_grad_norm!r}")


def adam(params, lr: float) -> torch.optim.Adam:
    """Adam with its fused kernel: one pass over all parameters instead of a loop over
    the tensors, the same update up to float rounding (docs/learning.md, "Speed").

    Examples:
        >>> adam(nn.Linear(2, 1).parameters(), 1e-3).defaults["fused"]
        True
    """
    return torch.optim.Adam(list(params), lr=lr, fused=True)


def clipped_step(optimizer: torch.optim.Optimizer, max_grad_norm: float | None) -> None:
    """Clips the optimizer's gradient norm to ``max_grad_norm`` (``None``: no clipping),
    then steps it.

    Examples:
        >>> layer = nn.Linear(1, 1, bias=False); _ = layer.weight.data.fill_(0.0)
        >>> optimizer = torch.optim.SGD(layer.parameters(), lr=1.0)
        >>> layer.weight.grad = torch.tensor([[-10.0]])
        >>> clipped_step(optimizer, 2.0); round(layer.weight.item(), 4)   # the gradient clipped to norm 2
        2.0
    """
    if max_grad_norm is not None:
        params = [p for g in optimizer.param_groups for p in g["params"]]
        nn.utils.clip_grad_norm_(params, max_grad_norm)
    optimizer.step()


#: How much :func:`adapt_rate` divides or multiplies a rate by, and the lowest fraction
#: of its configured rate it may reach.
RATE_FACTOR, RATE_FLOOR = 1.5, 0.01


def adapt_rate(optimizer: torch.optim.Optimizer, kl: float, desired_kl: float,
               base_lr: float) -> float:
    """A rate that keeps a measured KL near a desired one (the adaptive schedule of
    rsl_rl's and rl_games' PPO): every parameter group's rate divided by :data:`RATE_FACTOR` when
    ``kl`` exceeds twice ``desired_kl``, multiplied by it when ``kl`` is under half of
    it, and kept within ``[RATE_FLOOR * base_lr, base_lr]`` (the configured rate is the
    most it takes); returns the new rate. The rate is the optimizer's, so a checkpoint of
    its state holds it.

    Examples:
        >>> optimizer = torch.optim.SGD(nn.Linear(1, 1).parameters(), lr=0.01)
        >>> [round(adapt_rate(optimizer, kl, 0.02, 0.01), 6) for kl in (0.05, 0.05, 0.02, 0.001)]
        [0.006667, 0.004444, 0.004444, 0.006667]
        >>> round(adapt_rate(optimizer, 0.001, 0.02, 0.01), 6)   # never above the configured rate
        0.01
    """
    lr = optimizer.param_groups[0]["lr"]
    if kl > 2.0 * desired_kl:
        lr = lr / RATE_FACTOR
    elif kl < 0.5 * desired_kl:
        lr = lr * RATE_FACTOR
    lr = min(max(lr, RATE_FLOOR * base_lr), base_lr)
    for group in optimizer.param_groups:
        group["lr"] = lr
    return lr


def has_per_agent_parameters(body: nn.Module) -> bool:
    """Whether a group's actor body holds one network per agent (stacked parameters).

    Examples:
        >>> from torchrl.modules import MultiAgentMLP
        >>> has_per_agent_parameters(MultiAgentMLP(2, 1, 3, centralized=False, share_params=False))
        True
    """
    return not getattr(body, "share_params", True)


def step_one_agent(optimizer: torch.optim.Optimizer, step: Callable[[], None], agent: int,
                   n_agents: int) -> None:
    """Runs ``step`` (a backward and an optimizer step) but keeps every agent's slice of the
    stacked per-agent parameters, and of Adam's moments, except ``agent``'s; the shared
    step counter still advances.

    Examples:
        >>> weight = nn.Parameter(torch.zeros(3, 1))
        >>> optimizer = torch.optim.SGD([weight], lr=1.0)
        >>> def step():
        ...     optimizer.zero_grad(); (-weight.sum()).backward(); optimizer.step()
        >>> step_one_agent(optimizer, step, 1, 3); weight.squeeze(-1).tolist()
        [0.0, 1.0, 0.0]
    """
    params = [p for g in optimizer.param_groups for p in g["params"]]
    keep = torch.ones(n_agents, dtype=torch.bool)
    keep[agent] = False
    saved = []
    for p in params:
        state = optimizer.state.get(p, {})
        moments = {k: v[keep].clone() for k, v in state.items() if k != "step" and v.dim() > 0}
        saved.append((p, p.data[keep].clone(), moments))
    step()
    for p, data, moments in saved:
        p.data[keep] = data
        for k, v in moments.items():
            optimizer.state[p][k][keep] = v
