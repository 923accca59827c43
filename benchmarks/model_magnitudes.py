"""Typical magnitudes of the ITDT model at the spec defaults (docs/model.md's table).

Runs whole episodes of the default environment (N=5, R=40, T=50) under two policies and
prints the mean, 5% and 95% quantiles of each quantity as a markdown table:

- ``random``: every action uniform in [-1, 1] (``itdt_rl.baselines.RandomPolicy``);
- ``greedy``: each sensor offloads to its nearest UAV, each task gets all or none of its
  S^max by the sign of its marginal utility, each UAV flies to its tasks' centroid
  (``GreedyPolicy``, see docs/references.md).

Per-sensor quantities (rate, D^trans = s / R, D^infer = S / f, D_r) pool every sensor of
every slot; the makespan pools the UAVs that have a task; utility and reward are per slot.

    python benchmarks/model_magnitudes.py                 # 256 envs x 50 slots per policy
    python benchmarks/model_magnitudes.py --envs 8 --slots 3
"""
from __future__ import annotations

import argparse

import torch

from itdt_rl.baselines.policies import make_baseline
from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.utils.markdown import markdown_header, markdown_row

POLICIES = ("random", "greedy")


def collect(name: str, cfg: ITDTConfig, envs: int, slots: int, seed: int) -> dict:
    env = ITDTEnv(cfg, batch_size=[envs], seed=seed)
    policy = make_baseline(name, cfg, seed=seed)
    td = env.reset()
    pooled = {k: [] for k in ("rate", "trans", "infer", "delay", "makespan", "utility", "reward")}
    for _ in range(slots):
        policy(td)
        data, td = env.step_and_maybe_reset(td)
        nxt = data["next"]
        index = nxt["sensor", "uav_index"]
        rate = nxt["sensor", "rate"]
        pooled["rate"].append(rate.flatten() / 1e3)
        pooled["trans"].append((data["sensor", "data_size"] / rate).flatten())
        freq = data["uav", "frequency"].gather(-1, index)
        pooled["infer"].append((nxt["sensor", "steps"] / freq).flatten())
        pooled["delay"].append(nxt["sensor", "delay"].flatten())
        busy = torch.zeros_like(data["uav", "frequency"], dtype=torch.bool)
        busy.scatter_(-1, index, True)
        pooled["makespan"].append(nxt["uav", "makespan"][busy])
        pooled["utility"].append(nxt["utility"].flatten())
        pooled["reward"].append(nxt["reward"].flatten())
    return {k: torch.cat(v).double() for k, v in pooled.items()}


ROWS = [
    ("rate", "rate R_n(r),r (kbit/s)"),
    ("trans", "transmission delay D^trans_r (s)"),
    ("infer", "inference delay D^infer_r (s)"),
    ("makespan", "makespan D_n of a UAV with tasks (s)"),
    ("delay", "delay charged to a task D_r (s)"),
    ("utility", "utility U_t per slot"),
    ("reward", "reward r_t per slot"),
]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--envs", type=int, default=256)
    parser.add_argument("--slots", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    cfg = ITDTConfig()
    stats = {name: collect(name, cfg, args.envs, args.slots, args.seed) for name in POLICIES}
    print(f"defaults (N={cfg.num_uavs}, R={cfg.num_sensors}), {args.envs} envs x {args.slots} "
          f"slots, seed {args.seed}\n")
    print(markdown_header(["quantity", "policy", "mean", "5%", "95%"],
                          align=["left", "left", "right", "right", "right"]))
    for key, label in ROWS:
        for name, values in stats.items():
            v = values[key]
            q05, q95 = torch.quantile(v, torch.tensor([0.05, 0.95], dtype=v.dtype)).tolist()
            print(markdown_row([label, name, f"{v.mean():.4g}", f"{q05:.4g}", f"{q95:.4g}"]))


if __name__ == "__main__":
    main()
