"""What the deterministic and the soft actor-critic losses share: centralized critics,
possibly with several value heads, regressed on a TD target (:class:`CentralCriticsLoss`)."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule
from torchrl.objectives.utils import _vmap_func


class CentralCriticsLoss(LossModule):
    """The base of the multi-group losses: the discount, the reward scale and the
    critics, run together with ``vmap`` over their stacked parameters.

    A critic may write K values ``[*, K]`` (one per UAV, say); with a reward of K terms
    each head is regressed on its own term, with one shared reward their sum is (see
    :class:`~itdt_rl.objectives.MultiGroupActorCriticLoss`). A critic that also writes
    ``"reward_prediction"`` has that part regressed on the scaled reward.

    Keyword Args:
        gamma: discount factor (the paper's 0.99).
        reward_scale: constant factor on the reward (the utility is in the hundreds).
        reward_key: what the critics regress on, read under ``"next"``: the shared
            ``"reward"`` or a reward of K terms such as ``("uav", "reward_share")``
            (:data:`itdt_rl.envs.REWARD_KEYS`); the key ``reward`` of :meth:`set_keys`.

    Examples:
        >>> CentralCriticsLoss(gamma=0.9).reward_scale
        0.01
        >>> CentralCriticsLoss(gamma=1.5)
        Traceback (most recent call last):
        ...
        ValueError: gamma must be in [0, 1], got 1.5
    """

    def __init__(self, *, gamma: float = 0.99, reward_scale: float = 0.01,
                 reward_key: NestedKey = "reward") -> None:
        super().__init__()
        if reward_key != "reward":
            self.set_keys(reward=reward_key)
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma!r}")
        if not reward_scale > 0:
            raise ValueError(f"reward_scale must be positive, got {reward_scale!r}")
        self.gamma = float(gamma)
        self.reward_scale = float(reward_scale)

    def _functional_critics(
        self, qvalue_network: TensorDictModule | list[TensorDictModule], num_critics: int
    ) -> None:
        """Stacks the critics' parameters (and their targets) as ``qvalue_network_params``
        (``num_qvalue_nets`` of them, TorchRL's name): a list of ``num_critics``
        independently initialized critics, or one critic expanded (resampled)
        ``num_critics`` times."""
        critics = list(qvalue_network) if isinstance(qvalue_network, (list, tuple)) else None
        n = num_critics
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"num_critics must be a positive integer, got {n!r}")
        if critics is not None and len(critics) != n:
            raise ValueError(f"got {len(critics)} critics for num_critics={n}")
        if critics is not None and len(critics) == 1:
            # TensorDict.from_modules cannot stack a single module into a leaf parameter;
            # expanding one module resamples it in its own init range, as TorchRL does.
            critics = critics[0]
        self.convert_to_functional(critics if critics is not None else qvalue_network,
                                   "qvalue_network", n, create_target_params=True)
        self.num_qvalue_nets = n
        self._vmap_qvalue = _vmap_func(self.qvalue_network, randomness="different")

    def _critics(self, tensordict: TensorDictBase, params: TensorDictBase) -> TensorDictBase:
        """Every critic's outputs, ``[num_qvalue_nets, *batch]``."""
        td = tensordict.select(*self.qvalue_network.in_keys).expand(
            self.num_qvalue_nets, *tensordict.batch_size
        )
        return self._vmap_qvalue(td, params)

    @property
    def _splits_reward(self) -> bool:
        return self.tensor_keys.reward_prediction in self.qvalue_network.out_keys

    @staticmethod
    def _match_heads(value: torch.Tensor, width: int) -> torch.Tensor:
        """The critics' heads ``[..., K]`` as ``width`` values: themselves, or their sum
        when the reward is one shared scalar (``width == 1``)."""
        if value.shape[-1] == width:
            return value
        if width == 1:
            return value.sum(-1, keepdim=True)
        raise ValueError(
            f"a critic with {value.shape[-1]} heads cannot learn a reward of {width} terms"
        )

    @staticmethod
    def _lowest_total(values: torch.Tensor) -> torch.Tensor:
        """The heads ``[*batch, K]`` of the critic whose total is lowest (TD3's min; per
        head when K is 1), from every critic's ``[num_qvalue_nets, *batch, K]``."""
        lowest = values.sum(-1, keepdim=True).argmin(0, keepdim=True)
        return values.gather(0, lowest.expand(1, *values.shape[1:]))[0]

    def _lowest_target_value(self, next_td: TensorDictBase, heads: int) -> torch.Tensor:
        """The target critics' values of ``next_td`` as ``heads`` values, of the critic
        whose total is lowest."""
        next_values = self._critics(next_td, self.target_qvalue_network_params)
        return self._lowest_total(
            self._match_heads(next_values.get(self.tensor_keys.state_action_value), heads))

    def _td_target(self, tensordict: TensorDictBase, reward: torch.Tensor,
                   next_value: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The scaled reward and ``y = reward_scale * r + gamma * (1 - terminated) * V'``."""
        terminated = tensordict.get(("next", self.tensor_keys.terminated))
        scaled = self.reward_scale * reward
        return scaled, scaled + self.gamma * (~terminated) * next_value

    def _regression(
        self, tensordict: TensorDictBase, scaled: torch.Tensor, target: torch.Tensor
    ) -> tuple[torch.Tensor, dict]:
        """Every critic regressed on ``target`` (its reward head, if any, on ``scaled``)."""
        heads = target.shape[-1]
        out = self._critics(tensordict, self.qvalue_network_params)
        pred = self._match_heads(out.get(self.tensor_keys.state_action_value), heads)
        if self._splits_reward:  # the reward head on the reward, the rest on gamma Q'
            reward_pred = self._match_heads(out.get(self.tensor_keys.reward_prediction), heads)
            error = (reward_pred - scaled).square() + (pred - reward_pred - target + scaled).square()
        else:
            error = (pred - target).square()
        loss = error.sum(-1).mean(-1).sum(0)
        return loss, {"pred_value": pred.detach().sum(-1), "target_value": target.sum(-1)}
