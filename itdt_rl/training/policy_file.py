"""The policy of a checkpoint, run directory or policy file, rebuilt and checked.

A policy file (``format: "itdt_rl-policy"``, :mod:`itdt_rl.export`) and a training
checkpoint (:mod:`itdt_rl.training.checkpoint`) both hold the env and model configs and
the policy's weights. :func:`load_policy` rebuilds the joint policy from them, in its own
environment; :func:`policy_from_state` can rebuild a set-based policy (:func:`flat_parts`
empty) in another one, which is how a policy is scored or warm-started at another scale.
Every failure is a :class:`~itdt_rl.training.checkpoint.CheckpointError` naming the file.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.modules.builders import ModelConfig, build_joint_policy
from itdt_rl.modules.policy import JointPolicy
from itdt_rl.training.checkpoint import (
    CHECKPOINT_FORMAT,
    POLICY_FORMAT,
    CheckpointError,
    check_format,
    checkpoint_file,
    safe_load,
)


def _policy_parts(state: dict) -> tuple[Any, Any, Any]:
    """The env config, model config and weights of a checkpoint or policy file."""
    if state.get("format") == CHECKPOINT_FORMAT:
        return state["config"]["env"], state["config"]["model"], state["policy"]
    return state["env"], state["model"], state["policy"]


def short_message(error: Exception, limit: int = 600) -> str:
    """An error's message on one line, cut at ``limit`` characters (a state_dict's
    mismatch lists every key).

    Examples:
        >>> short_message(RuntimeError("size mismatch\\n\\tfor w"), limit=16)
        'size mismatch fo ...'
    """
    text = " ".join(str(error).split())
    return text if len(text) <= limit else text[:limit] + " ..."


def check_finite_weights(weights: Mapping[str, torch.Tensor], name: str) -> None:
    """Raises a :class:`CheckpointError` naming the file ``name`` and the first weights
    that hold NaN or infinite values (the policy of a diverged run).

    Examples:
        >>> check_finite_weights({"w": torch.ones(2)}, "p.pt")
        >>> check_finite_weights({"w": torch.ones(2), "b": torch.tensor([1.0, float("nan")])}, "p.pt")
        Traceback (most recent call last):
        ...
        itdt_rl.training.checkpoint.CheckpointError: 'p.pt': its policy weights are not finite (1 of 4 values, first in 'b'): the run that made it diverged; refused
    """
    bad = {key: int((~torch.isfinite(value)).sum()) for key, value in weights.items()
           if value.is_floating_point()}
    bad = {key: n for key, n in bad.items() if n}
    if bad:
        total = sum(v.numel() for v in weights.values())
        raise CheckpointError(f"{name!r}: its policy weights are not finite ({sum(bad.values())} "
                              f"of {total} values, first in {next(iter(bad))!r}): the run that made "
                              "it diverged; refused")


#: The actor architectures whose weights do not depend on N and R (one network shared by
#: every agent of a group, over per-entity features): such a policy runs at any scale.
SET_BASED_ACTORS = {"sensor_actor": ("per_uav", "attention", "two_round", "sequential"),
                    "uav_actor": ("per_sensor",)}


def flat_parts(model_map: Mapping) -> list[str]:
    """The parts of a policy's model config that tie it to its N and R (``[]``: set-based).

    Examples:
        >>> flat_parts({"sensor_actor": "per_uav", "uav_actor": "per_sensor"})
        []
        >>> flat_parts({"sensor_actor": "mlp", "uav_actor": "per_sensor", "share_params": False})
        ["model.sensor_actor='mlp'", 'model.share_params=False']
    """
    defaults = ModelConfig()
    parts = [f"model.{key}={model_map.get(key, getattr(defaults, key))!r}"
             for key, kinds in SET_BASED_ACTORS.items()
             if model_map.get(key, getattr(defaults, key)) not in kinds]
    if not model_map.get("share_params", defaults.share_params):
        parts.append(f"model.share_params={model_map.get('share_params')!r}")
    return parts


def policy_from_state(state: dict, path: Path | str = "<memory>", env: ITDTConfig | None = None,
                      ) -> tuple[JointPolicy, ITDTConfig]:
    """Rebuilds the joint policy of a loaded checkpoint or policy file, in its own
    environment or (``env``; a set-based policy, see :func:`flat_parts`) in another.

    Raises:
        CheckpointError: its configs do not build a policy, or its weights do not fit it.

    Examples:
        >>> env = ITDTConfig(num_uavs=1, num_sensors=2)
        >>> model = {"actor_cells": [8], "sensor_actor_cells": [8]}
        >>> weights = build_joint_policy(env, ModelConfig.from_mapping(model)).state_dict()
        >>> state = {"format": POLICY_FORMAT, "env": env.to_dict(), "model": model, "policy": weights}
        >>> policy_from_state(state)[1].num_sensors
        2
        >>> state["model"] = {"actor_cells": [16], "sensor_actor_cells": [8]}
        >>> policy_from_state(state, "p.pt")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        itdt_rl.training.checkpoint.CheckpointError: 'p.pt': its weights do not match its model config {'actor_cells': [16], ...}: ...size mismatch...
    """
    env_map, model_map, weights = _policy_parts(state)
    name = str(path)
    if not isinstance(env_map, Mapping) or not isinstance(model_map, Mapping):
        raise CheckpointError(f"{name!r}: its env and model configs must be dicts")
    if not isinstance(weights, Mapping) or not all(isinstance(v, torch.Tensor) for v in weights.values()):
        raise CheckpointError(f"{name!r}: its policy weights are not a dict of tensors")
    check_finite_weights(weights, name)
    try:
        if env is None:
            env = ITDTConfig.from_mapping(env_map)
        policy = build_joint_policy(env, ModelConfig.from_mapping(model_map))
    except (ValueError, TypeError, KeyError) as error:
        raise CheckpointError(f"{name!r}: its config does not build a policy: {error}") from error
    try:
        policy.load_state_dict(weights)
    except (RuntimeError, ValueError, KeyError, TypeError) as error:
        raise CheckpointError(f"{name!r}: its weights do not match its model config "
                              f"{dict(model_map)}: {short_message(error)}") from error
    return policy, env


def load_policy_state(path: Path | str) -> dict:
    """The loaded contents of a checkpoint, run directory or policy file (checked, not
    built; :func:`policy_from_state` builds its policy).

    Examples:
        >>> load_policy_state("no/such/run")
        Traceback (most recent call last):
        ...
        FileNotFoundError: no checkpoint at 'no/such/run'
    """
    path = checkpoint_file(path)
    return check_format(safe_load(path), path, (CHECKPOINT_FORMAT, POLICY_FORMAT))


def policy_configs(state: dict) -> tuple[dict, dict]:
    """The env and model configs (as dicts) of a loaded checkpoint or policy file.

    Examples:
        >>> policy_configs({"format": POLICY_FORMAT, "env": {"num_uavs": 2},
        ...                 "model": {"actor_cells": [8]}, "policy": {}})
        ({'num_uavs': 2}, {'actor_cells': [8]})
    """
    env_map, model_map, _ = _policy_parts(state)
    return dict(env_map), dict(model_map)


def load_policy(path: Path | str) -> tuple[JointPolicy, ITDTConfig]:
    """The trained joint policy of a checkpoint, run directory or policy file, and its env
    config.

    Raises:
        FileNotFoundError: no such file (or no checkpoint in the directory).
        CheckpointError: the file is not a checkpoint or policy file, or its config does
            not match its weights.

    Examples:
        >>> import tempfile
        >>> from itdt_rl.training.config import RunConfig
        >>> from itdt_rl.training.trainer import Trainer
        >>> run = RunConfig.from_mapping({
        ...     "env": {"num_uavs": 1, "num_sensors": 2, "episode_length": 3},
        ...     "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8]},
        ...     "replay": {"capacity": 100, "batch_size": 4},
        ...     "train": {"num_envs": 2, "total_frames": 6, "updates_per_iteration": 0,
        ...               "eval_episodes": 1, "progress": False}})
        >>> run_dir = tempfile.mkdtemp()
        >>> _ = Trainer(run, run_dir).train()
        >>> policy, env_config = load_policy(run_dir)
        >>> env_config.num_sensors
        2
    """
    return policy_from_state(load_policy_state(path), checkpoint_file(path))
