"""The training settings and the whole validated run configuration."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch

from itdt_rl.assembly import AlgoConfig
from itdt_rl.envs.config import ITDTConfig
from itdt_rl.metrics import SCORING_SEED, VALIDATION_SEED
from itdt_rl.modules.builders import ModelConfig
from itdt_rl.replay import replay_config
from itdt_rl.training.behaviour_cloning import CLONE_REFERENCES
from itdt_rl.utils.config import from_mapping, positive_ints, to_container


@dataclass
class TrainConfig:
    """How long and how a run trains (``train``; its defaults are registered as
    ``train/default`` by :mod:`itdt_rl.registry`).

    One iteration collects ``episodes_per_iteration`` whole episodes in each of the
    ``num_envs`` parallel environments, then (after warm-up) makes
    ``updates_per_iteration`` gradient updates. An on-policy algorithm's iteration is its
    updater's instead: ``num_envs`` x ``algo.updater.steps`` slots, ``algo.updater.epochs``
    x ``algo.updater.minibatches`` updates (:class:`RunConfig`).

    Args:
        num_envs: B, parallel environments of the collector.
        total_frames: frames to collect in all (rounded up to whole iterations).
        episodes_per_iteration: episodes per environment per iteration.
        updates_per_iteration: gradient updates per iteration.
        eval_every: a deterministic evaluation every this many iterations (and at the end).
        eval_episodes: evaluation episodes (run in parallel, seeded by ``eval_seed``).
        eval_seed: seed of the evaluation episodes: the validation episodes (777 by
            default), not the scoring episodes of ``python -m itdt_rl.evaluate`` (seed
            12345), so that keeping the best policy never selects on what it is scored on.
        deliver: the policy that the run saves (and ``evaluate policy=<run dir>`` scores):
            ``"best"``, the evaluated policy with the highest validation return so far
            (the final iterate included; with ``init_from`` or ``clone_from``, the started
            policy too, evaluated at iteration 0), or ``"last"``, the one at the end of the run.
            ``"best"`` needs ``eval_seed`` other than the scoring seed.
        init_from: a run directory, checkpoint or policy file whose weights start this
            run (:func:`itdt_rl.training.warm_start.warm_start`): its actors (and their
            target copies), and from a run directory or checkpoint its critics too. A
            set-based policy may come from another N and R. ``None``: a fresh start.
        checkpoint_every: a checkpoint every this many iterations (and at the end).
        threads: torch intra-op threads (one by default: docs/learning.md, "Speed",
            says what a second buys).
        progress: show a tqdm progress bar.
        max_minutes: a wall-clock budget (minutes of the training loop, collection,
            updates, evaluations and checkpoints included, summed over resumes): the
            iteration that crosses it is the last (evaluated and checkpointed). The
            default, 27, makes ``python -m itdt_rl.train`` end within half an hour;
            ``None``: only ``total_frames`` ends the run (the sweeps of
            ``itdt_rl/conf/experiment/`` set that).
        eval_policy: the policy that the run evaluates and saves (the one
            ``python -m itdt_rl.evaluate policy=<run dir>`` scores): ``"target"``, the
            Polyak average of the actors (the target actors, tau per actor update),
            or ``"online"``, the actors' last iterate.
        device: where the networks (policy, critics, their target copies), the replay
            storage and the gradient updates live: ``"cpu"`` or a CUDA device
            (``"cuda"``, ``"cuda:1"``); the environments always step on the CPU. Checked
            when the config is read: a CUDA device needs ``torch.cuda.is_available()``.
        compile: run the networks' forwards that need no gradient (the targets, the
            other group's actor in each actor loss, collection and evaluation) through
            ``torch.compile`` (:mod:`itdt_rl.utils.compiled`; its gain is measured in
            docs/learning.md, "Speed"); the first iterations are slower while it
            compiles, and floats equal eager's only to rounding.
        clone_from: a reference whose decisions the actors are fitted to before the RL
            updates (:mod:`itdt_rl.training.behaviour_cloning`): ``"greedy"`` or
            ``"optimum"`` (the exact per-slot optimum, a program solved per environment
            and slot; docs/learning.md gives its time). An option beyond the paper, off
            (``None``) by default; its time counts in ``max_minutes``.
        clone_frames: the reference's frames (whole episodes in ``clone_envs``
            environments) that the actors are fitted to; they also go into the replay.
        clone_envs: the environments the reference is rolled out in; ``None``: as many
            as ``num_envs``. Fewer envs make fewer frames per episode, which is what an
            expensive reference needs (the optimum solves each environment's slot).
        clone_regularization: TD3+BC's ``alpha``
            (:class:`~itdt_rl.objectives.behaviour.BehaviourRegularizer`): every actor
            update after the fit adds its group's fit loss on a batch of the reference's
            frames to ``alpha / mean|Q|`` times its actor loss, so that the updates stay
            near the reference's decisions (2.5 in TD3+BC; larger leaves them sooner).
            ``None`` (the default): off. Needs ``clone_from``. Beyond the paper.
        clone_steps: the Adam steps of that fit (batches of ``replay.batch_size`` slots).
        keep_replay: keep the replay buffer's file when the run finishes, so that a
            finished run can be resumed past its end; by default it is kept only while the
            run can be interrupted and resumed, and a finished run keeps its policy,
            networks, optimizers, RNG states and logs (docs/experiments.md gives their
            sizes).

    Examples:
        >>> TrainConfig(deliver="best", eval_seed=12345)
        Traceback (most recent call last):
        ...
        ValueError: train.deliver='best' selects on the evaluation episodes, and train.eval_seed=12345 is the scoring episodes' seed: that would inflate every score; use another train.eval_seed, or train.deliver=last
        >>> TrainConfig(num_envs=0)
        Traceback (most recent call last):
        ...
        ValueError: train.num_envs must be a positive integer, got 0
        >>> TrainConfig(device="gpu")
        Traceback (most recent call last):
        ...
        ValueError: train.device must be 'cpu' or a cuda device such as 'cuda' or 'cuda:1', got 'gpu'
    """

    num_envs: int = 64
    total_frames: int = 1_000_000
    episodes_per_iteration: int = 1
    updates_per_iteration: int = 64
    eval_every: int = 10
    eval_episodes: int = 16
    eval_seed: int = VALIDATION_SEED
    checkpoint_every: int = 25
    threads: int = 1
    progress: bool = True
    max_minutes: float | None = 27.0
    eval_policy: str = "target"
    device: str = "cpu"
    deliver: str = "best"
    init_from: str | None = None
    keep_replay: bool = False
    compile: bool = False
    clone_from: str | None = None
    clone_frames: int = 16_000
    clone_steps: int = 1_000
    clone_envs: int | None = None
    clone_regularization: float | None = None

    def __post_init__(self) -> None:
        positive_ints(self, "train", ("num_envs", "total_frames", "episodes_per_iteration",
                                      "eval_every", "eval_episodes", "checkpoint_every", "threads",
                                      "clone_frames", "clone_steps"))
        if self.clone_envs is not None:
            positive_ints(self, "train", ("clone_envs",))
        if self.max_minutes is not None and (
            isinstance(self.max_minutes, bool) or not isinstance(self.max_minutes, (int, float))
            or not self.max_minutes > 0
        ):
            raise ValueError(f"train.max_minutes must be positive or null, got {self.max_minutes!r}")
        if self.eval_policy not in ("target", "online"):
            raise ValueError(
                f"train.eval_policy must be 'target' or 'online', got {self.eval_policy!r}")
        if isinstance(self.eval_seed, bool) or not isinstance(self.eval_seed, int):
            raise ValueError(f"train.eval_seed must be an integer, got {self.eval_seed!r}")
        if self.deliver not in ("best", "last"):
            raise ValueError(f"train.deliver must be 'best' or 'last', got {self.deliver!r}")
        if self.deliver == "best" and self.eval_seed == SCORING_SEED:
            raise ValueError(
                f"train.deliver='best' selects on the evaluation episodes, and train.eval_seed="
                f"{self.eval_seed} is the scoring episodes' seed: that would inflate every score; "
                "use another train.eval_seed, or train.deliver=last")
        if self.clone_from is not None and self.clone_from not in CLONE_REFERENCES:
            raise ValueError(f"train.clone_from must be one of {list(CLONE_REFERENCES)} or null, "
                             f"got {self.clone_from!r}")
        reg = self.clone_regularization
        if reg is not None:
            if isinstance(reg, bool) or not isinstance(reg, (int, float)) or not reg > 0:
                raise ValueError(f"train.clone_regularization must be positive or null, got {reg!r}")
            if self.clone_from is None:
                raise ValueError(f"train.clone_regularization={reg!r} keeps the actors near the "
                                 "cloned reference's decisions, and train.clone_from is null: "
                                 "set train.clone_from (greedy or optimum)")
        if self.init_from is not None and (not isinstance(self.init_from, str) or not self.init_from):
            raise ValueError(f"train.init_from must be a path or null, got {self.init_from!r}")
        if not isinstance(self.updates_per_iteration, int) or self.updates_per_iteration < 0:
            raise ValueError(
                "train.updates_per_iteration must be a non-negative integer, got "
                f"{self.updates_per_iteration!r}"
            )
        for name in ("keep_replay", "compile"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"train.{name} must be true or false, got {getattr(self, name)!r}")
        self._check_device()

    def _check_device(self) -> None:
        try:
            device = torch.device(self.device) if isinstance(self.device, str) else None
        except RuntimeError:  # torch's "Invalid device string" and "Expected one of cpu, ..."
            device = None
        if device is None or device.type not in ("cpu", "cuda"):
            raise ValueError("train.device must be 'cpu' or a cuda device such as 'cuda' or "
                             f"'cuda:1', got {self.device!r}")
        if device.type == "cuda":
            if not torch.cuda.is_available():
                raise ValueError(
                    f"train.device={self.device!r} but torch.cuda.is_available() is False")
            if device.index is not None and device.index >= torch.cuda.device_count():
                raise ValueError(f"train.device={self.device!r} but this machine has "
                                 f"{torch.cuda.device_count()} cuda device(s)")


@dataclass
class RunConfig:
    """Everything a run needs, validated before any work starts.

    An on-policy algorithm (``algo=mappo``, ``ippo``, ``happo``: :attr:`AlgoConfig.on_policy`)
    collects ``train.num_envs`` x ``algo.updater.steps`` slots per iteration and keeps no
    replay (``replay.*``, ``train.episodes_per_iteration`` and
    ``train.updates_per_iteration`` are unused); the train keys that need a replay, target
    actors or networks compiled for the off-policy update are refused
    (:data:`OFF_POLICY_ONLY`).

    Examples:
        >>> run = RunConfig.from_mapping({"env": {"num_uavs": 2}, "algo": {"name": "x"}})
        >>> run.env.num_uavs, run.replay.batch_size
        (2, 256)
        >>> RunConfig.from_mapping({"env": {"num_uavs": -1}})
        Traceback (most recent call last):
        ...
        ValueError: num_uavs must be a positive integer, got -1
        >>> RunConfig.from_mapping({"algo": {"objective": {"kind": "ppo"},
        ...     "updater": {"kind": "simultaneous_ppo"}, "exploration": {"kind": "on_policy"}},
        ...     "train": {"clone_from": "greedy"}})
        Traceback (most recent call last):
        ...
        ValueError: train.clone_from='greedy' is off-policy only: it fits the actors to a reference and puts its frames into the replay buffer, and an on-policy algorithm keeps none (its updates must see its own policy's samples); leave train.clone_from at its default (null), or start the actors with train.init_from
    """

    env: ITDTConfig
    algo: AlgoConfig
    model: ModelConfig
    replay: Any  # ReplayConfig, or a replay part's config (itdt_rl.replay.replay_config)
    train: TrainConfig
    seed: int = 0

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> RunConfig:
        cfg = dict(to_container(mapping) or {})
        seed = cfg.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        return cls(
            env=ITDTConfig.from_mapping(cfg.get("env") or {}),
            algo=AlgoConfig.from_mapping(cfg.get("algo") or {}),
            model=ModelConfig.from_mapping(cfg.get("model") or {}),
            replay=replay_config(cfg.get("replay") or {}),
            train=from_mapping(TrainConfig, cfg.get("train"), "train"),
            seed=seed,
        )

    def __post_init__(self) -> None:
        if not self.algo.on_policy:
            return
        t = self.train
        for key, (default, why) in OFF_POLICY_ONLY.items():
            if getattr(t, key) != default:
                raise ValueError(f"train.{key}={getattr(t, key)!r} is off-policy only: {why}; "
                                 f"leave train.{key} at its default ({_yaml(default)})"
                                 + (", or start the actors with train.init_from"
                                    if key == "clone_from" else ""))
        steps = getattr(self.algo.updater, "steps", None)
        minibatches = getattr(self.algo.updater, "minibatches", None)
        if not all(isinstance(v, int) and not isinstance(v, bool) and v > 0
                   for v in (steps, minibatches)):
            return  # the updater refuses them, naming the key, when it is built
        batch = t.num_envs * steps
        if batch < minibatches:
            raise ValueError(f"algo.updater.minibatches={minibatches} is more than the batch of "
                             f"train.num_envs x algo.updater.steps = {batch} samples")


def _yaml(value: Any) -> str:
    return "null" if value is None else str(value).lower()


#: The train keys that an on-policy algorithm refuses at other values than these (its
#: default), and why.
OFF_POLICY_ONLY = {
    "clone_from": (None, ("it fits the actors to a reference and puts its frames into the "
                          "replay buffer, and an on-policy algorithm keeps none (its updates "
                          "must see its own policy's samples)")),
    "clone_regularization": (None, ("it keeps the actors near a cloned reference's frames "
                                    "from the replay buffer, and an on-policy algorithm keeps "
                                    "none")),
    "compile": (False, ("it compiles the target and critic forwards of the off-policy "
                        "update, which an on-policy algorithm has not")),
    "device": ("cpu", ("the on-policy path collects with the networks it trains, and the "
                       "environments step on the CPU")),
}
