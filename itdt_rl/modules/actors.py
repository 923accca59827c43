"""Per-group deterministic actors: one MLP per group (shared) or per agent."""
from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import MultiAgentMLP

from itdt_rl.modules.entities import one_hot_choice, softmax_over_choices

if TYPE_CHECKING:
    from itdt_rl.envs.config import ITDTConfig

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}
#: The hidden activation of every library network by default (``model.activation``).
ACTIVATION = "relu"
#: Each group's actor widths by default, whatever the actor's architecture
#: (``model.sensor_actor_cells``, ``model.actor_cells``). A sensor actor runs once per
#: sensor (R x batch rows), so it is kept small: at R=40 a 256-wide one costs more than the
#: critics.
ACTOR_CELLS = {"sensor": (32,), "uav": (64,)}


def activation_class(name: str) -> type[nn.Module]:
    """The module class of a hidden activation named in config.

    Examples:
        >>> activation_class("tanh").__name__
        'Tanh'
        >>> activation_class("gelu")
        Traceback (most recent call last):
        ...
        ValueError: activation must be one of ['elu', 'relu', 'tanh'], got 'gelu'
    """
    if name not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {name!r}")
    return ACTIVATIONS[name]


def group_dims(env_config: ITDTConfig, group: str) -> tuple[int, int, int]:
    """``(n_agents, observation_dim, action_dim)`` of ``group`` in ``env_config``.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> group_dims(ITDTConfig(num_uavs=2, num_sensors=3), "sensor")  # 5 own + 2 x 4
        (3, 13, 2)
    """
    if group == "sensor":
        return env_config.num_sensors, env_config.sensor_obs_dim, env_config.sensor_action_dim
    if group == "uav":
        return env_config.num_uavs, env_config.uav_obs_dim, env_config.uav_action_dim
    raise ValueError(f"group must be 'sensor' or 'uav', got {group!r}")


def _mlp_body(group: str, n_agents: int, observation_dim: int, action_dim: int,
              num_cells: Sequence[int] | None, activation: str, share_params: bool) -> MultiAgentMLP:
    if num_cells is None:  # the group's widths
        if group not in ACTOR_CELLS:
            raise ValueError(f"num_cells must be given for a group other than "
                             f"{sorted(ACTOR_CELLS)}, got {group!r}")
        num_cells = ACTOR_CELLS[group]
    return MultiAgentMLP(
        n_agent_inputs=observation_dim,
        n_agent_outputs=action_dim,
        n_agents=n_agents,
        centralized=False,
        share_params=share_params,
        depth=len(num_cells),
        num_cells=list(num_cells),
        activation_class=activation_class(activation),
    )


def mlp_actor(env_config: ITDTConfig, group: str, *, num_cells: Sequence[int] | None = None,
              activation: str = ACTIVATION, share_params: bool = True) -> MultiAgentMLP:
    """The paper's flat actor body of ``group`` (``model.<group>_actor=mlp``): a TorchRL
    :class:`~torchrl.modules.MultiAgentMLP` over one agent's observation.

    Args:
        env_config: the environment.
        group: ``"sensor"`` or ``"uav"``.

    Keyword Args:
        num_cells: hidden sizes; ``None``: the group's widths (:data:`ACTOR_CELLS`, those
            of its structured actor), so that switching the architecture keeps them.
        activation: hidden activation, one of ``relu``, ``tanh``, ``elu``.
        share_params: one network for the whole group (default) or one per agent.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> body = mlp_actor(ITDTConfig(num_uavs=2, num_sensors=3), "sensor")
        >>> body.num_cells, body(torch.rand(4, 3, 13)).shape
        ([32], torch.Size([4, 3, 2]))
    """
    return _mlp_body(group, *group_dims(env_config, group), num_cells, activation, share_params)


#: The softmax temperature of the Gumbel offloading heads (straight-through and sampled).
GUMBEL_TEMPERATURE = 1.0


class StraightThroughGumbelHead(nn.Module):
    """Turns offloading scores into a one-hot choice, with straight-through gradients.

    Forward: ``2 * one_hot(argmax(scores + g)) - 1`` in {-1, 1} (g: Gumbel noise, only
    in training mode and unless TorchRL's exploration type asks for a deterministic
    action, e.g. under ``set_exploration_type(ExplorationType.DETERMINISTIC)``);
    backward: the gradient of ``2 * softmax((scores + g) / temperature) - 1``. The environment's argmax of the
    output is the sampled choice, so the critic sees exactly the decision taken.

    Args:
        temperature: the softmax temperature of the backward pass.

    Examples:
        >>> head = StraightThroughGumbelHead().eval()
        >>> head(torch.tensor([[0.1, 0.7, -0.2]]))
        tensor([[-1.,  1., -1.]])
    """

    def __init__(self, temperature: float = GUMBEL_TEMPERATURE) -> None:
        super().__init__()
        if not temperature > 0:
            raise ValueError(f"temperature must be positive, got {temperature!r}")
        self.temperature = temperature

    def forward(self, scores: torch.Tensor) -> torch.Tensor:
        mode = exploration_type()
        if self.training and (mode is None or mode == ExplorationType.RANDOM):
            uniform = torch.rand_like(scores).clamp_(1e-10, 1.0 - 1e-10)
            scores = scores - torch.log(-torch.log(uniform))
        soft = softmax_over_choices(scores / self.temperature)
        return 2.0 * (one_hot_choice(scores) - soft.detach() + soft) - 1.0


class BodyAndHead(nn.Sequential):
    """An actor's network by name: its ``body`` (observations to unbounded actions, or
    bounded ones for a body with ``bounded_output``) then its ``head`` (to the actions).

    The contract that the updaters (a per-agent step reads ``body.share_params``) and the
    stochastic policy (a distribution in place of ``head``) rely on. It is an
    ``nn.Sequential`` of the two, so parameters are named ``0.*`` (body) and ``1.*``
    (head), as checkpoints have them.

    Examples:
        >>> net = BodyAndHead(nn.Linear(3, 2), nn.Tanh())
        >>> type(net.body).__name__, type(net.head).__name__, list(dict(net.named_parameters()))
        ('Linear', 'Tanh', ['0.weight', '0.bias'])
    """

    def __init__(self, body: nn.Module, head: nn.Module) -> None:
        super().__init__(body, head)

    @property
    def body(self) -> nn.Module:
        """The network before the head."""
        return self[0]

    @property
    def head(self) -> nn.Module:
        """The output layer: tanh, a Gumbel choice, a distribution, or nothing."""
        return self[1]


def actor_network(actor: nn.Module, group: str) -> BodyAndHead:
    """The :class:`BodyAndHead` of a group actor (a TensorDictModule around one).

    Raises:
        ValueError: naming the group, when the actor is not built that way.

    Examples:
        >>> actor = make_group_actor("uav", n_agents=2, observation_dim=4, action_dim=3)
        >>> type(actor_network(actor, "uav").head).__name__
        'Tanh'
    """
    network = getattr(actor, "module", None)
    if not isinstance(network, BodyAndHead):
        raise ValueError(f"the {group} actor must hold a BodyAndHead network (as "
                         f"make_group_actor builds it), got {type(network).__name__}")
    return network


def make_group_actor(
    group: str,
    *,
    n_agents: int,
    observation_dim: int,
    action_dim: int,
    share_params: bool = True,
    num_cells: Sequence[int] | None = None,
    activation: str = ACTIVATION,
    head: str = "tanh",
    gumbel_temperature: float = GUMBEL_TEMPERATURE,
    body: nn.Module | None = None,
) -> TensorDictModule:
    """A deterministic actor for every agent of ``group``, reading ``(group, "observation")``.

    Args:
        group: the group name (``"sensor"`` or ``"uav"``), the root of its keys.

    Keyword Args:
        n_agents: agents in the group.
        observation_dim: one agent's observation length.
        action_dim: one agent's action length.
        share_params: one network for the whole group (default) or one per agent
            (TorchRL's :class:`~torchrl.modules.MultiAgentMLP` either way).
        num_cells: hidden layer sizes of the MultiAgentMLP built when no ``body`` is
            given; ``None``: the group's (:data:`ACTOR_CELLS`).
        activation: hidden activation, one of ``relu``, ``tanh``, ``elu``.
        head: ``"tanh"`` (actions in [-1, 1]) or ``"gumbel"`` (a straight-through
            Gumbel-softmax one-hot, for the sensors' offloading choice).
        gumbel_temperature: temperature of the ``"gumbel"`` head.
        body: the network before the head, mapping ``[*B, n_agents, observation_dim]`` to
            ``[*B, n_agents, action_dim]`` (e.g. a structured actor of
            :mod:`itdt_rl.modules.set_actors`); ``None``: a
            :class:`~torchrl.modules.MultiAgentMLP` of ``num_cells``. A body with a true
            ``bounded_output`` attribute returns actions in [-1, 1] itself: no head.

    Returns:
        A module writing ``(group, "action")``, ``[*B, n_agents, action_dim]``.

    Examples:
        >>> from tensordict import TensorDict
        >>> actor = make_group_actor("sensor", n_agents=3, observation_dim=4, action_dim=2)
        >>> td = TensorDict({("sensor", "observation"): torch.rand(8, 3, 4)}, [8])
        >>> actor(td)["sensor", "action"].shape
        torch.Size([8, 3, 2])
    """
    activation_class(activation)
    if head not in ("tanh", "gumbel"):
        raise ValueError(f"head must be 'tanh' or 'gumbel', got {head!r}")
    for name, value in (("n_agents", n_agents), ("observation_dim", observation_dim),
                        ("action_dim", action_dim)):
        if not isinstance(value, int) or value <= 0:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if body is None:
        body = _mlp_body(group, n_agents, observation_dim, action_dim, num_cells, activation,
                         share_params)
    if getattr(body, "bounded_output", False):  # the body's outputs are actions already
        out = nn.Identity()
    else:
        out = nn.Tanh() if head == "tanh" else StraightThroughGumbelHead(gumbel_temperature)
    return TensorDictModule(
        BodyAndHead(body, out), in_keys=[(group, "observation")], out_keys=[(group, "action")]
    )

