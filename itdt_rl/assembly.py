"""Algorithm assembly: an objective, an updater and an exploration part, built around the
networks.

SU-HATD3, HADDPG, MATD3 and MADDPG differ only in the two parts that the paper compares
(critic count with smoothing, and sequential or simultaneous actor updates); HASAC and
MASAC swap the objective for the soft actor-critic one; MAPPO, IPPO and HAPPO are the
on-policy ones: the PPO objective over a value (``algo.objective.value``), an on-policy
updater and the policy's own samples (:func:`is_on_policy`). Each algorithm is a yaml in
``itdt_rl/conf/algo/`` choosing an ``objective``, an ``updater`` and an ``exploration``; this
module reads such a config and builds the parts. Every part, the library's (by its short
name, e.g. ``kind: td3``) as a user's, is named by ``_target_`` and read by
:func:`itdt_rl.config.read_part`: a new algorithm is a new yaml over the same parts.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from torch import nn

from itdt_rl import modules, objectives, updaters
from itdt_rl.config import TARGET, build_part, locate, read_part
from itdt_rl.envs import REWARD_KEYS, ITDTConfig
from itdt_rl.envs.counterfactual import SlotModel
from itdt_rl.modules import EXPLORATIONS, Exploration
from itdt_rl.modules.actors import actor_network
from itdt_rl.modules.builders import ModelConfig, build_critics, build_joint_policy, build_value
from itdt_rl.modules.policy import JointPolicy
from itdt_rl.modules.values import make_own_tasks_value
from itdt_rl.objectives import OBJECTIVES, Objective
from itdt_rl.objectives.behaviour import BehaviourRegularizer
from itdt_rl.updaters import UPDATERS, Updater
from itdt_rl.utils.config import from_mapping, to_container

__all__ = ["AlgoConfig", "Algorithm", "ObjectiveKeys", "build_algorithm", "is_on_policy",
           "part_config"]


@dataclass
class ObjectiveKeys:
    """The keys of ``algo.objective`` that the assembly reads beside the loss's arguments.

    Args:
        num_critics: how many critics the assembly builds and passes; an objective's own
            signature gives its default (TD3's 2, DDPG's 1), this one is a user's
            objective's that has none.
        reward: what the critics regress on (:data:`~itdt_rl.envs.REWARD_KEYS`): each
            UAV's share of the reward (``per_uav``: a critic with one value head per UAV)
            or the one ``shared`` reward. Passed to the loss as its ``reward_key``.

    Examples:
        >>> part_config({"kind": "td3", "reward": "shared"}, "objective").reward
        'shared'
    """

    num_critics: int = 2
    reward: str = "per_uav"


@dataclass(frozen=True)
class Section:
    """A part of an algorithm: its library options, how it is called and what it builds.

    Args:
        options: the library's parts by short name (the config group's options, the
            first the default).
        package: where the library exports them (their ``_target_``'s module).
        leading: what the assembly passes positionally.
        passed: the keyword arguments the assembly passes (not in the config).
        accepts: whether a class can build such a part (checked on reading).
        builds: whether a built object is such a part (checked on building).
        what: what the part must be, for errors.
        base: keys of the section that the assembly reads beside the factory's arguments
            (a part's class may name its own instead, as ``assembly_keys``: the PPO
            objective's :class:`~itdt_rl.objectives.ppo_arguments.ValueKeys`).

    Examples:
        >>> SECTIONS["updater"].path("simultaneous")
        'itdt_rl.updaters.SimultaneousUpdater'
    """

    options: Mapping[str, type]
    package: str
    leading: tuple[str, ...]
    accepts: Callable[[type], bool]
    builds: Callable[[Any], bool]
    what: str
    passed: tuple[str, ...] = ()
    base: type | None = None

    def path(self, name: str) -> str:
        """The ``_target_`` of the library part ``name``."""
        return f"{self.package}.{self.options[name].__name__}"

    def base_of(self, factory: Callable) -> type | None:
        """The keys that the assembly reads beside ``factory``'s arguments: the ones its
        class names (``assembly_keys``), else the section's ``base``."""
        return getattr(factory, "assembly_keys", None) or self.base

    def read(self, values: Mapping[str, Any], section: str) -> Any:
        """The part's config (:func:`itdt_rl.config.read_part`)."""
        base = self.base_of(locate(values.get(TARGET), f"{section}.{TARGET}"))
        return read_part(values, section, self.leading, passed=self.passed, base=base,
                         accepts=self.accepts, what=self.what)


def _has(*names: str) -> Callable[[Any], bool]:
    return lambda obj: all(callable(getattr(obj, n, None)) for n in names)


#: The sections of an algorithm (``algo.<name>``).
SECTIONS = {
    "objective": Section(
        OBJECTIVES, objectives.__name__, ("policy", "critics"),
        lambda c: issubclass(c, nn.Module) and _has("value_loss", "actor_loss")(c),
        lambda o: isinstance(o, nn.Module) and isinstance(o, Objective),
        "an nn.Module objective with value_loss and actor_loss",
        passed=("reward_key", "weights_baseline", "slot_model"),
        base=ObjectiveKeys),
    "updater": Section(
        UPDATERS, updaters.__name__, ("loss", "env_config"),
        _has("update", "state_dict", "load_state_dict"),
        lambda o: isinstance(o, Updater),
        "an updater (update, state_dict, load_state_dict, num_updates, behaviour)",
        passed=("behaviour",)),
    "exploration": Section(
        EXPLORATIONS, modules.__name__, ("policy",),
        lambda c: issubclass(c, nn.Module) and _has("step")(c),
        lambda o: isinstance(o, nn.Module) and isinstance(o, Exploration),
        "an nn.Module policy with step, frames, sigma and warmup_frames"),
}


def is_on_policy(config: Any) -> bool:
    """Whether a part's config (``algo.<section>``, read) names an on-policy part: its
    class says so (``on_policy = True``: the PPO objective, the on-policy updaters, the
    policy's own samples).

    Examples:
        >>> is_on_policy(part_config({"kind": "ppo"}, "objective"))
        True
        >>> is_on_policy(part_config({"kind": "td3"}, "objective"))
        False
    """
    return bool(getattr(locate(getattr(config, TARGET), TARGET), "on_policy", False))


def resolve_short_name(values: Mapping[str, Any], name: str) -> dict[str, Any]:
    """The mapping of ``algo.<name>`` with its short name (``kind``) replaced by its
    ``_target_``; a mapping with neither names the section's default part.

    Examples:
        >>> resolve_short_name({"kind": "td3", "gamma": 0.9}, "objective")
        {'_target_': 'itdt_rl.objectives.MultiGroupTD3Loss', 'gamma': 0.9}
        >>> resolve_short_name({"kind": "a2c"}, "objective")
        Traceback (most recent call last):
        ...
        ValueError: algo.objective.kind must be one of ['ddpg', 'ppo', 'sac', 'td3'], got 'a2c'
    """
    values, section = dict(values), SECTIONS[name]
    if TARGET in values:
        if "kind" in values:
            raise ValueError(
                f"algo.{name}.kind and algo.{name}._target_ both name the part, got "
                f"{values['kind']!r} and {values[TARGET]!r}; choose a library part by its "
                f"group (algo/{name}=<name>), or give _target_ alone")
        return values
    kind = values.pop("kind", next(iter(section.options)))
    if kind not in section.options:
        raise ValueError(f"algo.{name}.kind must be one of {sorted(section.options)}, got {kind!r}")
    return {TARGET: section.path(kind), **values}


def short_name(config: Any, name: str) -> str | None:
    """The library's short name of the part ``algo.<name>`` (``None`` for a user's).

    Examples:
        >>> short_name(part_config({"kind": "ddpg"}, "objective"), "objective")
        'ddpg'
    """
    section = SECTIONS[name]
    return next((k for k in section.options if section.path(k) == getattr(config, TARGET)), None)


def part_config(mapping: Mapping[str, Any] | None, name: str) -> Any:
    """``algo.<name>``: a library part by ``kind`` (or the section's default part when
    the mapping names none) or any part by ``_target_``, with its arguments.

    ``algo.objective`` also holds the keys of :class:`ObjectiveKeys` (``reward``,
    ``num_critics``).

    Examples:
        >>> part_config({"kind": "sac", "gamma": 0.9}, "objective").gamma
        0.9
        >>> part_config({"kind": "ddpg"}, "objective").num_critics
        1
        >>> part_config({"kind": "sac", "policy_noise": 0.2}, "objective")
        Traceback (most recent call last):
        ...
        ValueError: algo.objective.policy_noise is not an argument of itdt_rl.objectives.MultiGroupSACLoss, got 0.2 (its arguments: ['alpha_init', 'alpha_lr', 'sensor_entropy_fraction', 'uav_entropy_per_dim', 'gumbel_temperature', 'log_std_init', 'gamma', 'reward_scale', 'num_critics', 'reward'])
    """
    if mapping is not None and not isinstance(mapping, Mapping) and hasattr(mapping, TARGET):
        return mapping  # already read
    values = resolve_short_name(to_container(mapping) or {}, name)
    config = SECTIONS[name].read(values, f"algo.{name}")
    if name == "objective" and hasattr(config, "num_critics"):
        n = config.num_critics
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"algo.objective.num_critics must be a positive integer, got {n!r}")
        if config.reward not in REWARD_KEYS:
            raise ValueError(f"algo.objective.reward must be one of {sorted(REWARD_KEYS)}, "
                             f"got {config.reward!r}")
    return config


@dataclass
class AlgoConfig:
    """An algorithm: a name, an objective, an updater and an exploration part.

    Each part is the library's (by ``kind``) or any class or factory named by
    ``_target_`` (see :mod:`itdt_rl.config.parts`).

    Examples:
        >>> algo = AlgoConfig.from_mapping({"name": "x", "updater": {"kind": "simultaneous"}})
        >>> algo.objective._target_, algo.updater.teammates
        ('itdt_rl.objectives.MultiGroupTD3Loss', 'buffer')
        >>> AlgoConfig.from_mapping({"name": "x", "objective": {"kind": "ppo"}})
        Traceback (most recent call last):
        ...
        ValueError: algo.objective.kind=ppo is on-policy and algo.updater (itdt_rl.updaters.SequentialUpdater) is off-policy: an on-policy algorithm needs all three of its objective, updater and exploration on-policy (kind ppo, simultaneous_ppo or sequential_ppo, on_policy; see conf/algo/mappo.yaml)
    """

    name: str = "su_hatd3"
    objective: Any = field(default_factory=lambda: part_config(None, "objective"))
    updater: Any = field(default_factory=lambda: part_config(None, "updater"))
    exploration: Any = field(default_factory=lambda: part_config(None, "exploration"))

    def __post_init__(self) -> None:
        kinds = {name: is_on_policy(getattr(self, name)) for name in SECTIONS}
        if len(set(kinds.values())) > 1:
            on = next(n for n, k in kinds.items() if k)
            off = next(n for n, k in kinds.items() if not k)
            named = short_name(getattr(self, on), on)
            shown = (f"algo.{on}.kind={named}" if named is not None
                     else f"algo.{on} ({getattr(self, on)._target_})")
            raise ValueError(
                f"{shown} is on-policy and algo.{off} ({getattr(self, off)._target_}) is "
                "off-policy: an on-policy algorithm needs all three of its objective, updater "
                "and exploration on-policy (kind ppo, simultaneous_ppo or sequential_ppo, "
                "on_policy; see conf/algo/mappo.yaml)")

    @property
    def on_policy(self) -> bool:
        """Whether the algorithm trains on the batches its policy has just collected
        (:func:`is_on_policy`) rather than from a replay buffer.

        Examples:
            >>> AlgoConfig().on_policy
            False
        """
        return is_on_policy(self.objective)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> AlgoConfig:
        """Builds the config from a (Hydra) mapping; unknown keys are an error."""
        values = dict(to_container(mapping) or {})
        for name in SECTIONS:
            values[name] = part_config(values.get(name), name)
        return from_mapping(cls, values, "algo")


@dataclass
class Algorithm:
    """The built parts of an algorithm, ready to train.

    Args:
        policy: the deterministic joint policy that is evaluated, saved and exported (for
            a stochastic objective: its mode, whose parameters the loss's policy shares).
        exploration: the policy that collects.
        loss: the objective.
        updater: the update schedule.
        on_policy: whether it trains on the batches its policy has just collected
            (:func:`is_on_policy`; the trainer's on-policy path).

    Examples:
        >>> algo = build_algorithm(ITDTConfig(num_uavs=1, num_sensors=2),
        ...                        ModelConfig([8], [8]), AlgoConfig())
        >>> algo.exploration.policy is algo.policy is algo.loss.policy
        True
    """

    policy: JointPolicy
    exploration: Exploration
    loss: Objective
    updater: Updater
    on_policy: bool = False

    def networks(self) -> list[nn.Module]:
        """The networks an update runs forward: each group's actor body, then the critic
        (one module: the loss holds every critic's weights, online and target, as
        parameter sets of it).

        Examples:
            >>> algo = build_algorithm(ITDTConfig(num_uavs=1, num_sensors=2),
            ...                        ModelConfig([8], [8]), AlgoConfig())
            >>> [type(n).__name__ for n in algo.networks()]
            ['TwoRoundScoreActor', 'PerSensorStepActor', 'PooledCritic']
        """
        bodies = [actor_network(getattr(self.policy, f"{g}_actor"), g).body
                  for g in ("sensor", "uav")]
        return [*bodies, self.loss.qvalue_network.module]


def _build(name: str, config: Any, *leading: Any, **passed: Any) -> Any:
    section = SECTIONS[name]
    return build_part(config, f"algo.{name}", *leading, check=section.builds, what=section.what,
                      **passed)


def build_algorithm(env: ITDTConfig, model: ModelConfig, algo: AlgoConfig, *,
                    behaviour: BehaviourRegularizer | None = None) -> Algorithm:
    """Builds policy, critics, loss, updater and exploration from their configs.

    In this order: the joint policy (``model``), ``num_critics`` critics (``model.critic``),
    the objective ``(policy, critics)``, the updater ``(loss)``, the exploration
    ``(loss.policy)``: the policy that the objective trains (for SAC, the stochastic
    policy around the joint policy's means). An on-policy objective gets the value
    network of ``algo.objective.value`` (:func:`~itdt_rl.modules.builders.build_value`)
    in place of the critics, and trains the probabilistic policy around the joint
    policy, which is its mode.

    Examples:
        >>> algo = build_algorithm(ITDTConfig(num_uavs=2, num_sensors=3),
        ...                        ModelConfig([16], [16]), AlgoConfig())
        >>> type(algo.loss).__name__, type(algo.updater).__name__
        ('MultiGroupTD3Loss', 'SequentialUpdater')
        >>> sac = AlgoConfig.from_mapping({"objective": {"kind": "sac"},
        ...                                "exploration": {"kind": "sample", "warmup_frames": 0}})
        >>> algo = build_algorithm(ITDTConfig(num_uavs=2, num_sensors=3), ModelConfig([16], [16]), sac)
        >>> type(algo.loss).__name__, type(algo.exploration).__name__
        ('MultiGroupSACLoss', 'SamplingPolicy')
        >>> mappo = AlgoConfig.from_mapping({"objective": {"kind": "ppo"},
        ...     "updater": {"kind": "simultaneous_ppo"}, "exploration": {"kind": "on_policy"}})
        >>> algo = build_algorithm(ITDTConfig(num_uavs=2, num_sensors=3), ModelConfig([16], [16]), mappo)
        >>> algo.on_policy, algo.loss.policy.mode is algo.policy
        (True, True)
    """
    o = algo.objective
    policy = build_joint_policy(env, model)
    if algo.on_policy:
        return _build_on_policy(env, model, algo, policy)
    critics = build_critics(env, model, o.num_critics)
    heads = getattr(critics[0].module, "value_heads", None) if critics else None
    if o.reward == "per_uav" and heads is not None and heads != env.num_uavs:
        raise ValueError(
            "algo.objective.reward=per_uav needs a critic with one value head per UAV "
            f"(model.critic=pooled), got model.critic={model.critic!r} with {heads}; use "
            "algo.objective.reward=shared")
    loss = _build("objective", o, policy, critics, drop=("reward",),
                  reward_key=REWARD_KEYS[o.reward])
    # the behaviour term (train.clone_regularization) is passed only where a run has one,
    # so that a user's updater without the argument builds as before
    updater = _build("updater", algo.updater, loss, env,
                     **({} if behaviour is None else {"behaviour": behaviour}))
    exploration = _build("exploration", algo.exploration, loss.policy)
    return Algorithm(policy, exploration, loss, updater)


def _build_on_policy(env: ITDTConfig, model: ModelConfig, algo: AlgoConfig,
                     policy: JointPolicy) -> Algorithm:
    """The on-policy parts: the objective ``(policy, value)``, the updater ``(loss,
    env)``, the exploration ``(loss.policy)``."""
    value = build_value(env, model, algo.objective.value)
    # the UAVs' weights credited on their slot's share need its baseline (a value network
    # too, so sized by the same model keys)
    passed = ({"weights_baseline": make_own_tasks_value(
        env, pair_cells=model.pair_cells, head_cells=model.critic_cells,
        activation=model.activation)}
        if getattr(algo.objective, "weights_advantage", None) == "slot" else {})
    # the sensors' difference credit reads the environment's slot model
    if getattr(algo.objective, "sensor_advantage", None) == "difference":
        passed["slot_model"] = SlotModel(env)
    loss = _build("objective", algo.objective, policy, value, drop=("value",), **passed)
    updater = _build("updater", algo.updater, loss, env)
    exploration = _build("exploration", algo.exploration, loss.policy)
    return Algorithm(policy, exploration, loss, updater, on_policy=True)
