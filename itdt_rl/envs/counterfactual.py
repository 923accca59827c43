"""The slot's reward had one sensor offloaded elsewhere, everything else as it was.

A difference reward (Wolpert and Tumer's "aristocrat utility"): for each sensor r and each
UAV m, the slot's reward with n(r) replaced by m and every other action (the other
sensors' choices, every UAV's weights and flight) held. The slot is deterministic given
the state and the actions (docs/model.md, "One slot t"), so the environment's own slot
functions give it exactly; :class:`SlotModel` reads a batch of transitions for them. It is
what a learner that knows the slot's model can credit a sensor with
(``algo.objective.sensor_advantage=difference``): its choice's effect on this slot's
reward alone, free of the other 39 sensors' sampling.

All ``R x N`` alternatives of a slot are evaluated at once as a ``[*B, R, N]`` batch of
slots (``R`` sensors each), in chunks of the leading samples that bound the memory.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torch import Tensor

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.observation import STATE_KEYS
from itdt_rl.envs.physics import _evaluate_slot, offloading_decision, own_squared_distance

#: Samples evaluated at once: ``chunk x R x N`` slots of ``R`` sensors (at R=40, N=5 a
#: chunk of 64 is 512k entries a tensor).
CHUNK = 64


def counterfactual_rewards(
    uav_index: Tensor,
    uav_action: Tensor,
    sensor_position: Tensor,
    uav_position: Tensor,
    frequency: Tensor,
    data_size: Tensor,
    s_max: Tensor,
    f_max: Tensor,
    config: ITDTConfig,
    chunk: int = CHUNK,
) -> Tensor:
    """The slot's reward ``[*B, R, N]`` had sensor r offloaded to UAV m, the rest held.

    Entry ``[..., r, n(r)]`` is the slot's reward as it was. Arguments as
    :func:`~itdt_rl.envs.physics.evaluate_slot`'s, with ``uav_index`` n(r) ``[*B, R]``.

    Examples:
        One UAV at a sensor with no data to send, a second 1 km away; both run 500 steps
        at 250 steps/s (the weights +1 ask for S^max): on the first the task takes 2 s
        (utility 100 - 5 * 2 = 90), on the second 2 s plus sending nothing, also 90;
        with two sensors on one UAV each waits for both (makespan 4 s): 2 * (100 - 20).

        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=2)
        >>> out = counterfactual_rewards(
        ...     torch.tensor([[0, 1]]), torch.ones(1, 2, 4), torch.zeros(1, 2, 2),
        ...     torch.tensor([[[0.0, 0.0], [1000.0, 0.0]]]), torch.full((1, 2), 250.0),
        ...     torch.zeros(1, 2), torch.full((1, 2), 500.0), torch.full((1, 2), 100.0), cfg)
        >>> out[0]  # sensor 0 to UAV 0 (as it was: 90 + 90), to UAV 1 (both there: 160)
        tensor([[180., 160.],
                [160., 180.]])
    """
    if chunk < 1:
        raise ValueError(f"chunk must be a positive number of samples, got {chunk!r}")
    batch = uav_index.shape[:-1]
    r, n = config.num_sensors, config.num_uavs
    flat = [t.reshape(-1, *t.shape[len(batch):]) for t in
            (uav_index, uav_action, sensor_position, uav_position, frequency, data_size,
             s_max, f_max)]
    own = torch.eye(r, dtype=torch.bool, device=uav_index.device).unsqueeze(-2)  # [R, 1, R]
    alternative = torch.arange(n, device=uav_index.device).view(n, 1)  # [N, 1]
    out = []
    for start in range(0, flat[0].shape[0], chunk):
        index, action, sensors, uavs, freq, data, smax, fmax = (
            t[start:start + chunk] for t in flat)
        c = index.shape[0]
        moved = torch.where(own, alternative, index.view(c, 1, 1, r))  # [c, R, N, R]

        def alternatives(t: Tensor) -> Tensor:  # [c, ...] -> [c, R, N, ...], no copy
            return t.view(c, 1, 1, *t.shape[1:]).expand(c, r, n, *t.shape[1:])

        squared = own_squared_distance(alternatives(uavs), sensors.view(c, 1, 1, r, 2), moved,
                                       config.altitude)
        outcome = _evaluate_slot(moved, squared, alternatives(action), alternatives(freq),
                                 alternatives(data), alternatives(smax), alternatives(fmax),
                                 config)
        out.append(outcome.reward.squeeze(-1))
    return torch.cat(out).view(*batch, r, n)


class SlotModel:
    """The counterfactual rewards of a batch of transitions (:func:`counterfactual_rewards`
    of their state, their sensors' choices and their UAVs' actions).

    Args:
        config: the environment config the transitions come from.

    Examples:
        >>> from itdt_rl.envs import ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> td = env.rollout(2)
        >>> rewards = SlotModel(env.config)(td)   # [B, T, R, N]
        >>> chosen = offloading_decision(td["sensor", "action"]).unsqueeze(-1)
        >>> torch.allclose(rewards.gather(-1, chosen)[..., 0, :], td["next", "reward"])
        True
    """

    def __init__(self, config: ITDTConfig) -> None:
        if not isinstance(config, ITDTConfig):
            raise ValueError(f"SlotModel needs an ITDTConfig, got {type(config).__name__}")
        self.config = config

    @torch.no_grad()
    def __call__(self, transitions: TensorDictBase) -> Tensor:
        state = {name: transitions.get(key) for name, key in STATE_KEYS.items()}
        index = offloading_decision(transitions.get(("sensor", "action")))
        return counterfactual_rewards(index, transitions.get(("uav", "action")),
                                      config=self.config, **state)
