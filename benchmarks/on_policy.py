"""On-policy learners (MAPPO, IPPO, HAPPO) run from their parts for a wall-clock budget.

Builds the library's default joint policy for N UAVs and R sensors, its probabilistic
form, a value (MAPPO and HAPPO: the centralized pooled value; IPPO: per-agent values on
local observations), the PPO objective and an on-policy updater, then calls
:class:`~itdt_rl.training.on_policy.OnPolicyIteration` until the budget is spent. It scores
the deterministic policy (the mode) on the validation and the scoring episodes before and
after (settings are compared on the former), and prints
the frames, frames per second and the last iteration's diagnostics. One thread.

    python benchmarks/on_policy.py --algo mappo --minutes 4          # N=5, R=40
    python benchmarks/on_policy.py --algo happo --num-envs 128 --steps 50
"""
from __future__ import annotations

import argparse
import time

import torch

from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.metrics import SCORING_SEED, VALIDATION_SEED, evaluate_policy
from itdt_rl.modules.builders import build_joint_policy
from itdt_rl.modules.probabilistic import make_probabilistic_policy
from itdt_rl.modules.values import make_local_value, make_pooled_value
from itdt_rl.objectives.ppo import MultiGroupPPOLoss
from itdt_rl.training.on_policy import OnPolicyIteration
from itdt_rl.updaters.on_policy import SequentialPPOUpdater, SimultaneousPPOUpdater

UPDATERS = {"mappo": SimultaneousPPOUpdater, "ippo": SimultaneousPPOUpdater,
            "happo": SequentialPPOUpdater}


def build(args) -> tuple[ITDTEnv, OnPolicyIteration]:
    config = ITDTConfig(num_uavs=args.num_uavs, num_sensors=args.num_sensors)
    env = ITDTEnv(config, batch_size=[args.num_envs], seed=args.seed)
    policy = make_probabilistic_policy(build_joint_policy(config), log_std_init=args.log_std_init)
    if args.algo == "ippo":
        value = {g: make_local_value(config, g) for g in ("sensor", "uav")}
    else:
        value = make_pooled_value(config)
    loss = MultiGroupPPOLoss(policy, value, gamma=args.gamma, lmbda=args.lmbda,
                             sensor_entropy_coeff=args.sensor_entropy,
                             uav_entropy_coeff=args.uav_entropy)
    updater = UPDATERS[args.algo](loss, actor_lr=args.lr, sensor_actor_lr=args.sensor_lr,
                                  critic_lr=args.critic_lr or args.lr, epochs=args.epochs,
                                  minibatches=args.minibatches, shuffle=args.algo == "happo")
    return env, OnPolicyIteration(env, policy, loss, updater, steps=args.steps)


def score(iteration: OnPolicyIteration, config: ITDTConfig, episodes: int) -> dict[str, float]:
    """The mode's utility per slot on the validation episodes (what settings are compared
    on) and on the scoring episodes (what is reported)."""
    return {name: evaluate_policy(iteration.policy.mode, config, episodes=episodes,
                                  seed=seed)[0]["utility"]
            for name, seed in (("validation", VALIDATION_SEED), ("scoring", SCORING_SEED))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--algo", choices=sorted(UPDATERS), default="mappo")
    parser.add_argument("--num-uavs", type=int, default=5)
    parser.add_argument("--num-sensors", type=int, default=40)
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=50, help="T, slots per env per iteration")
    parser.add_argument("--epochs", type=int, default=5)
    parser.add_argument("--minibatches", type=int, default=2)
    parser.add_argument("--lr", type=float, default=5e-4)
    parser.add_argument("--critic-lr", type=float, default=None,
                        help="the values' rate (default: --lr)")
    parser.add_argument("--sensor-lr", type=float, default=None,
                        help="the sensors' own rate (default: --lr)")
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--lmbda", type=float, default=0.95)
    parser.add_argument("--sensor-entropy", type=float, default=0.01)
    parser.add_argument("--uav-entropy", type=float, default=0.0)
    parser.add_argument("--log-std-init", type=float, default=-1.0)
    parser.add_argument("--minutes", type=float, default=4.0)
    parser.add_argument("--episodes", type=int, default=16, help="scoring episodes")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    env, iteration = build(args)
    before = score(iteration, env.config, args.episodes)
    start, metrics, iterations = time.perf_counter(), {}, 0
    while time.perf_counter() - start < args.minutes * 60:
        metrics = iteration()
        iterations += 1
        print(f"iteration {iterations}: frames {metrics['frames']} collected utility "
              f"{metrics['utility']:+.1f} entropy {metrics['entropy_sensor']:.3f}/"
              f"{metrics['entropy_uav']:.1f} kl {metrics['kl_approx_sensor']:.4f}/"
              f"{metrics['kl_approx_uav']:.4f} clip {metrics['clip_fraction_sensor']:.3f}/"
              f"{metrics['clip_fraction_uav']:.3f} explained variance "
              f"{metrics['explained_variance']:.3f} sigma {metrics['sigma']:.3f}", flush=True)
    elapsed = time.perf_counter() - start
    after = score(iteration, env.config, args.episodes)
    print(f"{args.algo} N={args.num_uavs} R={args.num_sensors} B={args.num_envs} T={args.steps} "
          f"epochs={args.epochs} minibatches={args.minibatches} seed={args.seed}")
    for name in ("validation", "scoring"):
        print(f"utility per slot (mode, {args.episodes} {name} episodes): before "
              f"{before[name]:+.1f}, after {after[name]:+.1f}")
    print(f"frames {iteration.frames} in {elapsed:.0f} s: {iteration.frames / elapsed:.0f} "
          f"frames/s over {iterations} iterations")


if __name__ == "__main__":
    main()
