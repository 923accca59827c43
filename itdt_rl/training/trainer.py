"""The training loop: collect, update, evaluate, log, checkpoint (off-policy: whole
episodes into a replay buffer and updates from it; on-policy: a batch of the current
policy's slots, updated on and discarded)."""
from __future__ import annotations

import contextlib
import json
import logging
import math
import random
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from torchrl.collectors import Collector
from tqdm.auto import tqdm

from itdt_rl.assembly import build_algorithm
from itdt_rl.envs import ITDTEnv
from itdt_rl.metrics import evaluate_policy, rollout_metrics
from itdt_rl.replay import build_replay, load_replay_state_dict, replay_state_dict
from itdt_rl.training import checkpoint as ckpt
from itdt_rl.training.behaviour_cloning import (
    behaviour_regularizer,
    clone_actors,
    run_reference_frames,
)
from itdt_rl.training.config import RunConfig
from itdt_rl.training.divergence import DivergenceError, check_finite
from itdt_rl.training.logs import make_logger, truncate_scalars
from itdt_rl.training.on_policy import OnPolicyIteration
from itdt_rl.training.run_state import RunState
from itdt_rl.training.warm_start import sync_target_actors, target_actors, warm_start
from itdt_rl.utils.compiled import compile_networks

logger = logging.getLogger(__name__)


def run_config_dict(run: RunConfig) -> dict:
    """A run config as plain data (for checkpoints, config.yaml and summaries).

    Examples:
        >>> run_config_dict(RunConfig.from_mapping({}))["algo"]["updater"]["_target_"]
        'itdt_rl.updaters.SequentialUpdater'
    """
    return {
        "env": run.env.to_dict(),
        "algo": asdict(run.algo),
        "model": asdict(run.model),
        "replay": asdict(run.replay),
        "train": asdict(run.train),
        "seed": run.seed,
    }


#: The train settings that change where a run trains or what it keeps, not what it
#: learns: a resumed run need not match them (and checkpoints from before them have none).
_NOT_LEARNED = ("device", "keep_replay")


def _without_device(config: dict) -> dict:
    """A run config less ``train.device`` and ``train.keep_replay`` (:data:`_NOT_LEARNED`)."""
    train = config.get("train")
    if not isinstance(train, dict):
        return config
    return {**config, "train": {k: v for k, v in train.items() if k not in _NOT_LEARNED}}


class Trainer:
    """Trains one algorithm on the ITDT environment, logging into ``run_dir``.

    Each iteration collects ``train.episodes_per_iteration`` whole episodes in each of
    the ``train.num_envs`` environments with a TorchRL
    :class:`~torchrl.collectors.Collector`, adds them to the replay buffer, and
    (once the warm-up frames are collected) makes ``train.updates_per_iteration``
    updates. It logs a CSV row per metric, evaluates the deterministic policy on seeded
    episodes, and checkpoints models, optimizers, replay buffer, RNG states and counters
    (the replay in a file of its own, removed when the run finishes unless
    ``train.keep_replay``). A non-finite loss or evaluation return stops the run at that
    iteration with a :class:`~itdt_rl.training.divergence.DivergenceError` (its row
    logged, its checkpoint not written, ``summary.json`` saying why).

    The networks, the replay storage and the updates are on ``train.device``; the
    environments step on the CPU, and the collector moves each step's data between the
    two (its ``policy_device``, ``env_device`` and ``storing_device``).

    An on-policy algorithm (:attr:`~itdt_rl.assembly.Algorithm.on_policy`: MAPPO, IPPO,
    HAPPO) runs an :class:`~itdt_rl.training.on_policy.OnPolicyIteration` in place of the
    collector, the replay and its updates: each iteration collects ``train.num_envs`` x
    ``algo.updater.steps`` slots with the current stochastic policy (continuing the
    episodes of the last), makes the updater's epochs x minibatches on them and discards
    them. Evaluation (of the policy's mode), ``train.deliver``, the logs, the budget, the
    non-finite stop and the checkpoints are the same; a checkpoint holds the collection's
    state (the environments' current slot and generator) in place of a replay, so a
    resume mid-episode is bit-exact.

    Args:
        run: the validated run config.
        run_dir: the run directory (Hydra's output directory).

    Keyword Args:
        resume: continue from ``run_dir``'s last checkpoint.

    Examples:
        >>> import tempfile
        >>> run = RunConfig.from_mapping({
        ...     "env": {"num_uavs": 2, "num_sensors": 3, "episode_length": 5},
        ...     "model": {"actor_cells": [16], "critic_cells": [16]},
        ...     "algo": {"exploration": {"warmup_frames": 10}},
        ...     "replay": {"batch_size": 8},
        ...     "train": {"num_envs": 4, "total_frames": 40, "updates_per_iteration": 2,
        ...               "eval_every": 1, "eval_episodes": 2, "progress": False}})
        >>> summary = Trainer(run, tempfile.mkdtemp()).train()
        >>> summary["iterations"], summary["frames"]
        (2, 40)
    """

    def __init__(self, run: RunConfig, run_dir: Path | str, *, resume: bool = False) -> None:
        self.run, self.run_dir = run, Path(run_dir)
        t = run.train
        torch.set_num_threads(t.threads)
        torch.manual_seed(run.seed)
        np.random.seed(run.seed)
        random.seed(run.seed)
        self.device = torch.device(t.device)
        self.env = ITDTEnv(run.env, batch_size=[t.num_envs], seed=run.seed)
        with self.device:  # every parameter and buffer is created there
            self.algo = build_algorithm(run.env, run.model, run.algo,
                                        behaviour=behaviour_regularizer(run))
        if self.algo.on_policy:
            self.on_policy_iteration = OnPolicyIteration(
                self.env, self.algo.loss.policy, self.algo.loss, self.algo.updater,
                steps=self.algo.updater.steps)
            self.frames_per_iteration = t.num_envs * self.on_policy_iteration.steps
            self.replay = None
        else:
            self.on_policy_iteration = None
            self.frames_per_iteration = (t.num_envs * run.env.episode_length
                                         * t.episodes_per_iteration)
            if t.compile:
                compile_networks(self.algo.networks())
            self.replay = build_replay(run.replay, run.env, device=self.device)
        self.total_iterations = math.ceil(t.total_frames / self.frames_per_iteration)
        self.state = RunState()  # what a checkpoint saves of the run's progress
        self.best_policy: dict[str, torch.Tensor] | None = None  # train.deliver=best
        if resume:
            if getattr(self.algo.updater, "behaviour", None) is not None:  # not checkpointed:
                self.algo.updater.behaviour.load(  # rolled out again, with the same seeds
                    run_reference_frames(self.run).to(self.device))
            self._resume()  # (and restores its draws' RNG with the updater, after them)
        else:
            if t.init_from is not None:
                self.state.warm_start = warm_start(self.algo, t.init_from)
                logger.info("warm start from %s: %s", t.init_from, self.state.warm_start)
            if t.clone_from is not None:
                self.state.clone = self._clone(t)
        self.logger = make_logger(self.run_dir)

    def _clone(self, t) -> dict[str, float]:
        """Fits the actors to ``train.clone_from``'s decisions, its frames into the
        replay; the fit's losses, frames and seconds (counted in the time budget)."""
        start = time.perf_counter()
        data = run_reference_frames(self.run).to(self.device)  # where the actors are
        losses = clone_actors(self.algo.policy, data, steps=t.clone_steps,
                              batch_size=self.run.replay.batch_size, seed=self.run.seed)
        sync_target_actors(self.algo)
        self.replay.extend(data)
        if self.algo.updater.behaviour is not None:
            self.algo.updater.behaviour.load(data)
        seconds = time.perf_counter() - start
        self.state.elapsed += seconds
        logger.info("cloned %s: %d frames, %d steps, %.0f s, final losses %s", t.clone_from,
                    data.numel(), t.clone_steps, seconds, losses)
        return {"reference_frames": float(data.numel()), "seconds": seconds,
                **{f"loss_{group}": v for group, v in losses.items()}}

    # ------------------------------------------------------------------ checkpoints
    def _resume(self) -> None:
        path = ckpt.checkpoint_path(self.run_dir)
        state = ckpt.load_checkpoint(path)  # tensors and plain data only: no code runs
        saved = state["config"]
        if _without_device(saved) != _without_device(run_config_dict(self.run)):
            raise ValueError(
                f"the config of {str(self.run_dir)!r} differs from the checkpoint's; resume "
                "a run with the config it was started with"
            )
        # a finished off-policy run's replay is gone: a clear error; on-policy: none
        on_policy = self.on_policy_iteration
        replay = None if on_policy is not None else ckpt.load_replay(state, path)

        def counters() -> None:
            self.state = RunState.from_checkpoint(state)
            if self.run.train.deliver == "best" and self.state.best_iteration is not None:
                self.best_policy = dict(state["policy"])  # the delivered policy is the best

        # Everything is restored in memory before the run directory is touched (the CSV
        # truncation): a checkpoint that does not restore leaves the directory as it was.
        if on_policy is None:
            collection = [("replay", lambda: load_replay_state_dict(self.replay, replay)),
                          ("env_rng", lambda: self.env.set_rng_state(state["env_rng"]))]
        else:  # the environments' current slot and generator: where the collection stands
            collection = [("collection",
                           lambda: on_policy.load_collection_state(state["collection"]))]
        steps = [
            ("loss", lambda: self.algo.loss.load_state_dict(state["loss"])),
            ("updater", lambda: self.algo.updater.load_state_dict(state["updater"])),
            ("exploration", lambda: self.algo.exploration.frames.fill_(int(state["exploration_frames"]))),
            *collection,
            ("counter", counters),
            ("rng", lambda: ckpt.set_rng_state(state["rng"])),
        ]
        for name, restore in steps:
            try:
                restore()
            except (KeyError, TypeError, ValueError, RuntimeError, IndexError, AttributeError) as error:
                raise ckpt.CheckpointError(
                    f"{str(path)!r}: its {name} state does not restore: {error}"
                ) from error
        truncate_scalars(self.run_dir, self.state.iteration)
        logger.info("resumed %s at iteration %d", self.run_dir, self.state.iteration)

    def _evaluated_state_dict(self) -> dict:
        with self.delivered_policy() as policy:
            return {k: v.detach().clone() for k, v in policy.state_dict().items()}

    def _delivered_state_dict(self) -> dict:
        """The weights the run saves: the best evaluated policy (``train.deliver=best``,
        once one was evaluated) or the current one."""
        if self.run.train.deliver == "best" and self.best_policy is not None:
            return self.best_policy
        return self._evaluated_state_dict()

    def save_checkpoint(self, *, final: bool = False) -> Path:
        """Writes ``checkpoints/last.pt`` and its replay file atomically (both or neither,
        :func:`~itdt_rl.training.checkpoint.save_checkpoint_files`) and returns its path.

        They hold tensors and plain data only (see :mod:`itdt_rl.training.checkpoint`).
        The ``final`` checkpoint of a finished run keeps no replay (and removes the last
        one) unless ``train.keep_replay``.
        """
        env_rng = self.env.get_rng_state()
        collection = {}
        if self.on_policy_iteration is not None:  # the environments' slot: resumed there
            collection = {"collection": self.on_policy_iteration.collection_state()}
        else:
            # The collector has already reset for the next iteration's episodes; a resumed
            # collector resets once on start, so it must redo that same episode.
            env_rng["episodes"] -= 1
        state = {
            "format": ckpt.CHECKPOINT_FORMAT,
            "version": ckpt.VERSION,
            "config": run_config_dict(self.run),
            **self.state.to_checkpoint(),
            "policy": self._delivered_state_dict(),
            "loss": self.algo.loss.state_dict(),
            "updater": self.algo.updater.state_dict(),
            "exploration_frames": int(self.algo.exploration.frames),
            "env_rng": env_rng,
            **collection,
            "rng": ckpt.rng_state(),
        }
        keep = (not final or self.run.train.keep_replay) and self.replay is not None
        replay = replay_state_dict(self.replay) if keep else None
        return ckpt.save_checkpoint_files(state, replay, self.run_dir)

    # ------------------------------------------------------------------ loop
    def _update(self) -> dict[str, float]:
        t = self.run.train
        if self.state.frames < self.algo.exploration.warmup_frames or t.updates_per_iteration == 0:
            return {}
        sums: dict[str, list[float]] = {}
        for _ in range(t.updates_per_iteration):
            for key, value in self.algo.updater.update(self.replay.sample()).items():
                sums.setdefault(key, []).append(value)
        return {key: sum(v) / len(v) for key, v in sums.items()}

    @contextlib.contextmanager
    def delivered_policy(self):
        """The policy that the run evaluates and saves: the actors themselves
        (``train.eval_policy=online``) or their Polyak average, the target actors that
        the loss keeps (``target``; a loss without target actors delivers its actors).

        Examples:
            >>> import tempfile
            >>> run = RunConfig.from_mapping({
            ...     "env": {"num_uavs": 1, "num_sensors": 2, "episode_length": 3},
            ...     "train": {"num_envs": 2, "total_frames": 6, "eval_policy": "target"}})
            >>> trainer = Trainer(run, tempfile.mkdtemp())
            >>> target = trainer.algo.loss.target_actor_network_params
            >>> with torch.no_grad():
            ...     _ = target["sensor_actor", "module", "0", "pairs", "distance_weight"].fill_(-3.0)
            >>> with trainer.delivered_policy() as policy:
            ...     print(policy.sensor_actor.module[0].pairs.distance_weight.item())
            -3.0
            >>> trainer.algo.policy.sensor_actor.module[0].pairs.distance_weight.item()  # online
            -20.0
        """
        target = target_actors(self.algo)
        if self.run.train.eval_policy == "target" and target is not None:
            with target.to_module(self.algo.policy):
                yield self.algo.policy
        else:
            yield self.algo.policy

    def _evaluate(self) -> dict[str, float]:
        t = self.run.train
        with self.delivered_policy() as policy:
            metrics, _ = evaluate_policy(
                policy, self.run.env, episodes=t.eval_episodes, seed=t.eval_seed
            )
        if self.state.best_eval is None or metrics["return"] > self.state.best_eval:
            self.state.best_eval = metrics["return"]
            self.state.best_iteration = self.state.iteration
            if t.deliver == "best":
                self.best_policy = self._evaluated_state_dict()
        return {f"eval_{k}": v for k, v in metrics.items()}

    def _collector(self) -> Collector:
        """The off-policy path's collector of whole episodes with the exploration policy."""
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
                f"{self.run.train.device!r}; create them on the default device"
            )
        return collector

    def _run_off_policy_iteration(self, batches) -> tuple[dict[str, float], int]:
        """Collects whole episodes into the replay, then the updates: the metrics and the
        frames collected."""
        data = next(batches)
        self.replay.extend(data.reshape(-1))
        self.algo.exploration.step(data.numel())
        self.state.frames += data.numel()
        self.state.iteration += 1
        metrics = {"frames": float(self.state.frames), **rollout_metrics(data, self.run.env)}
        metrics["sigma"] = self.algo.exploration.sigma
        metrics.update(self._update())
        return metrics, data.numel()

    def _run_on_policy_iteration(self) -> tuple[dict[str, float], int]:
        """One :class:`~itdt_rl.training.on_policy.OnPolicyIteration`: its metrics (the
        collected slots', the updater's PPO diagnostics, ``sigma``) and the frames."""
        out = self.on_policy_iteration()
        frames = self.frames_per_iteration
        self.algo.exploration.step(frames)
        self.state.frames += frames
        self.state.iteration += 1
        metrics = {"frames": float(self.state.frames),
                   **{k: v for k, v in out.items() if k not in ("frames", "frames_per_second")}}
        return metrics, frames

    def train(self) -> dict:
        """Runs the remaining iterations and returns the summary (also ``summary.json``)."""
        t = self.run.train
        collector = self._collector() if self.on_policy_iteration is None else None
        bar = tqdm(
            total=self.total_iterations, initial=self.state.iteration, disable=not t.progress,
            desc=self.run.algo.name,
        )
        batches = iter(collector) if collector is not None else None
        started = self.state.warm_start or self.state.clone
        if self.state.iteration == 0 and t.deliver == "best" and started:
            # A started policy (train.init_from, train.clone_from) is a candidate itself:
            # training it on against fresh critics can make it worse, and "best" then
            # delivers it. Evaluated at iteration 0, before any update; its time counts in
            # the wall-clock budget, as every evaluation's does.
            start = time.perf_counter()
            self.state.last_eval = self._evaluate()
            for name, value in {"frames": 0.0, **self.state.last_eval}.items():
                self.logger.log_scalar(name, value, step=0)
            self.state.elapsed += time.perf_counter() - start
        try:
            while self.state.iteration < self.total_iterations:
                start = time.perf_counter()
                metrics, frames = (self._run_off_policy_iteration(batches) if collector is not None
                                   else self._run_on_policy_iteration())
                out_of_time = t.max_minutes is not None and (
                    self.state.elapsed + time.perf_counter() - start >= 60.0 * t.max_minutes
                )
                last = self.state.iteration == self.total_iterations or out_of_time
                if self.state.iteration % t.eval_every == 0 or last:
                    self.state.last_eval = self._evaluate()
                    metrics.update(self.state.last_eval)
                metrics["frames_per_s"] = frames / (time.perf_counter() - start)
                for name, value in metrics.items():
                    self.logger.log_scalar(name, value, step=self.state.iteration)
                check_finite(self.state.iteration, metrics, self.run.algo)  # before any checkpoint
                if self.state.iteration % t.checkpoint_every == 0 or last:
                    # the budget is wall clock: the writing counts (a replay of a million
                    # frames is gigabytes), in the checkpoint's elapsed time and after it
                    self.state.elapsed += time.perf_counter() - start
                    start = time.perf_counter()
                    self.save_checkpoint(final=last)
                self.state.elapsed += time.perf_counter() - start
                bar.update(1)
                bar.set_postfix(ret=f"{metrics['return']:.0f}", fps=f"{metrics['frames_per_s']:.0f}")
                if out_of_time:
                    logger.info("train.max_minutes=%s reached after %d iterations",
                                t.max_minutes, self.state.iteration)
                    break
        except DivergenceError as error:
            self._write_summary(status="diverged", error=str(error))
            raise
        finally:
            bar.close()
            if collector is not None:
                collector.shutdown()
        return self._write_summary(status="finished")

    def _write_summary(self, **status) -> dict:
        summary = {
            "algo": self.run.algo.name,
            "seed": self.run.seed,
            "iterations": self.state.iteration,
            "frames": self.state.frames,
            "updates": self.algo.updater.num_updates,
            "wall_seconds": self.state.elapsed,
            "best_eval_return": self.state.best_eval,
            "best_iteration": self.state.best_iteration,
            "delivered": self.run.train.deliver,
            "delivered_iteration": (self.state.best_iteration if self.run.train.deliver == "best"
                                    else self.state.iteration),
            "warm_start": self.state.warm_start,
            "clone": self.state.clone,
            **self.state.last_eval,
            **status,
        }
        (self.run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
        return summary
