"""The simultaneous actor update of MATD3 and MADDPG."""
from __future__ import annotations

from tensordict import TensorDictBase

from itdt_rl.updaters.base import ActorCriticUpdater


class SimultaneousUpdater(ActorCriticUpdater):
    """Updates every actor against the same joint action, then steps all together.

    Each unit's loss has its own actions live and its teammates' actions from the replay
    batch (``teammates="buffer"``, MADDPG's choice and the default here) or from the
    current policy (``teammates="policy"``); the units' losses are summed, so each actor
    receives only the gradient of its own unit, and every optimizer steps once.

    See :class:`~itdt_rl.updaters.base.ActorCriticUpdater` for the arguments.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules import ModelConfig, build_critics, build_joint_policy
        >>> from itdt_rl.objectives import MultiGroupDDPGLoss
        >>> cfg, model = ITDTConfig(num_uavs=2, num_sensors=3), ModelConfig([16], [16])
        >>> loss = MultiGroupDDPGLoss(build_joint_policy(cfg, model), build_critics(cfg, model, 1))
        >>> updater = SimultaneousUpdater(loss, cfg, policy_delay=1, teammates="buffer")
        >>> batch = ITDTEnv(cfg, batch_size=[8], seed=0).rollout(2).reshape(-1)
        >>> "loss_actor" in updater.update(batch)
        True
    """

    def __init__(self, loss, env_config, *, teammates: str = "buffer", **kwargs) -> None:
        super().__init__(loss, env_config, teammates=teammates, **kwargs)

    def update_actors(self, batch: TensorDictBase) -> float:
        units = self.round_units()
        total = 0.0
        for unit in units:
            live = unit.mask(self.n_agents)
            from_buffer = {g: ~m for g, m in live.items()} if self.teammates == "buffer" else None
            loss = self.unit_actor_loss(batch, unit, live, from_buffer)
            total = total + loss
        for optimizer in self.actor_optimizers.values():
            optimizer.zero_grad(set_to_none=True)
        total.backward()
        for optimizer in self.actor_optimizers.values():
            self._clipped_step(optimizer)
        return total.item() / len(units)
