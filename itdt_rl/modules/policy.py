"""The joint policy: sensor actors -> offloading decision -> UAV observation -> UAV actors.

The UAV observation depends on the sensors' actions, so the joint action is always built
in the order of a slot, and the UAV observation is rebuilt from whatever sensor actions
the joint action holds: fresh policy outputs, perturbed ones, or replayed ones.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictModuleBase

from itdt_rl.envs.observation import STATE_KEYS, UAVObservation

GROUPS = ("sensor", "uav")
#: A perturbation applied to a group's action right after its actor: (group, action) -> action.
Perturbation = Callable[[str, torch.Tensor], torch.Tensor]


def _action_key(group: str) -> tuple[str, str]:
    return (group, "action")


class JointPolicy(TensorDictModuleBase):
    """The joint deterministic policy of both groups, built in the order of a slot.

    Beyond the plain forward pass, :meth:`forward` composes joint actions for the losses:
    which agents' actions carry gradient (``live``), and which of the others are taken
    from a replay batch rather than from the current policy (``from_buffer``).

    Args:
        sensor_actor: writes ``("sensor", "action")`` from ``("sensor", "observation")``.
        uav_actor: writes ``("uav", "action")`` from ``("uav", "observation")``.
        uav_observation: the environment's UAV observation builder.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules.actors import make_group_actor
        >>> cfg = ITDTConfig(num_uavs=2, num_sensors=3)
        >>> env = ITDTEnv(cfg, batch_size=[4], seed=0)
        >>> policy = JointPolicy(
        ...     make_group_actor("sensor", n_agents=3, observation_dim=cfg.sensor_obs_dim,
        ...                      action_dim=cfg.sensor_action_dim, num_cells=(8,)),
        ...     make_group_actor("uav", n_agents=2, observation_dim=cfg.uav_obs_dim,
        ...                      action_dim=cfg.uav_action_dim, num_cells=(8,)),
        ...     UAVObservation(cfg))
        >>> td = policy(env.reset())
        >>> td["uav", "observation"].shape, td["uav", "action"].shape
        (torch.Size([4, 2, 24]), torch.Size([4, 2, 5]))
    """

    def __init__(
        self,
        sensor_actor: TensorDictModule,
        uav_actor: TensorDictModule,
        uav_observation: UAVObservation,
    ) -> None:
        super().__init__()
        self.sensor_actor = sensor_actor
        self.uav_actor = uav_actor
        self.uav_observation = uav_observation
        self.in_keys = [("sensor", "observation"), *STATE_KEYS.values()]
        self.out_keys = [("sensor", "action"), ("uav", "observation"), ("uav", "action")]

    def actor(self, group: str) -> TensorDictModule:
        """The actor of ``group``."""
        if group not in GROUPS:
            raise ValueError(f"group must be one of {GROUPS}, got {group!r}")
        return self.sensor_actor if group == "sensor" else self.uav_actor

    def forward(
        self,
        tensordict: TensorDictBase,
        *,
        perturb: Perturbation | None = None,
        live: Mapping[str, torch.Tensor] | None = None,
        from_buffer: Mapping[str, torch.Tensor] | None = None,
        buffer: TensorDictBase | None = None,
    ) -> TensorDictBase:
        """Writes the joint action (and the UAV observation it implies) into ``tensordict``.

        Keyword Args:
            perturb: applied to each group's action right after its actor (exploration
                noise, target policy smoothing).
            live: per group, a bool mask over its agents whose actions keep their
                gradient; the others are detached. ``None``: every action is live.
            from_buffer: per group, a bool mask over its agents whose (non-live) action
                is taken from ``buffer`` instead of the current policy.
            buffer: the replay batch holding the stored actions.
        """
        self._group_step("sensor", tensordict, perturb, live, from_buffer, buffer)
        self.uav_observation(tensordict)
        self._group_step("uav", tensordict, perturb, live, from_buffer, buffer)
        return tensordict

    def _group_step(self, group, tensordict, perturb, live, from_buffer, buffer) -> None:
        key = _action_key(group)
        live_mask = None if live is None else live[group]
        buffer_mask = None if from_buffer is None else from_buffer[group]
        if buffer_mask is not None and live_mask is not None:
            buffer_mask = buffer_mask & ~live_mask
        if buffer_mask is not None and bool(buffer_mask.all()):
            tensordict.set(key, buffer.get(key))  # no agent of this group needs the actor
            return
        dead = live_mask is not None and not bool(live_mask.any())
        with torch.set_grad_enabled(torch.is_grad_enabled() and not dead):
            self.actor(group)(tensordict)  # no graph for a group with no live agent
        action = tensordict.get(key)
        if perturb is not None:
            action = perturb(group, action)
        if live_mask is not None and not dead and not bool(live_mask.all()):
            live_here = live_mask.to(action.device).unsqueeze(-1)  # masks stay on the CPU: no sync for .all()
            action = torch.where(live_here, action, action.detach())
        if buffer_mask is not None and bool(buffer_mask.any()):
            replayed = buffer_mask.to(action.device).unsqueeze(-1)
            action = torch.where(replayed, buffer.get(key), action)
        tensordict.set(key, action)


class ExplorationPolicy(TensorDictModuleBase):
    """Collects with a :class:`JointPolicy` plus per-group exploration.

    Before ``warmup_frames`` frames every action is uniform in [-1, 1]; after that a
    group's action gets Gaussian noise N(0, sigma_t) and is clipped to [-1, 1], with
    sigma_t decaying linearly from ``sigma_init`` to ``sigma_end`` over
    ``annealing_frames`` frames after warm-up. The sensor noise is added before the UAV
    observation is built, so UAVs observe the offloading that actually happens. The frame
    counter is a buffer, so it is saved with the policy's state dict.

    Args:
        policy: the joint policy.

    Keyword Args:
        sigma_init: initial noise scale.
        sigma_end: final noise scale.
        annealing_frames: frames over which sigma decays.
        warmup_frames: frames of uniform random actions first.

    Examples:
        >>> import torch
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> from itdt_rl.modules.builders import build_joint_policy
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> explore = ExplorationPolicy(build_joint_policy(env.config), sigma_init=0.5,
        ...                             sigma_end=0.1, annealing_frames=100, warmup_frames=0)
        >>> explore.step(50)
        >>> round(explore.sigma, 3)
        0.3
        >>> explore(env.reset())["uav", "action"].abs().max() <= 1
        tensor(True)
    """

    def __init__(
        self,
        policy: JointPolicy,
        *,
        sigma_init: float = 0.3,
        sigma_end: float = 0.05,
        annealing_frames: int = 500_000,
        warmup_frames: int = 20_000,
    ) -> None:
        super().__init__()
        for name, value in (("sigma_init", sigma_init), ("sigma_end", sigma_end)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
                raise ValueError(f"{name} must be non-negative, got {value!r}")
        if sigma_end > sigma_init:
            raise ValueError(
                f"sigma_end must not exceed sigma_init, got {sigma_end!r} > {sigma_init!r}")
        for name, value, least in (("annealing_frames", annealing_frames, 1),
                                   ("warmup_frames", warmup_frames, 0)):
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                what = "a positive" if least else "a non-negative"
                raise ValueError(f"{name} must be {what} integer, got {value!r}")
        self.policy = policy
        self.sigma_init, self.sigma_end = float(sigma_init), float(sigma_end)
        self.annealing_frames, self.warmup_frames = int(annealing_frames), int(warmup_frames)
        self.register_buffer("frames", torch.zeros((), dtype=torch.int64))
        self.in_keys, self.out_keys = policy.in_keys, policy.out_keys

    @property
    def sigma(self) -> float:
        """The current noise scale."""
        progress = max(int(self.frames) - self.warmup_frames, 0) / self.annealing_frames
        return self.sigma_init + min(progress, 1.0) * (self.sigma_end - self.sigma_init)

    @property
    def warming_up(self) -> bool:
        """Whether actions are still uniform random."""
        return int(self.frames) < self.warmup_frames

    def step(self, frames: int) -> None:
        """Advances the schedule by ``frames`` collected frames."""
        self.frames += int(frames)

    def _perturb(self, group: str, action: torch.Tensor) -> torch.Tensor:
        if self.warming_up:
            return torch.rand_like(action) * 2.0 - 1.0
        return (action + self.sigma * torch.randn_like(action)).clamp(-1.0, 1.0)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        with torch.no_grad():
            return self.policy(tensordict, perturb=self._perturb)
