"""The ITDT environment as a batched TorchRL :class:`~torchrl.envs.EnvBase`."""
from __future__ import annotations

import logging
import math
import random

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.observation import (
    STATE_KEYS,
    UAVObservation,
    _uav_observation,
    sensor_observation,
    uav_observation_before_offloading,
)
from itdt_rl.envs.physics import (
    _evaluate_slot,
    move_uavs,
    offloading_decision,
    own_squared_distance,
)

logger = logging.getLogger(__name__)

#: Per-slot diagnostics, zeros after reset: name -> (group or None, dtype).
DIAGNOSTICS = {
    "uav_index": "sensor",
    "steps": "sensor",
    "fidelity": "sensor",
    "rate": "sensor",
    "delay": "sensor",
    "penalty": "sensor",
    "makespan": "uav",
    "reward_share": "uav",
    "utility": None,
}


class ITDTEnv(EnvBase):
    """The GAI-empowered intelligent-transportation digital twin of the paper.

    B parallel environments of R roadside sensors and N UAVs. Each step is one slot of
    the model of ``docs/model.md``: sensors choose a UAV, UAVs choose heading, speed and step
    weights, the slot is evaluated, the UAVs move. The state lives in the tensordict (the
    public keys ``("sensor", "position")``, ``("uav", "position")`` and the like), so a
    slot can be recomputed, or set up by hand, from a tensordict alone.

    Groups: ``"sensor"`` (shape ``[B, R]``) and ``"uav"`` (shape ``[B, N]``). One shared
    ``"reward"``; ``"done"``, ``"terminated"`` and ``"truncated"`` at the root. Episodes
    are truncated (never terminated) after ``config.episode_length`` slots.

    The UAV observation depends on the sensors' actions of the same slot, so it is an
    input of the step, declared in the state spec: ``("uav", "observation")`` at the root
    of a transition is the one built from that transition's sensor actions, and it is
    written by whoever picks the actions: a policy pipeline with
    :class:`~itdt_rl.envs.observation.UAVObservation`, :meth:`rand_action` (random
    rollouts and collectors' random frames, also through a ``TransformedEnv``, which calls
    it), and :meth:`_step`, which rebuilds it into its input for a caller that set the
    actions by hand (only a bare env's step sees the caller's tensordict; a wrapper's sees
    a copy). ``reset`` outputs it as it stands before any sensor has chosen
    (:func:`~itdt_rl.envs.observation.uav_observation_before_offloading`), so the entry
    exists from the first input on; ``step_mdp`` then carries each slot's into the next
    input, where the next actions' builder replaces it. The step does not output it (it
    belongs to no ``"next"``), which keeps the step free of a ``[B, N, 3 + 7R]`` write.
    ``check_env_specs`` passes bare and wrapped. TorchRL's action-spec
    ``RandomPolicy`` cannot build it: collect random data with :meth:`rand_action` or
    :class:`itdt_rl.baselines.RandomPolicy` instead.

    Throughput: every operation is batched over the B environments and the agents, with
    no Python loop over either; ``benchmarks/env_throughput.py`` measures it (and
    :func:`itdt_rl.utils.performance.keep_freed_memory` is worth calling at large B).

    Args:
        config: the environment config (default: the spec's defaults).

    Keyword Args:
        batch_size: ``[B]``, the number of parallel environments.
        seed: seed of the environment's own generator (None: unseeded).
        device: the device of every tensor.

    Examples:
        >>> from torchrl.envs.utils import check_env_specs
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
        >>> check_env_specs(env)
        >>> from torchrl.envs import RewardSum, StepCounter, TransformedEnv
        >>> check_env_specs(TransformedEnv(env, StepCounter()).append_transform(RewardSum()))
        >>> td = env.rollout(5)
        >>> td["next", "sensor", "fidelity"].shape, td["next", "reward"].shape
        (torch.Size([4, 5, 3]), torch.Size([4, 5, 1]))
    """

    batch_locked = True

    def __init__(
        self,
        config: ITDTConfig | None = None,
        *,
        batch_size=(1,),
        seed: int | None = None,
        device: torch.device | str = "cpu",
    ) -> None:
        try:
            shape = torch.Size(batch_size)
        except TypeError:
            shape = None
        if shape is None or isinstance(batch_size, str) or len(shape) != 1 or shape[0] <= 0:
            raise ValueError(f"batch_size must be [B] with B > 0, got {batch_size!r}")
        batch_size = shape
        super().__init__(batch_size=batch_size, device=device)
        self.config = config if config is not None else ITDTConfig()
        self.uav_observation = UAVObservation(self.config)
        self._generator = torch.Generator(device=self.device)
        self._make_specs()
        self.set_seed(seed)

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        cfg, (b,) = self.config, self.batch_size
        r, n = cfg.num_sensors, cfg.num_uavs
        f32 = torch.float32

        def box(*shape, low=0.0, high=math.inf, dtype=f32):
            if math.isinf(high):
                return Unbounded(shape=shape, dtype=dtype, device=self.device)
            return Bounded(low, high, shape=shape, dtype=dtype, device=self.device)

        sensor = Composite(
            observation=box(b, r, cfg.sensor_obs_dim, high=1.0),
            position=box(b, r, 2, high=cfg.area_size),
            data_size=box(b, r),
            s_max=box(b, r),
            f_max=box(b, r),
            uav_index=box(b, r, high=n - 1, dtype=torch.int64),
            steps=box(b, r),
            fidelity=box(b, r),
            rate=box(b, r),
            delay=box(b, r),
            penalty=box(b, r),
            shape=(b, r),
        )
        uav = Composite(
            position=box(b, n, 2, high=cfg.area_size),
            frequency=box(b, n),
            makespan=box(b, n),
            reward_share=Unbounded(shape=(b, n), device=self.device),
            shape=(b, n),
        )
        self.observation_spec = Composite(
            sensor=sensor,
            uav=uav,
            utility=Unbounded(shape=(b, 1), device=self.device),
            slot=box(b, 1, high=cfg.episode_length, dtype=torch.int64),
            shape=(b,),
        )
        self.action_spec = Composite(
            sensor=Composite(
                action=Bounded(-1.0, 1.0, shape=(b, r, n), device=self.device), shape=(b, r)
            ),
            uav=Composite(
                action=Bounded(-1.0, 1.0, shape=(b, n, cfg.uav_action_dim), device=self.device),
                shape=(b, n),
            ),
            shape=(b,),
        )
        # Not an observation: built mid-slot by whoever picks the actions (see the class).
        self.state_spec = Composite(
            uav=Composite(observation=box(b, n, cfg.uav_obs_dim, high=1.0), shape=(b, n)),
            shape=(b,),
        )
        self.reward_spec = Unbounded(shape=(b, 1), device=self.device)
        flag = Categorical(2, shape=(b, 1), dtype=torch.bool, device=self.device)
        self.done_spec = Composite(
            done=flag.clone(), terminated=flag.clone(), truncated=flag.clone(), shape=(b,)
        )

    # ------------------------------------------------------------------ seeding
    def _set_seed(self, seed: int | None) -> None:
        if seed is None:
            seed = random.SystemRandom().randrange(2**62)
        self._seed, self._episodes = int(seed), 0
        self._generator.manual_seed(self._seed)

    def _start_episode(self) -> None:
        """Reseeds the generator from (seed, episode index) at every full reset.

        Every episode is then a function of the seed and its index alone, so a run
        restored with :meth:`set_rng_state` replays exactly the episodes it would have.
        """
        state = np.random.SeedSequence([self._seed, self._episodes]).generate_state(2)
        self._generator.manual_seed(int(state[0]) << 31 ^ int(state[1]))
        self._episodes += 1

    def get_rng_state(self) -> dict:
        """The seed, the number of full resets so far and the generator's state (for
        checkpoints): restored, the episodes go on as they would have, mid-episode too
        (each slot draws the next data sizes from the generator).

        Examples:
            >>> env = ITDTEnv(ITDTConfig(num_uavs=1, num_sensors=2), batch_size=[2], seed=3)
            >>> _ = env.reset(); state = env.get_rng_state(); first = env.reset()
            >>> env.set_rng_state(state)
            >>> torch.equal(env.reset()["sensor", "position"], first["sensor", "position"])
            True
            >>> sorted(state)
            ['episodes', 'generator', 'seed']
        """
        return {"seed": self._seed, "episodes": self._episodes,
                "generator": self._generator.get_state()}

    def set_rng_state(self, state: dict) -> None:
        """Restores :meth:`get_rng_state`; the next full reset starts that episode, and
        the next draw within an episode is the one it would have been (a state saved
        without ``"generator"``, as checkpoints before it were, restores the episodes
        only)."""
        self._seed, self._episodes = int(state["seed"]), int(state["episodes"])
        if state.get("generator") is not None:
            self._generator.set_state(state["generator"])

    def _uniform(self, bounds: tuple[float, float], *shape: int) -> torch.Tensor:
        low, high = bounds
        u = torch.rand(*self.batch_size, *shape, generator=self._generator, device=self.device)
        # The clamp keeps float32 rounding from stepping past `high` (observations <= 1).
        return u.mul_(high - low).add_(low).clamp_(low, high)

    def _draw_data_size(self) -> torch.Tensor:
        return self._uniform(self.config.data_size_kb, self.config.num_sensors) * (
            self.config.bits_per_kb
        )

    # ------------------------------------------------------------------ reset / step
    @torch.no_grad()
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        cfg, (b,) = self.config, self.batch_size
        r, n, l = cfg.num_sensors, cfg.num_uavs, cfg.area_size
        reset_mask = None if tensordict is None else tensordict.get("_reset", None)
        partial = reset_mask is not None and not bool(reset_mask.all())
        if not partial:
            self._start_episode()
        state = {
            "sensor_position": self._uniform((0.0, l), r, 2),
            "data_size": self._draw_data_size(),
            "s_max": self._uniform(cfg.sensor_max_steps, r),
            "f_max": self._uniform(cfg.sensor_max_fidelity, r),
            "uav_position": self._uniform((0.0, l), n, 2),
            "frequency": self._uniform(cfg.uav_frequency, n),
        }
        # A partial reset returns fresh values for every env: EnvBase.reset keeps the
        # non-reset envs' entries of its input (``_update_during_reset``), and the input
        # that ``_reset`` sees may hold the "_reset" mask alone (``maybe_reset``).
        zeros = torch.zeros(b, r, device=self.device)
        out = self._output(state, slot=torch.zeros(b, 1, dtype=torch.int64, device=self.device))
        for name, group in DIAGNOSTICS.items():
            if group == "sensor":
                out.set((group, name), zeros.long() if name == "uav_index" else zeros.clone())
        for name in ("makespan", "reward_share"):
            out.set(("uav", name), torch.zeros(b, n, device=self.device))
        out.set("utility", torch.zeros(b, 1, device=self.device))
        before = uav_observation_before_offloading(
            state["uav_position"], state["frequency"], cfg
        )
        out.set(("uav", "observation"), before)  # the state entry, until actions are picked
        for key in ("done", "terminated", "truncated"):
            out.set(key, torch.zeros(b, 1, dtype=torch.bool, device=self.device))
        return out

    def _output(self, state: dict, slot: torch.Tensor) -> TensorDictBase:
        cfg, (b,) = self.config, self.batch_size
        out = TensorDict(
            {
                "sensor": TensorDict(batch_size=(b, cfg.num_sensors)),
                "uav": TensorDict(batch_size=(b, cfg.num_uavs)),
                "slot": slot,
            },
            batch_size=self.batch_size,
            device=self.device,
        )
        for name, key in STATE_KEYS.items():
            out.set(key, state[name])
        out.set(("sensor", "observation"), sensor_observation(config=cfg, **state))
        return out

    def rand_action(self, tensordict: TensorDictBase | None = None) -> TensorDictBase:
        """Uniform random actions, and the UAV observation built from their sensor actions.

        A ``TransformedEnv`` that leaves the actions alone calls this method too, so random
        rollouts carry the mid-slot UAV observation through any wrapper.

        Examples:
            >>> from torchrl.envs import StepCounter, TransformedEnv
            >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3), batch_size=[4], seed=0)
            >>> td = TransformedEnv(env, StepCounter()).rand_action(env.reset())
            >>> rebuilt = env.uav_observation(td.exclude(("uav", "observation")))
            >>> torch.equal(td["uav", "observation"], rebuilt["uav", "observation"])
            True
        """
        td = super().rand_action(tensordict)
        return td if tensordict is None else self.uav_observation(td)

    @torch.no_grad()  # the slot is not differentiable: a policy's graph stops here
    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        cfg = self.config
        state = {name: tensordict.get(key) for name, key in STATE_KEYS.items()}
        uav_action = tensordict.get(("uav", "action"))
        uav_index = offloading_decision(tensordict.get(("sensor", "action")))
        squared = own_squared_distance(
            state["uav_position"], state["sensor_position"], uav_index, cfg.altitude
        )
        # Always (re)build the UAV observation of this slot with the shared builder: a
        # caller that set the actions by hand has the one before offloading (step_mdp
        # carried it over), so only a rebuild keeps every transition of a bare env
        # consistent. Under a TransformedEnv this writes into a copy (see the docstring).
        tensordict.set(
            ("uav", "observation"), _uav_observation(uav_index, squared, config=cfg, **state)
        )
        outcome = _evaluate_slot(
            uav_index, squared, uav_action, state["frequency"], state["data_size"],
            state["s_max"], state["f_max"], cfg,
        )
        next_state = dict(state)
        next_state["uav_position"] = move_uavs(uav_action, state["uav_position"], cfg)
        next_state["data_size"] = self._draw_data_size()
        slot = tensordict.get("slot") + 1

        out = self._output(next_state, slot=slot)
        for name, group in DIAGNOSTICS.items():
            out.set(name if group is None else (group, name), getattr(outcome, name))
        truncated = slot >= cfg.episode_length
        out.set("reward", outcome.reward)
        out.set("done", truncated.clone())
        out.set("truncated", truncated)
        out.set("terminated", torch.zeros_like(truncated))
        return out


#: The rewards a critic can regress on, by name: the shared reward, or each UAV's share of
#: it (the terms of ``"reward"`` by UAV, ``[*B, N]``).
REWARD_KEYS = {"shared": "reward", "per_uav": ("uav", "reward_share")}
