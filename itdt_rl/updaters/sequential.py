"""The sequential (heterogeneous-agent) actor update of SU-HATD3 and HADDPG."""
from __future__ import annotations

from functools import partial

from tensordict import TensorDictBase

from itdt_rl.modules.actors import actor_network
from itdt_rl.updaters.base import ActorCriticUpdater
from itdt_rl.updaters.steps import has_per_agent_parameters, step_one_agent
from itdt_rl.updaters.units import Unit, union_mask


class SequentialUpdater(ActorCriticUpdater):
    """Updates the actors one unit at a time, each against its predecessors' new actions.

    For each unit in order: the joint action has this unit's actions live, the units
    already updated in this round re-computed with their new parameters, and the units not
    yet updated from their current parameters (``teammates="policy"``, the default) or
    from the replay batch (``teammates="buffer"``, HARL's off-policy choice); only this
    unit's optimizer steps. With the default order the UAV actors are trained against the
    sensor policy that was just improved (Li et al., SU-HATD3; Zhong et al., HARL,
    JMLR 2024).

    A per-agent unit of a group with one network per agent steps only that agent's slice
    of the stacked parameters (and of Adam's moments); the shared Adam step counter still
    advances for the group.

    See :class:`~itdt_rl.updaters.base.ActorCriticUpdater` for the arguments.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules import ModelConfig, build_critics, build_joint_policy
        >>> from itdt_rl.objectives import MultiGroupTD3Loss
        >>> cfg, model = ITDTConfig(num_uavs=2, num_sensors=3), ModelConfig([16], [16])
        >>> loss = MultiGroupTD3Loss(build_joint_policy(cfg, model), build_critics(cfg, model, 2))
        >>> updater = SequentialUpdater(loss, cfg, policy_delay=1)
        >>> batch = ITDTEnv(cfg, batch_size=[8], seed=0).rollout(2).reshape(-1)
        >>> sorted(updater.update(batch))
        ['loss_actor', 'loss_critic', 'q_max', 'q_mean', 'q_min', 'target_mean']
    """

    def update_actors(self, batch: TensorDictBase) -> float:
        done: list[Unit] = []
        losses = []
        for unit in self.round_units():
            live = unit.mask(self.n_agents)
            from_buffer = None
            if self.teammates == "buffer":
                updated = union_mask(done, self.n_agents)
                from_buffer = {g: ~(updated[g] | live[g]) for g in live}
            loss = self.unit_actor_loss(batch, unit, live, from_buffer)
            optimizer = self.actor_optimizers[unit.group]
            body = actor_network(self.loss.policy.actor(unit.group), unit.group).body
            if unit.agent is not None and has_per_agent_parameters(body):
                step_one_agent(optimizer, partial(self._step, optimizer, loss), unit.agent,
                               self.n_agents[unit.group])
            else:
                self._step(optimizer, loss)
            done.append(unit)
            losses.append(loss.item())
        return sum(losses) / len(losses)

