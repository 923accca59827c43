"""The training loop: collect, update, evaluate, log, checkpoint.

What an iteration collects and updates on is the run's collection part
(:mod:`itdt_rl.training.collection`: off-policy, whole episodes into a replay buffer and
updates on batches sampled from it; on-policy, a batch of the current policy's slots,
updated on and discarded); the rest of the loop is the same for every algorithm."""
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
from torchrl.data import ReplayBuffer
from tqdm.auto import tqdm

from itdt_rl.assembly import build_algorithm
from itdt_rl.envs import ITDTEnv
from itdt_rl.metrics import evaluate_policy
from itdt_rl.training import checkpoint as ckpt
from itdt_rl.training.behaviour_cloning import (
    behaviour_regularizer,
    clone_actors,
    run_reference_frames,
)
from itdt_rl.training.collection import build_collection
from itdt_rl.training.config import RunConfig
from itdt_rl.training.divergence import DivergenceError, check_finite
from itdt_rl.training.logs import make_logger, truncate_scalars
from itdt_rl.training.run_state import RunState
from itdt_rl.training.warm_start import sync_target_actors, target_actors, warm_start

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

    Each iteration collects and updates with the run's collection part
    (:func:`~itdt_rl.training.collection.build_collection`): off-policy,
    ``train.episodes_per_iteration`` whole episodes in each of the ``train.num_envs``
    environments into the replay buffer and (once the warm-up frames are collected)
    ``train.updates_per_iteration`` updates on batches sampled from it
    (:class:`~itdt_rl.training.collection.OffPolicyCollection`); on-policy (MAPPO, IPPO,
    HAPPO), ``train.num_envs`` x ``algo.updater.steps`` slots of the current stochastic
    policy, the updater's epochs x minibatches on them, then discarded
    (:class:`~itdt_rl.training.collection.OnPolicyCollection`). Then, for every
    algorithm, it evaluates the delivered policy on seeded episodes, logs a CSV row per
    metric, and checkpoints models, optimizers, RNG states, counters and what the
    collection part keeps (off-policy: the replay buffer, in a file of its own removed
    when the run finishes unless ``train.keep_replay``; on-policy: the environments'
    current slot and generator, so a resume mid-episode is bit-exact). A non-finite loss
    or evaluation return stops the run at that iteration with a
    :class:`~itdt_rl.training.divergence.DivergenceError` (its row logged, its checkpoint
    not written, ``summary.json`` saying why).

    The networks, the replay storage and the updates are on ``train.device``; the
    environments step on the CPU.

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
        self.collection = build_collection(run, self.env, self.algo)  # what an iteration does
        self.total_iterations = math.ceil(t.total_frames / self.frames_per_iteration)
        self.state = RunState()  # what a checkpoint saves of the run's progress
        self.best_policy: dict[str, torch.Tensor] | None = None  # train.deliver=best
        if resume:
            if self.algo.updater.behaviour is not None:  # not checkpointed:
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

    @property
    def frames_per_iteration(self) -> int:
        """The frames an iteration collects (the collection part's)."""
        return self.collection.frames_per_iteration

    @property
    def replay(self) -> ReplayBuffer | None:
        """The replay buffer the updates sample (None on-policy)."""
        return self.collection.replay

    def _clone(self, t) -> dict[str, float]:
        """Fits the actors to ``train.clone_from``'s decisions, its frames into the
        replay; the fit's losses, frames and seconds (counted in the time budget)."""
        start = time.perf_counter()
        data = run_reference_frames(self.run).to(self.device)  # where the actors are
        losses = clone_actors(self.algo.policy, data, steps=t.clone_steps,
                              batch_size=self.run.replay.batch_size, seed=self.run.seed)
        sync_target_actors(self.algo)
        self.collection.extend(data)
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

        def counters() -> None:
            self.state = RunState.from_checkpoint(state)
            if self.run.train.deliver == "best" and self.state.best_iteration is not None:
                self.best_policy = dict(state["policy"])  # the delivered policy is the best

        # Everything is restored in memory before the run directory is touched (the CSV
        # truncation): a checkpoint that does not restore leaves the directory as it was.
        steps = [
            ("loss", lambda: self.algo.loss.load_state_dict(state["loss"])),
            ("updater", lambda: self.algo.updater.load_state_dict(state["updater"])),
            ("exploration", lambda: self.algo.exploration.frames.fill_(int(state["exploration_frames"]))),
            *self.collection.restore_steps(state, path),  # reads the replay file first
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
        state = {
            "format": ckpt.CHECKPOINT_FORMAT,
            "version": ckpt.VERSION,
            "config": run_config_dict(self.run),
            **self.state.to_checkpoint(),
            "policy": self._delivered_state_dict(),
            "loss": self.algo.loss.state_dict(),
            "updater": self.algo.updater.state_dict(),
            "exploration_frames": int(self.algo.exploration.frames),
            **self.collection.checkpoint_entries(),  # env_rng (on-policy: and collection)
            "rng": ckpt.rng_state(),
        }
        return ckpt.save_checkpoint_files(state, self.collection.replay_state(final=final),
                                          self.run_dir)

    # ------------------------------------------------------------------ loop
    def _run_iteration(self) -> tuple[dict[str, float], int]:
        """Collects, then updates: the iteration's metrics and the frames it collected."""
        collected, frames = self.collection.collect()
        self.state.frames += frames
        self.state.iteration += 1
        return {"frames": float(self.state.frames), **collected, **self._update()}, frames

    def _update(self) -> dict[str, float]:
        """The iteration's updates (the collection part's), the numbers they log."""
        return self.collection.update(self.state.frames)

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

    def _evaluate_started_policy(self) -> None:
        """A started policy (train.init_from, train.clone_from) is a candidate itself:
        training it on against fresh critics can make it worse, and ``train.deliver=best``
        then delivers it. Evaluated and logged at iteration 0, before any update; its time
        counts in the wall-clock budget, as every evaluation's does."""
        started = self.state.warm_start or self.state.clone
        if self.state.iteration == 0 and self.run.train.deliver == "best" and started:
            start = time.perf_counter()
            self.state.last_eval = self._evaluate()
            self._log({"frames": 0.0, **self.state.last_eval}, step=0)
            self.state.elapsed += time.perf_counter() - start

    def _log(self, metrics: dict[str, float], *, step: int) -> None:
        for name, value in metrics.items():
            self.logger.log_scalar(name, value, step=step)

    def train(self) -> dict:
        """Runs the remaining iterations and returns the summary (also ``summary.json``)."""
        t = self.run.train
        self.collection.start()
        bar = tqdm(
            total=self.total_iterations, initial=self.state.iteration, disable=not t.progress,
            desc=self.run.algo.name,
        )
        self._evaluate_started_policy()
        try:
            while self.state.iteration < self.total_iterations:
                start = time.perf_counter()
                metrics, frames = self._run_iteration()  # collect, update
                out_of_time = t.max_minutes is not None and (
                    self.state.elapsed + time.perf_counter() - start >= 60.0 * t.max_minutes
                )
                last = self.state.iteration == self.total_iterations or out_of_time
                if self.state.iteration % t.eval_every == 0 or last:
                    self.state.last_eval = self._evaluate()
                    metrics.update(self.state.last_eval)
                metrics["frames_per_s"] = frames / (time.perf_counter() - start)
                self._log(metrics, step=self.state.iteration)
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
            self.collection.close()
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
