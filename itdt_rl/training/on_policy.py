"""One on-policy iteration: collect B environments x T slots with the current stochastic
policy, estimate the advantages, epochs x minibatches of updates, discard the batch.

:class:`OnPolicyIteration` is built from parts (the environment, the probabilistic
policy, the PPO objective and an on-policy updater); the trainer runs it as its collection
part (:class:`~itdt_rl.training.collection.OnPolicyCollection`): its ``collect``, then
``update`` on what it collected. Consecutive iterations continue the environments'
episodes where the last one stopped (an episode may span iterations: a cut at the end of a
batch bootstraps from the value of the next state, as a truncation does).
"""
from __future__ import annotations

import copy
import time

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from itdt_rl.envs.itdt_env import ITDTEnv
from itdt_rl.metrics import rollout_metrics
from itdt_rl.modules.probabilistic import ProbabilisticJointPolicy
from itdt_rl.objectives.ppo import MultiGroupPPOLoss
from itdt_rl.updaters.on_policy import OnPolicyUpdater


class OnPolicyIteration:
    """Collect, estimate advantages, update, discard: one call is one iteration.

    Args:
        env: the batched environment (its B environments are the batch's rows).
        policy: the probabilistic joint policy that collects and is trained.
        loss: the PPO objective over ``policy``.
        updater: the on-policy updater over ``loss`` (its optimizers are the run's).

    Keyword Args:
        steps: T, the slots each environment steps per iteration.

    Calling it returns the diagnostics: the updater's (losses, each group's entropy, KL
    and clip fraction, the value's explained variance), the collected slots'
    :func:`~itdt_rl.metrics.rollout_metrics` (``return`` per finished episode, mean
    ``utility``, ...), the collected slots' mean ``reward``, the UAVs' mean standard
    deviation ``sigma``, the sensors' temperature ``sensor_temperature``, the ``frames`` so
    far and the iteration's ``frames_per_second``.
    :meth:`state_dict` holds everything a resumed run needs to continue bit-exactly on
    the same device and thread count: the networks, the optimizers, the collection's
    state (:meth:`collection_state`: the environments' current state and generator) and
    torch's RNG.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig
        >>> from itdt_rl.modules.builders import ModelConfig, build_joint_policy
        >>> from itdt_rl.modules.probabilistic import make_probabilistic_policy
        >>> from itdt_rl.modules.values import make_pooled_value
        >>> from itdt_rl.updaters.on_policy import SimultaneousPPOUpdater
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4),
        ...               batch_size=[4], seed=0)
        >>> policy = make_probabilistic_policy(build_joint_policy(env.config, ModelConfig([8], [8])))
        >>> loss = MultiGroupPPOLoss(policy, make_pooled_value(env.config, pair_cells=[8]))
        >>> iteration = OnPolicyIteration(env, policy, loss, SimultaneousPPOUpdater(loss), steps=3)
        >>> metrics = iteration()
        >>> metrics["frames"], sorted(k for k in metrics if k.startswith("entropy"))
        (12, ['entropy_sensor', 'entropy_uav'])
    """

    def __init__(self, env: ITDTEnv, policy: ProbabilisticJointPolicy, loss: MultiGroupPPOLoss,
                 updater: OnPolicyUpdater, *, steps: int) -> None:
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ValueError(f"steps must be a positive integer, got {steps!r}")
        if loss.policy is not policy or updater.loss is not loss:
            raise ValueError("the loss must be over the policy, and the updater over the loss")
        batch = env.batch_size[0] * steps
        if batch < updater.minibatches:
            raise ValueError(f"B x T = {batch} samples cannot make {updater.minibatches} "
                             "minibatches")
        self.env, self.policy, self.loss, self.updater = env, policy, loss, updater
        self.steps = steps
        self.frames = 0
        self._carry: TensorDictBase | None = None

    @torch.no_grad()
    def collect(self) -> TensorDictBase:
        """``[B, T]`` transitions of the current stochastic policy, continuing the
        episodes of the last call."""
        with set_exploration_type(ExplorationType.RANDOM):
            batch = self.env.rollout(self.steps, self.policy, tensordict=self._carry,
                                     auto_reset=self._carry is None,
                                     break_when_any_done=False)
        self._carry = self.env.maybe_reset(step_mdp(batch[..., -1], exclude_action=False))
        self.frames += batch.numel()
        return batch

    def batch_metrics(self, batch: TensorDictBase) -> dict[str, float]:
        """The collected slots' :func:`~itdt_rl.metrics.rollout_metrics` and mean
        ``reward``."""
        return {**rollout_metrics(batch, self.env.config),
                "reward": batch.get(("next", "reward")).mean().item()}

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """Estimates the advantages of a :meth:`collect`-ed batch and makes the updater's
        epochs x minibatches on it: the updater's diagnostics, and the policy's ``sigma``
        and ``sensor_temperature`` after them."""
        self.loss.estimate_advantages(batch)
        metrics = self.updater.update(batch)
        metrics.update({"sigma": self.policy.log_std.detach().exp().mean().item(),
                        "sensor_temperature": self.policy.temperature})
        return metrics

    def __call__(self) -> dict[str, float]:
        start = time.perf_counter()
        batch = self.collect()
        metrics = self.update(batch)
        elapsed = time.perf_counter() - start
        metrics.update({
            **self.batch_metrics(batch),
            "frames": self.frames,
            "frames_per_second": batch.numel() / max(elapsed, 1e-9),
        })
        return metrics

    def collection_state(self) -> dict:
        """Where the collection stands: the frames so far, the environments' current state
        (the episodes the next call continues) and their RNG state
        (:meth:`~itdt_rl.envs.ITDTEnv.get_rng_state`, the generator's included): a copy."""
        return copy.deepcopy({
            "frames": self.frames,
            "carry": None if self._carry is None else self._carry.state_dict(),
            "env_rng": self.env.get_rng_state(),
        })

    def load_collection_state(self, state: dict) -> None:
        """Restores :meth:`collection_state`."""
        self.frames = int(state["frames"])
        self._carry = None
        if state["carry"] is not None:
            self._carry = TensorDict(batch_size=[])
            self._carry.load_state_dict(state["carry"], strict=False)
        self.env.set_rng_state(state["env_rng"])

    def state_dict(self) -> dict:
        """Networks, optimizers, the collection's state, torch's RNG: a copy, which later
        iterations leave as it is."""
        return copy.deepcopy({
            "policy": self.policy.state_dict(),
            "loss": self.loss.state_dict(),
            "updater": self.updater.state_dict(),
            **self.collection_state(),
            "torch_rng": torch.get_rng_state(),
        })

    def load_state_dict(self, state: dict) -> None:
        self.policy.load_state_dict(state["policy"])
        self.loss.load_state_dict(state["loss"])
        self.updater.load_state_dict(state["updater"])
        self.load_collection_state(state)
        torch.set_rng_state(state["torch_rng"])
