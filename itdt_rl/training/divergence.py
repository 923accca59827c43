"""Stops a diverged run: a non-finite loss or evaluation return is an error, not a row.

The trainer reads the losses that the updater already returns as Python floats (and the
evaluation's return), so the check costs no extra synchronisation and changes nothing
that is learned. The updaters compute no gradient norm they return (``max_grad_norm``
clips without reporting), so none is checked: a non-finite gradient makes the next
loss non-finite, one update later.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, is_dataclass
from typing import Any

#: The metrics that stop a run when they are not finite: every ``loss_*`` of the updater
#: and the evaluation's return.
EVAL_KEY = "eval_return"


class DivergenceError(FloatingPointError):
    """A run whose loss or evaluation went non-finite; the message names the iteration,
    the quantity, its value and the learning rates of the part it belongs to.

    Examples:
        >>> isinstance(DivergenceError("iteration 3: loss_critic is nan"), ArithmeticError)
        True
    """


def _lr_keys(config: Any, prefix: str = "algo") -> dict[str, float]:
    """Every ``*lr`` entry of a (nested) algo config, by its dotted key."""
    out: dict[str, float] = {}
    if isinstance(config, Mapping):
        for key, value in config.items():
            name = f"{prefix}.{key}"
            if isinstance(value, Mapping):
                out.update(_lr_keys(value, name))
            elif str(key).split("_")[-1] == "lr" and isinstance(value, (int, float)):
                out[name] = value
    return out


def learning_rate_hint(quantity: str, algo: Mapping[str, Any]) -> str:
    """The learning rates of the part that ``quantity`` belongs to, as a hint.

    ``loss_<part>`` belongs to the rates whose key names ``<part>`` (``loss_critic``:
    ``critic_lr``; ``loss_actor``: ``actor_lr`` and ``sensor_actor_lr``; ``loss_alpha``:
    ``alpha_lr``); the evaluation return belongs to the actors'.

    Examples:
        >>> algo = {"updater": {"actor_lr": 1e-4, "critic_lr": 1e6, "sensor_actor_lr": 3e-4}}
        >>> learning_rate_hint("loss_critic", algo)
        'algo.updater.critic_lr=1000000.0 may be too high'
        >>> learning_rate_hint("eval_return", algo)
        'algo.updater.actor_lr=0.0001, algo.updater.sensor_actor_lr=0.0003 may be too high'
        >>> learning_rate_hint("loss_other", algo)
        ''
    """
    part = "actor" if quantity.startswith("eval_") else quantity.removeprefix("loss_")
    rates = {k: v for k, v in _lr_keys(algo).items() if part in k.rsplit(".", 1)[-1].split("_")}
    if not rates:
        return ""
    return ", ".join(f"{k}={float(v)!r}" for k, v in rates.items()) + " may be too high"


def check_finite(iteration: int, metrics: Mapping[str, float], algo: Any) -> None:
    """Raises :class:`DivergenceError` if a ``loss_*`` metric or the evaluation return of
    ``metrics`` (one iteration's) is not finite; ``algo`` (the algo config, a dataclass or
    a mapping) gives the hint, read only then.

    Examples:
        >>> algo = {"updater": {"actor_lr": 1e-4, "critic_lr": 1e6}}
        >>> check_finite(3, {"loss_critic": 0.5, "eval_return": -1.0, "q_min": float("nan")}, algo)
        >>> check_finite(3, {"loss_critic": float("nan"), "loss_actor": 1.0}, algo)
        Traceback (most recent call last):
        ...
        itdt_rl.training.divergence.DivergenceError: iteration 3: loss_critic is nan (algo.updater.critic_lr=1000000.0 may be too high)
    """
    for key, value in metrics.items():
        if (key.startswith("loss_") or key == EVAL_KEY) and not math.isfinite(value):
            hint = learning_rate_hint(key, asdict(algo) if is_dataclass(algo) else algo)
            raise DivergenceError(f"iteration {iteration}: {key} is {value}"
                                  + (f" ({hint})" if hint else ""))
