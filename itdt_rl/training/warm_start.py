"""Warm starts: a new run's networks from another run's weights (``train.init_from``).

A run starts from the weights of a run directory, checkpoint or policy file:

- the actors, from the source's delivered policy (what ``python -m itdt_rl.evaluate``
  scores of it), online and target copies alike;
- the critics (and their target copies; an on-policy run's value networks), from a run
  directory or checkpoint only (a policy file holds no critic);
- nothing else: optimizers, replay, counters and RNG states start fresh.

The default structured networks are set-based (one network per group over per-entity
features), so the source may have been trained at another N and R: a policy trained at
N=5, R=40 starts a run at N=10, R=80. A flat source fits only its own N and R; any
mismatch of architecture is refused with the shapes that differ.
"""
from __future__ import annotations

import re
from pathlib import Path

import torch
from tensordict import TensorDict, TensorDictBase

from itdt_rl.training import checkpoint as ckpt
from itdt_rl.training import policy_file

#: The loss entries that hold the critics' weights: the off-policy losses' critics and
#: their targets, the PPO objective's value networks (not the policy that its
#: ``ClipPPOLoss`` terms hold as well).
CRITIC_KEYS = re.compile(r"(target_)?qvalue_network_params\.|value_losses\.[^.]+\.critic_network\.")


def is_critic_key(key: str) -> bool:
    """Whether a loss's state entry holds critic (or value) weights.

    Examples:
        >>> is_critic_key("target_qvalue_network_params.0.weight")
        True
        >>> is_critic_key("value_losses.central.critic_network.module.head.0.weight")
        True
        >>> is_critic_key("value_losses.central.actor_network.module.0.module.out.weight")
        False
    """
    return CRITIC_KEYS.match(key) is not None


def target_actors(algo) -> TensorDictBase | None:
    """The loss's target actor parameters when they mirror the joint policy's (TD3,
    DDPG), else None (a loss without target actors, such as SAC's).

    Examples:
        >>> from itdt_rl.assembly import AlgoConfig, build_algorithm
        >>> from itdt_rl.envs import ITDTConfig
        >>> from itdt_rl.modules import ModelConfig
        >>> algo = build_algorithm(ITDTConfig(num_uavs=1, num_sensors=2), ModelConfig([8], [8]),
        ...                        AlgoConfig())
        >>> target_actors(algo) is algo.loss.target_actor_network_params
        True
    """
    target = getattr(algo.loss, "target_actor_network_params", None)
    if target is None:
        return None
    own = TensorDict.from_module(algo.policy).keys(True, True)
    return target if set(target.keys(True, True)) == set(own) else None


def sync_target_actors(algo) -> None:
    """Sets the loss's target actors (where they mirror the policy) to the policy's
    weights: after the actors are loaded or fitted outside the updates.

    Examples:
        >>> from itdt_rl.assembly import AlgoConfig, build_algorithm
        >>> from itdt_rl.envs import ITDTConfig
        >>> from itdt_rl.modules import ModelConfig
        >>> algo = build_algorithm(ITDTConfig(num_uavs=1, num_sensors=2), ModelConfig([8], [8]),
        ...                        AlgoConfig())
        >>> with torch.no_grad():
        ...     _ = [p.add_(1.0) for p in algo.policy.parameters()]
        >>> sync_target_actors(algo)
        >>> own = TensorDict.from_module(algo.policy)
        >>> all(torch.equal(own[k], v) for k, v in target_actors(algo).items(True, True))
        True
    """
    target = target_actors(algo)
    if target is not None:
        with torch.no_grad():
            target.update_(TensorDict.from_module(algo.policy).detach())


def _load(module: torch.nn.Module, weights: dict, what: str, source: str) -> None:
    try:
        module.load_state_dict(weights, strict=True)
    except (RuntimeError, KeyError, ValueError) as error:
        raise ValueError(f"train.init_from={source!r}: its {what} do not fit this run's "
                         f"model: {policy_file.short_message(error)}") from error


def warm_start(algo, source: str | Path) -> dict[str, int]:
    """Loads ``source``'s actor (and, from a checkpoint, critic) weights into ``algo``.

    Args:
        algo: the :class:`~itdt_rl.assembly.Algorithm` of the new run.
        source: a run directory, a training checkpoint or a policy file.

    Returns:
        How many tensors were loaded: ``{"actors": n, "critics": m}``.

    Raises:
        FileNotFoundError: ``source`` names no checkpoint or policy file.
        ValueError: its networks do not fit the new run's model.

    Examples:
        >>> import tempfile
        >>> from itdt_rl.assembly import AlgoConfig, build_algorithm
        >>> from itdt_rl.envs import ITDTConfig
        >>> from itdt_rl.modules import ModelConfig
        >>> model = ModelConfig([8], [8], sensor_actor_cells=[8])
        >>> small = build_algorithm(ITDTConfig(num_uavs=1, num_sensors=2), model, AlgoConfig())
        >>> path = Path(tempfile.mkdtemp()) / "policy.pt"
        >>> torch.save({"format": ckpt.POLICY_FORMAT, "version": ckpt.VERSION,
        ...             "env": {"num_uavs": 1, "num_sensors": 2}, "model": {
        ...                 "actor_cells": [8], "critic_cells": [8], "sensor_actor_cells": [8]},
        ...             "policy": small.policy.state_dict()}, path)
        >>> big = build_algorithm(ITDTConfig(num_uavs=3, num_sensors=7), model, AlgoConfig())
        >>> warm_start(big, path)  # a set-based policy: another N and R
        {'actors': 32, 'critics': 0}
    """
    name = str(source)
    path = Path(source).expanduser()
    state = policy_file.load_policy_state(path)
    policy = algo.policy
    env_map, model_map = policy_file.policy_configs(state)
    flat, here = policy_file.flat_parts(model_map), policy.uav_observation.config
    there = (env_map.get("num_uavs"), env_map.get("num_sensors"))
    if flat and there != (here.num_uavs, here.num_sensors):
        raise ValueError(f"train.init_from={name!r}: its policy is flat ({', '.join(flat)}): "
                         f"trained at N={there[0]}, R={there[1]}, it cannot start a run at "
                         f"N={here.num_uavs}, R={here.num_sensors}")
    weights = dict(state["policy"])
    _load(policy, weights, "actor weights", name)
    sync_target_actors(algo)
    critics = 0
    if state.get("format") == ckpt.CHECKPOINT_FORMAT:
        saved = {k: v for k, v in state["loss"].items() if is_critic_key(k)}
        current = algo.loss.state_dict()
        wanted = {k for k in current if is_critic_key(k)}
        if set(saved) != wanted:
            missing, extra = sorted(wanted - set(saved))[:3], sorted(set(saved) - wanted)[:3]
            raise ValueError(f"train.init_from={name!r}: its critics are not this run's "
                             f"(missing {missing}, unexpected {extra}); export its policy "
                             "(python -m itdt_rl.export) to start the actors alone")
        _load(algo.loss, {**current, **saved}, "critic weights", name)
        critics = len(saved)
    return {"actors": len(weights), "critics": critics}
