"""The trainer's collection part: what an iteration collects and updates on, and what a
checkpoint keeps of it.

The trainer drives one :class:`Collection` and nothing path-specific: :meth:`~Collection.start`
before its iterations and :meth:`~Collection.close` after them; per iteration
:meth:`~Collection.collect`, then :meth:`~Collection.update`; per checkpoint
:meth:`~Collection.checkpoint_entries` and :meth:`~Collection.replay_state`; on resume
:meth:`~Collection.restore_steps`. :func:`build_collection` picks an algorithm's part:

- :class:`OffPolicyCollection` (SU-HATD3, MATD3, HASAC, ...): whole episodes of the
  exploration policy, collected by a TorchRL :class:`~torchrl.collectors.Collector` into a
  replay buffer, then ``train.updates_per_iteration`` updates on batches sampled from it
  (once ``algo.exploration.warmup_frames`` are collected);
- :class:`OnPolicyCollection` (MAPPO, IPPO, HAPPO): an
  :class:`~itdt_rl.training.on_policy.OnPolicyIteration`'s B x T slots of the current
  stochastic policy (continuing the last iteration's episodes), the updater's epochs x
  minibatches on them, and the batch discarded.
"""
from __future__ import annotations

import abc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.data import ReplayBuffer

from itdt_rl.assembly import Algorithm
from itdt_rl.envs import ITDTEnv
from itdt_rl.metrics import rollout_metrics
from itdt_rl.replay import build_replay, load_replay_state_dict, replay_state_dict
from itdt_rl.training import checkpoint as ckpt
from itdt_rl.training.config import RunConfig
from itdt_rl.training.on_policy import OnPolicyIteration
from itdt_rl.utils.compiled import compile_networks

__all__ = ["Collection", "OffPolicyCollection", "OnPolicyCollection", "RestoreStep",
           "build_collection"]

#: A named step of a resume: the trainer runs it and, if it fails, names it in the
#: :class:`~itdt_rl.training.checkpoint.CheckpointError` it raises.
RestoreStep = tuple[str, Callable[[], None]]


class Collection(abc.ABC):
    """What a trainer collects and updates on each iteration, and the state of it that a
    checkpoint keeps (:class:`OffPolicyCollection`, :class:`OnPolicyCollection`).

    An iteration is :meth:`collect` then :meth:`update`. :meth:`checkpoint_entries` are
    the entries of a checkpoint that it owns (``replay_state`` goes to the replay file
    beside it), and :meth:`restore_steps` restore them, in memory, from a loaded one.

    Examples:
        >>> sorted(Collection.__abstractmethods__)
        ['checkpoint_entries', 'collect', 'restore_steps', 'update']
    """

    #: frames one iteration collects
    frames_per_iteration: int
    #: the replay buffer the updates sample (None: they use the collected frames alone)
    replay: ReplayBuffer | None = None

    def start(self) -> None:
        """Readies the collection for a run's (or a resumed run's) iterations."""

    def close(self) -> None:
        """Releases what :meth:`start` built."""

    @abc.abstractmethod
    def collect(self) -> tuple[dict[str, float], int]:
        """Collects one iteration's frames: the metrics of what it collected, and how many
        frames (the exploration policy has counted them)."""

    @abc.abstractmethod
    def update(self, frames: int) -> dict[str, float]:
        """The updates of the iteration just collected, ``frames`` being the run's frames so
        far: the numbers they log."""

    @abc.abstractmethod
    def checkpoint_entries(self) -> dict[str, Any]:
        """The checkpoint's entries that hold where the collection stands (tensors and
        plain data)."""

    def replay_state(self, *, final: bool) -> dict | None:
        """What the checkpoint's replay file holds (``final``: the run's last checkpoint),
        or None for no replay file."""
        return None

    @abc.abstractmethod
    def restore_steps(self, state: dict, path: Path) -> list[RestoreStep]:
        """The named steps that restore :meth:`checkpoint_entries` (and the replay) from
        ``state``, the checkpoint loaded from ``path``; none touches the run directory."""

    def extend(self, data: TensorDictBase) -> None:
        """Adds frames collected elsewhere (``train.clone_from``'s reference) to what the
        updates sample.

        Raises:
            ValueError: the updates sample no frames but their own collection's.
        """
        raise ValueError(f"{type(self).__name__} updates on its own collection's frames "
                         "alone: it takes no frames from elsewhere (train.clone_from)")


class OffPolicyCollection(Collection):
    """Whole episodes into a replay buffer, and updates on batches sampled from it.

    Each iteration collects ``train.episodes_per_iteration`` whole episodes in each of the
    ``train.num_envs`` environments with a TorchRL :class:`~torchrl.collectors.Collector`
    (built by :meth:`start`) and the exploration policy, adds them to the replay buffer
    (``replay``, on ``train.device``) and, once ``algo.exploration.warmup_frames`` are
    collected, makes ``train.updates_per_iteration`` updates. A checkpoint holds the
    environments' RNG state (``env_rng``) and the replay buffer (its own file; none in a
    finished run's final checkpoint unless ``train.keep_replay``). ``train.compile``
    compiles the networks.

    Args:
        run: the validated run config.
        env: the batched environments (``train.num_envs``; they step on the CPU).
        algo: the off-policy algorithm (its networks on ``train.device``).

    Examples:
        >>> from itdt_rl.assembly import build_algorithm
        >>> run = RunConfig.from_mapping({
        ...     "env": {"num_uavs": 1, "num_sensors": 2, "episode_length": 3},
        ...     "model": {"actor_cells": [8], "critic_cells": [8]},
        ...     "algo": {"exploration": {"warmup_frames": 0}}, "replay": {"batch_size": 4},
        ...     "train": {"num_envs": 2, "updates_per_iteration": 2}})
        >>> env = ITDTEnv(run.env, batch_size=[2], seed=0)
        >>> algo = build_algorithm(run.env, run.model, run.algo)
        >>> collection = OffPolicyCollection(run, env, algo)
        >>> collection.start()
        >>> metrics, frames = collection.collect()  # 2 envs x 1 episode of 3 slots
        >>> frames, len(collection.replay), int(algo.exploration.frames)
        (6, 6, 6)
        >>> updates = collection.update(frames)  # 2 updates, their metrics averaged
        >>> algo.updater.num_updates, "loss_critic" in updates
        (2, True)
        >>> collection.close()
    """

    def __init__(self, run: RunConfig, env: ITDTEnv, algo: Algorithm) -> None:
        t = run.train
        self.env, self.algo, self.env_config = env, algo, run.env
        self.device = torch.device(t.device)
        self.updates_per_iteration, self.keep_replay = t.updates_per_iteration, t.keep_replay
        self.frames_per_iteration = t.num_envs * run.env.episode_length * t.episodes_per_iteration
        if t.compile:
            compile_networks(algo.networks())
        self.replay = build_replay(run.replay, run.env, device=self.device)
        self._collector: Collector | None = None
        self._batches = None

    def start(self) -> None:
        """Builds the collector of whole episodes with the exploration policy.

        Raises:
            ValueError: the exploration policy has parameters or buffers off
                ``train.device`` (TorchRL would collect with a copy of it).
        """
        # The collector calls the policy once on construction to find its output keys; with
        # exploration noise that draws from torch's RNG. Fork the RNG around it, so that a
        # resumed run (which builds its collector after restoring the RNG) draws exactly
        # what the uninterrupted run draws.
        with torch.random.fork_rng(devices=[]):
            collector = Collector(
                self.env,
                self.algo.exploration,
                frames_per_batch=self.frames_per_iteration,
                total_frames=-1,
                auto_register_policy_transforms=False,
                policy_device=self.device,
                env_device=self.env.device,
                storing_device=self.device,
            )
        if collector.policy is not self.algo.exploration:
            collector.shutdown()
            raise ValueError(  # TorchRL collects with a copy: it would never see the updates
                "the exploration policy has parameters or buffers off train.device="
                f"{str(self.device)!r}; create them on the default device"
            )
        self._collector, self._batches = collector, iter(collector)

    def close(self) -> None:
        if self._collector is not None:
            self._collector.shutdown()
        self._collector = self._batches = None

    def collect(self) -> tuple[dict[str, float], int]:
        """Whole episodes into the replay: their :func:`~itdt_rl.metrics.rollout_metrics`
        and the exploration's ``sigma`` after counting them, and their frames."""
        if self._batches is None:
            raise RuntimeError("OffPolicyCollection.collect before start()")
        data = next(self._batches)
        self.replay.extend(data.reshape(-1))
        self.algo.exploration.step(data.numel())
        metrics = {**rollout_metrics(data, self.env_config), "sigma": self.algo.exploration.sigma}
        return metrics, data.numel()

    def update(self, frames: int) -> dict[str, float]:
        """``train.updates_per_iteration`` updates on replay batches, their metrics
        averaged; none (and no metrics) before the warm-up frames are collected."""
        if frames < self.algo.exploration.warmup_frames or self.updates_per_iteration == 0:
            return {}
        sums: dict[str, list[float]] = {}
        for _ in range(self.updates_per_iteration):
            for key, value in self.algo.updater.update(self.replay.sample()).items():
                sums.setdefault(key, []).append(value)
        return {key: sum(v) / len(v) for key, v in sums.items()}

    def checkpoint_entries(self) -> dict[str, Any]:
        env_rng = self.env.get_rng_state()
        # The collector has already reset for the next iteration's episodes; a resumed
        # collector resets once on start, so it must redo that same episode.
        env_rng["episodes"] -= 1
        return {"env_rng": env_rng}

    def replay_state(self, *, final: bool) -> dict | None:
        """The replay buffer's filled part; None in the ``final`` checkpoint unless
        ``train.keep_replay``."""
        return replay_state_dict(self.replay) if not final or self.keep_replay else None

    def restore_steps(self, state: dict, path: Path) -> list[RestoreStep]:
        """Reads the replay file now (a finished run's replay is gone: a clear
        :class:`~itdt_rl.training.checkpoint.CheckpointError`); the steps restore it and
        the environments' RNG."""
        replay = ckpt.load_replay(state, path)
        return [("replay", lambda: load_replay_state_dict(self.replay, replay)),
                ("env_rng", lambda: self.env.set_rng_state(state["env_rng"]))]

    def extend(self, data: TensorDictBase) -> None:
        self.replay.extend(data)


class OnPolicyCollection(Collection):
    """An :class:`~itdt_rl.training.on_policy.OnPolicyIteration` as the trainer's
    collection: each iteration collects ``train.num_envs`` x ``algo.updater.steps`` slots
    with the current stochastic policy (continuing the episodes of the last), makes the
    updater's epochs x minibatches on them, and discards them. A checkpoint holds the
    environments' RNG state (``env_rng``) and the collection's state (``collection``:
    the environments' current slot and generator), so a resume mid-episode is bit-exact;
    it has no replay file.

    Args:
        env: the batched environments (their B environments are the batch's rows).
        algo: the on-policy algorithm (:attr:`~itdt_rl.assembly.Algorithm.on_policy`).

    Examples:
        >>> from itdt_rl.assembly import AlgoConfig, build_algorithm
        >>> run = RunConfig.from_mapping({
        ...     "env": {"num_uavs": 2, "num_sensors": 3, "episode_length": 5},
        ...     "model": {"actor_cells": [8], "sensor_actor_cells": [8], "critic_cells": [8]}})
        >>> algo = build_algorithm(run.env, run.model, AlgoConfig.from_mapping({
        ...     "objective": {"kind": "ppo"}, "exploration": {"kind": "on_policy"},
        ...     "updater": {"kind": "simultaneous_ppo", "steps": 3, "minibatches": 2}}))
        >>> collection = OnPolicyCollection(ITDTEnv(run.env, batch_size=[2], seed=0), algo)
        >>> metrics, frames = collection.collect()  # 2 envs x 3 slots
        >>> frames, collection.frames_per_iteration, collection.replay
        (6, 6, None)
        >>> "loss_actor" in collection.update(frames), algo.updater.num_updates
        (True, 1)
        >>> collection.checkpoint_entries()["collection"]["carry"]["slot"].flatten().tolist()
        [3, 3]
    """

    def __init__(self, env: ITDTEnv, algo: Algorithm) -> None:
        self.iteration = OnPolicyIteration(env, algo.loss.policy, algo.loss, algo.updater,
                                           steps=algo.updater.steps)
        self.exploration = algo.exploration
        self.frames_per_iteration = env.batch_size[0] * self.iteration.steps
        self._batch: TensorDictBase | None = None

    def collect(self) -> tuple[dict[str, float], int]:
        """The slots of the current policy: their metrics
        (:meth:`~itdt_rl.training.on_policy.OnPolicyIteration.batch_metrics`) and frames."""
        self._batch = self.iteration.collect()
        frames = self._batch.numel()
        self.exploration.step(frames)
        return self.iteration.batch_metrics(self._batch), frames

    def update(self, frames: int) -> dict[str, float]:
        """The updater's epochs x minibatches on the collected slots, which are then
        discarded (:meth:`~itdt_rl.training.on_policy.OnPolicyIteration.update`)."""
        if self._batch is None:
            raise RuntimeError("OnPolicyCollection.update before collect()")
        batch, self._batch = self._batch, None
        return self.iteration.update(batch)

    def checkpoint_entries(self) -> dict[str, Any]:
        return {"env_rng": self.iteration.env.get_rng_state(),
                "collection": self.iteration.collection_state()}

    def restore_steps(self, state: dict, path: Path) -> list[RestoreStep]:
        """One step: the environments' current slot and generator, where the collection
        stands."""
        return [("collection",
                 lambda: self.iteration.load_collection_state(state["collection"]))]


def build_collection(run: RunConfig, env: ITDTEnv, algo: Algorithm) -> Collection:
    """The collection part of ``algo``: :class:`OnPolicyCollection` for an on-policy
    algorithm, else :class:`OffPolicyCollection`.

    Examples:
        >>> from itdt_rl.assembly import build_algorithm
        >>> run = RunConfig.from_mapping({"env": {"num_uavs": 1, "num_sensors": 2},
        ...                               "train": {"num_envs": 2}})
        >>> env = ITDTEnv(run.env, batch_size=[2], seed=0)
        >>> type(build_collection(run, env, build_algorithm(run.env, run.model, run.algo))).__name__
        'OffPolicyCollection'
    """
    return OnPolicyCollection(env, algo) if algo.on_policy else OffPolicyCollection(run, env, algo)
