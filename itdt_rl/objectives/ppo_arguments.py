"""The PPO objective's choices, the key the assembly reads beside its arguments
(:class:`ValueKeys`), and the checks of its arguments: every bad value is a
ValueError naming it, raised before any network is built
(:class:`~itdt_rl.objectives.ppo.MultiGroupPPOLoss` calls these first).
"""
from __future__ import annotations

from dataclasses import dataclass

from tensordict.nn import TensorDictModuleBase

from itdt_rl.envs import REWARD_KEYS
from itdt_rl.modules.probabilistic import UAV_DENSITIES
from itdt_rl.modules.values import OWN_TASKS_VALUE

#: ClipPPOLoss's value-loss distances.
CRITIC_LOSSES = ("l1", "l2", "smooth_l1")
#: The sensors' advantage under ``reward=per_uav``: the team's (the sum of the UAVs'),
#: that of the UAV the sensor offloaded to in the sample, or that one's plus the mode UAV's
#: where the sample is not the mode; or ``difference``: the slot's reward as it was minus
#: its expectation over the sensor's own choice, every other action held (a slot model's,
#: :class:`~itdt_rl.envs.counterfactual.SlotModel`).
SENSOR_ADVANTAGES = ("team", "offloaded", "pair", "difference")
#: The UAVs' advantage under ``reward=per_uav``: their own, or ``split`` (see the loss).
UAV_ADVANTAGES = ("own", "split")
#: The UAV's own advantage its weights get under the split: ``gae`` (its GAE against the
#: centralized value's head) or ``slot`` (its share of the slot's reward against the
#: baseline of its own observation, :class:`~itdt_rl.modules.values.OwnTasksValue`).
WEIGHTS_ADVANTAGES = ("gae", "slot")


@dataclass
class ValueKeys:
    """The key of ``algo.objective`` that the assembly reads beside the PPO loss's
    arguments (in place of the actor-critic losses' ``num_critics`` and ``reward``).

    Args:
        value: the value network the assembly builds and passes: ``"pooled"`` (MAPPO's
            centralized value over the joint state,
            :func:`~itdt_rl.modules.values.make_pooled_value`), ``"local"`` (IPPO's
            per-agent values on each agent's own observation,
            :func:`~itdt_rl.modules.values.make_local_value`), or any factory named by
            ``_target_`` (``factory(env_config, **args)``, see
            :data:`~itdt_rl.modules.builders.VALUE_NETWORKS`); its sizes come from
            ``model.critic_cells``, ``model.pair_cells`` and ``model.activation``.

    Examples:
        >>> ValueKeys().value
        'pooled'
    """

    value: str = "pooled"  # or a _target_ mapping, as model.critic


def _one_of(name: str, value: object, choices: tuple) -> None:
    if value not in choices:
        raise ValueError(f"{name} must be one of {list(choices)}, got {value!r}")


def _number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_arguments(*, gamma: float = 0.99, lmbda: float = 0.5, reward_scale: float = 1e-4,
                    clip_epsilon: float = 0.2, sensor_entropy_coeff: float = 0.01,
                    uav_entropy_coeff: float = 0.0, loss_critic_type: str = "l2",
                    log_std_init: float = -1.0, sensor_temperature: float = 1.0,
                    uav_density: str = "acting", reward: str = "per_uav",
                    sensor_advantage: str = "offloaded", uav_advantage: str = "own") -> None:
    """A ValueError naming the first of the objective's scalar and named arguments that is
    out of its range or unknown, or that a combination does not allow.

    Examples:
        >>> check_arguments(uav_advantage="split")   # the defaults' per_uav and acting
        >>> check_arguments(clip_epsilon=1.5)
        Traceback (most recent call last):
        ...
        ValueError: clip_epsilon must be in (0, 1), got 1.5
    """
    if not _number(log_std_init):
        raise ValueError(f"log_std_init must be a number, got {log_std_init!r}")
    if not _number(sensor_temperature) or not sensor_temperature > 0:
        raise ValueError(f"sensor_temperature must be a positive number, got "
                         f"{sensor_temperature!r}")
    _one_of("uav_density", uav_density, UAV_DENSITIES)
    _one_of("reward", reward, tuple(REWARD_KEYS))
    _one_of("sensor_advantage", sensor_advantage, SENSOR_ADVANTAGES)
    _one_of("uav_advantage", uav_advantage, UAV_ADVANTAGES)
    if uav_advantage == "split" and (reward != "per_uav" or uav_density != "acting"):
        raise ValueError("uav_advantage='split' needs reward='per_uav' and "
                         f"uav_density='acting', got reward={reward!r}, "
                         f"uav_density={uav_density!r}")
    for name, value in (("gamma", gamma), ("lmbda", lmbda)):
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"{name} must be in [0.0, 1.0], got {value!r}")
    if not reward_scale > 0:
        raise ValueError(f"reward_scale must be positive, got {reward_scale!r}")
    if not 0 < clip_epsilon < 1:
        raise ValueError(f"clip_epsilon must be in (0, 1), got {clip_epsilon!r}")
    _one_of("loss_critic_type", loss_critic_type, CRITIC_LOSSES)
    for group, coeff in (("sensor", sensor_entropy_coeff), ("uav", uav_entropy_coeff)):
        if not coeff >= 0:
            raise ValueError(f"{group}_entropy_coeff must be non-negative, got {coeff!r}")


def check_weights_credit(weights_advantage: str, baseline: TensorDictModuleBase | None,
                         uav_advantage: str) -> None:
    """A ValueError unless ``weights_advantage`` is known and its baseline and the
    split credit are there exactly when it needs them.

    Examples:
        >>> check_weights_credit("gae", None, "own")
        >>> check_weights_credit("slot", None, "own")
        Traceback (most recent call last):
        ...
        ValueError: weights_advantage='slot' credits the UAVs' weights apart from their flight: it needs uav_advantage='split', got 'own'
    """
    _one_of("weights_advantage", weights_advantage, WEIGHTS_ADVANTAGES)
    slot = weights_advantage == "slot"
    if slot and uav_advantage != "split":
        raise ValueError("weights_advantage='slot' credits the UAVs' weights apart from their "
                         f"flight: it needs uav_advantage='split', got {uav_advantage!r}")
    if slot and baseline is None:
        raise ValueError("weights_advantage='slot' needs a weights_baseline (a module writing "
                         f"{OWN_TASKS_VALUE}, as itdt_rl.modules.values.make_own_tasks_value)")
    if not slot and baseline is not None:
        raise ValueError(f"a weights_baseline is used by weights_advantage='slot' only, got "
                         f"{weights_advantage!r}")
    if baseline is not None and OWN_TASKS_VALUE not in getattr(baseline, "out_keys", ()):
        raise ValueError(f"weights_baseline must write {OWN_TASKS_VALUE}, got one writing "
                         f"{getattr(baseline, 'out_keys', None)!r}")


def check_slot_model(sensor_advantage: str, slot_model: object) -> None:
    """A ValueError unless a ``slot_model`` (a callable of a batch) is given exactly when
    ``sensor_advantage="difference"`` needs it.

    Examples:
        >>> check_slot_model("offloaded", None)
        >>> check_slot_model("difference", None)
        Traceback (most recent call last):
        ...
        ValueError: sensor_advantage='difference' needs a slot_model (a callable of a batch returning the counterfactual rewards [*, R, N], as itdt_rl.envs.counterfactual.SlotModel)
    """
    difference = sensor_advantage == "difference"
    if difference and not callable(slot_model):
        raise ValueError("sensor_advantage='difference' needs a slot_model (a callable of a "
                         "batch returning the counterfactual rewards [*, R, N], as "
                         f"itdt_rl.envs.counterfactual.SlotModel){'' if slot_model is None else f', got {slot_model!r}'}")
    if not difference and slot_model is not None:
        raise ValueError("a slot_model is used by sensor_advantage='difference' only, got "
                         f"{sensor_advantage!r}")


def check_flight_coeff(flight_coeff: float, uav_advantage: str) -> None:
    """A ValueError unless ``flight_coeff`` is a non-negative number, and 1 unless the
    flight has a term of its own (``uav_advantage="split"``).

    Examples:
        >>> check_flight_coeff(0.0, "split")
        >>> check_flight_coeff(0.5, "own")
        Traceback (most recent call last):
        ...
        ValueError: flight_coeff weighs the flight's own clipped term: it needs uav_advantage='split', got 'own'
    """
    if not _number(flight_coeff) or not flight_coeff >= 0:
        raise ValueError(f"flight_coeff must be a non-negative number, got {flight_coeff!r}")
    if flight_coeff != 1 and uav_advantage != "split":
        raise ValueError("flight_coeff weighs the flight's own clipped term: it needs "
                         f"uav_advantage='split', got {uav_advantage!r}")
