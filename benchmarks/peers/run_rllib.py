"""RLlib's multi-agent PPO on the ITDT task: one policy per group (sensor, uav).

Runs in the venv of ``benchmarks/peers/setup_peer.sh rllib`` (Ray's pins differ from
ours: gymnasium 1.2). The environment is :class:`StagedITDT`, an RLlib
``MultiAgentEnv`` over :class:`~itdt_rl.envs.pettingzoo.ITDTParallelEnv` that asks only
the acting group at each of the slot's two steps (RLlib lets agents act at different
times), so no ignored action reaches PPO's loss and each agent's discount is per slot.
The shared team reward goes to every agent at the slot's end, scaled by
``--reward-scale`` (our trainer's ``reward_scale``, 0.01). Frames are slots (two env
steps each); updates are PPO's minibatch gradient steps.

Sampling runs in ``--env-runners`` worker processes (0: in this process). On a Ray
cluster, start it with ``--address auto`` (``ray.init(address=...)``) on the head node
and raise ``--env-runners`` to the cluster's cores: that is the only change.

    benchmarks/peers/setup_peer.sh rllib
    .venv-rllib/bin/python benchmarks/peers/run_rllib.py --minutes 27 --seed 0 --out outputs/peers/rllib/0
    .venv-rllib/bin/python benchmarks/peers/run_rllib.py --minutes 3 --env-runners 2 --out /tmp/rllib
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import ray
import torch
from common import PeerRun, parse_args  # benchmarks/peers/ is the script's folder
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.env.multi_agent_env import MultiAgentEnv
from ray.tune.registry import register_env

from itdt_rl.envs import ITDTConfig
from itdt_rl.envs.pettingzoo import SENSOR, UAV, ITDTParallelEnv


class StagedITDT(MultiAgentEnv):
    """The parallel form, asking only the acting group: the sensors, then the UAVs."""

    def __init__(self, config: dict | None = None) -> None:
        super().__init__()
        config = dict(config or {})
        self.reward_scale = float(config.pop("reward_scale", 1.0))
        self.env = ITDTParallelEnv(ITDTConfig(**config))
        self.possible_agents = list(self.env.possible_agents)
        self.agents = list(self.possible_agents)
        self.observation_spaces = {a: self.env.observation_space(a) for a in self.agents}
        self.action_spaces = {a: self.env.action_space(a) for a in self.agents}
        self.groups = {g: [a for a in self.agents if a.startswith(g + "_")] for g in (SENSOR, UAV)}

    def reset(self, *, seed=None, options=None):
        obs, _ = self.env.reset(seed=seed, options=options)
        return {a: obs[a] for a in self.groups[SENSOR]}, {}

    def step(self, action_dict):
        stage = self.env.stage
        obs, rewards, _, truncations, _ = self.env.step(action_dict)
        if stage == 0:  # the sensors chose: the UAVs observe their tasks and act next
            return ({a: obs[a] for a in self.groups[UAV]}, {}, {"__all__": False},
                    {"__all__": False}, {})
        over = any(truncations.values())
        acting = self.possible_agents if over else self.groups[SENSOR]
        scaled = {a: r * self.reward_scale for a, r in rewards.items()}
        return ({a: obs[a] for a in acting}, scaled, {"__all__": False}, {"__all__": over},
                {})


class ModuleActor:
    """The deterministic actions of RLlib modules (one per group) for the scoring loop."""

    def __init__(self, modules: dict) -> None:
        self.modules = modules

    @torch.no_grad()
    def __call__(self, env: ITDTParallelEnv, observations: dict) -> dict:
        group = SENSOR if env.stage == 0 else UAV
        agents = [a for a in env.agents if a.startswith(group + "_")]
        module = self.modules[group]
        batch = torch.as_tensor(np.stack([observations[a] for a in agents]))
        out = module.forward_inference({"obs": batch})
        dist = module.get_inference_action_dist_cls().from_logits(out["action_dist_inputs"])
        actions = dist.to_deterministic().sample().clamp(-1.0, 1.0).numpy()
        return dict(zip(agents, actions))


def _extra(parser) -> None:
    parser.add_argument("--env-runners", type=int, default=0,
                        help="sampling worker processes (0: sample in this process)")
    parser.add_argument("--address", default=None,
                        help="a Ray cluster's address ('auto' on its head node); default local")
    parser.add_argument("--train-batch", type=int, default=2000, help="env steps per iteration")
    parser.add_argument("--minibatch", type=int, default=500)
    parser.add_argument("--epochs", type=int, default=5)
    parser.add_argument("--lr", type=float, default=3e-4)
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--reward-scale", type=float, default=0.01)
    parser.add_argument("--hidden", type=int, nargs="+", default=[256, 256])


def main(argv=None) -> None:
    args = parse_args(__doc__.split("\n")[0], argv, extra=_extra)
    torch.set_num_threads(args.threads)
    env_config = {"num_uavs": args.num_uavs, "num_sensors": args.num_sensors,
                  "reward_scale": args.reward_scale}
    settings = {"algorithm": "PPO (new API stack), one RLModule per group",
                "env_runners": args.env_runners, "train_batch_size_per_learner": args.train_batch,
                "minibatch_size": args.minibatch, "num_epochs": args.epochs, "lr": args.lr,
                "gamma": args.gamma, "reward_scale": args.reward_scale,
                "fcnet_hiddens": args.hidden, "vf_clip_param": 1e4}
    run = PeerRun(args, "rllib-ppo", ray.__version__, settings)
    ray.init(address=args.address, num_cpus=None if args.address else max(2, args.env_runners + 1),
             include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"OMP_NUM_THREADS": str(args.threads),
                                       "PYTHONPATH": str(Path.cwd())}})
    register_env("itdt", lambda cfg: StagedITDT(cfg))
    config = (
        PPOConfig()
        .environment("itdt", env_config=env_config)
        .framework("torch")
        .env_runners(num_env_runners=args.env_runners, num_envs_per_env_runner=1,
                     num_cpus_per_env_runner=1)
        .multi_agent(policies={SENSOR, UAV},
                     policy_mapping_fn=lambda agent_id, *a, **kw: agent_id.rsplit("_", 1)[0])
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={
            SENSOR: RLModuleSpec(), UAV: RLModuleSpec()}),
            model_config=DefaultModelConfig(fcnet_hiddens=args.hidden))
        .training(train_batch_size_per_learner=args.train_batch, minibatch_size=args.minibatch,
                  num_epochs=args.epochs, lr=args.lr, gamma=args.gamma, vf_clip_param=1e4)
        .debugging(seed=args.seed)
    )
    algo = config.build_algo()
    modules = lambda: {g: algo.get_module(g) for g in (SENSOR, UAV)}
    steps_per_epoch = math.ceil(args.train_batch / args.minibatch)
    frames = updates = iterations = 0
    run.validate_if_due(ModuleActor(modules()), 0, 0, snapshot=lambda: copy.deepcopy(modules()))
    while not run.out_of_time():
        result = algo.train()
        iterations += 1
        env_steps = result["env_runners"]["num_env_steps_sampled_lifetime"]
        frames, updates = int(env_steps) // 2, iterations * args.epochs * steps_per_epoch
        run.validate_if_due(ModuleActor(modules()), frames, updates,
                            snapshot=lambda: copy.deepcopy(modules()))
    policy_dir = run.out / "policy"
    algo.save_to_path(str(policy_dir.resolve()))
    best = ModuleActor(run.best[1]) if run.best else None
    run.finish(ModuleActor(modules()), frames, updates, best_actor=best,
               extra={"iterations": iterations, "policy": str(policy_dir)})
    print(f"policy (an RLlib checkpoint) in {policy_dir}")
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
