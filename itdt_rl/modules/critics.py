"""Centralized critics over the joint observation and joint action of both groups."""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import MLP

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.modules.actors import ACTIVATION, activation_class

#: Every critic's hidden sizes by default, whatever its architecture (``model.critic_cells``:
#: the pooled critic's per-UAV heads, the flat critic's MLP).
CRITIC_CELLS = (64, 64)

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

    The library builds it with :func:`make_central_critic` (``model.critic=mlp``), whose
    signature holds the defaults.

    Examples:
        >>> critic = CentralCritic(input_dim=2 * 3 + 1 * 4 + 2 * 1 + 1 * 2, num_cells=(8,),
        ...                        activation="relu")
        >>> critic(torch.rand(5, 2, 3), torch.rand(5, 1, 4), torch.rand(5, 2, 1),
        ...        torch.rand(5, 1, 2)).shape
        torch.Size([5, 1])
    """

    #: one value: the critic of the one shared reward
    value_heads = 1

    def __init__(self, input_dim: int, num_cells: Sequence[int], activation: str) -> None:
        super().__init__()
        self.mlp = MLP(
            in_features=input_dim,
            out_features=1,
            num_cells=list(num_cells),
            activation_class=activation_class(activation),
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
    config: ITDTConfig, *, num_cells: Sequence[int] = CRITIC_CELLS, activation: str = ACTIVATION
) -> TensorDictModule:
    """The critic of ``model.critic=mlp``, the paper's: a :class:`CentralCritic` for the
    ITDT groups, writing ``"state_action_value"``, ``[*, 1]``.

    Keyword Args:
        num_cells: hidden layer sizes (``model.critic_cells``).
        activation: hidden activation (``model.activation``).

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
