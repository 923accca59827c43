"""Centralized critics over the joint observation and joint action of both groups."""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import MLP

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.modules.actors import ACTIVATIONS

#: The joint input of a centralized critic, in order.
CRITIC_IN_KEYS = [
    ("sensor", "observation"),
    ("uav", "observation"),
    ("sensor", "action"),
    ("uav", "action"),
]


class CentralCritic(nn.Module):
    """Q(o, a): an MLP over every agent's observation and action, flattened and joined.

    Args:
        input_dim: the length of the joined input (see :func:`critic_input_dim`).
        num_cells: hidden layer sizes.
        activation: hidden activation, one of ``relu``, ``tanh``, ``elu``.

    Examples:
        >>> critic = CentralCritic(input_dim=2 * 3 + 1 * 4 + 2 * 1 + 1 * 2, num_cells=(8,))
        >>> critic(torch.rand(5, 2, 3), torch.rand(5, 1, 4), torch.rand(5, 2, 1),
        ...        torch.rand(5, 1, 2)).shape
        torch.Size([5, 1])
    """

    def __init__(
        self, input_dim: int, num_cells: Sequence[int] = (256, 256), activation: str = "relu"
    ) -> None:
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(
                f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}"
            )
        self.mlp = MLP(
            in_features=input_dim,
            out_features=1,
            num_cells=list(num_cells),
            activation_class=ACTIVATIONS[activation],
        )

    def forward(self, *group_tensors: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat([t.flatten(-2) for t in group_tensors], dim=-1))


def critic_input_dim(config: ITDTConfig) -> int:
    """The joined length of every sensor's and UAV's observation and action.

    Examples:
        >>> critic_input_dim(ITDTConfig())  # 40*25 + 5*283 + 40*5 + 5*42
        2825
    """
    r, n = config.num_sensors, config.num_uavs
    return (
        r * config.sensor_obs_dim
        + n * config.uav_obs_dim
        + r * config.sensor_action_dim
        + n * config.uav_action_dim
    )


def make_central_critic(
    config: ITDTConfig, *, num_cells: Sequence[int] = (256, 256), activation: str = "relu"
) -> TensorDictModule:
    """A centralized critic for the ITDT groups, writing ``"state_action_value"``.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> td = env.rand_step(env.reset())
        >>> make_central_critic(env.config, num_cells=(16,))(td)["state_action_value"].shape
        torch.Size([4, 1])
    """
    return TensorDictModule(
        CentralCritic(critic_input_dim(config), num_cells, activation),
        in_keys=list(CRITIC_IN_KEYS),
        out_keys=["state_action_value"],
    )


def make_twin_critics(
    config: ITDTConfig,
    num_critics: int = 2,
    *,
    num_cells: Sequence[int] = (256, 256),
    activation: str = "relu",
) -> list[TensorDictModule]:
    """``num_critics`` independently initialized centralized critics (2 for TD3's twins).

    Examples:
        >>> critics = make_twin_critics(ITDTConfig(num_uavs=2, num_sensors=3), num_cells=(4,))
        >>> len(critics), critics[0] is critics[1]
        (2, False)
    """
    if not isinstance(num_critics, int) or num_critics < 1:
        raise ValueError(f"num_critics must be a positive integer, got {num_critics!r}")
    return [
        make_central_critic(config, num_cells=num_cells, activation=activation)
        for _ in range(num_critics)
    ]
