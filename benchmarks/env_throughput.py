"""Environment throughput: the batched ITDTEnv against a per-env, per-agent Python loop.

Measures env-steps/s (B x batched steps / s) of ``env.step_and_maybe_reset`` (the step
plus the reset at each episode end, as a collector runs it) with random actions: a pool
of 8 action batches is generated before timing and cycled, so action generation is not
timed, and the env builds the UAV observation itself (no policy supplies it). In the
same run it times :func:`loop_slot`, a straightforward implementation of the same slot
with Python loops over environments and agents (NumPy arrays for storage, ``math`` for
the arithmetic), computing the same quantities including both observations, and prints
the ratio. ``tests/envs/test_loop_reference.py`` checks that the loop agrees with the
env on one slot, so the comparison is like for like.

    python benchmarks/env_throughput.py                       # B in 1 64 1024 8192
    python benchmarks/env_throughput.py --batch-sizes 8192 --seconds 5
"""
from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
import torch

from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.utils.markdown import markdown_header, markdown_row
from itdt_rl.utils.performance import keep_freed_memory


def loop_slot(state: dict, sensor_action, uav_action, next_data, cfg: ITDTConfig) -> dict:
    """One slot of every env, env by env and agent by agent (the naive implementation).

    ``state`` holds NumPy arrays shaped like the env's public keys (``sensor_position``
    [B, R, 2], ``data_size``, ``s_max``, ``f_max`` [B, R], ``uav_position`` [B, N, 2],
    ``frequency`` [B, N]); ``next_data`` is s_{r,t+1} [B, R]. Returns the diagnostics,
    the next UAV positions, this slot's UAV observation and the next sensor observation.
    """
    b_size, r_size = state["data_size"].shape
    n_size = state["frequency"].shape[1]
    l, h, dist = cfg.area_size, cfg.altitude, cfg.distance_features
    d_max = math.sqrt(2 * l * l + h * h)
    s_hi, f_hi, u_hi = cfg.sensor_max_steps[1], cfg.sensor_max_fidelity[1] or 1.0, cfg.uav_frequency[1]
    data_hi = cfg.data_size_kb[1] * cfg.bits_per_kb or 1.0
    snr_1m = cfg.transmit_power * 10 ** (cfg.channel_gain_db / 10) / 10 ** ((cfg.noise_power_dbm - 30) / 10)
    v_min, v_max = cfg.uav_speed
    per_u, per_s = (7 if dist else 6), (4 if dist else 3)
    out = {k: np.zeros((b_size, r_size)) for k in ("steps", "fidelity", "rate", "delay", "penalty")}
    out["uav_index"] = np.zeros((b_size, r_size), dtype=np.int64)
    out["makespan"] = np.zeros((b_size, n_size))
    out["utility"], out["reward"] = np.zeros((b_size, 1)), np.zeros((b_size, 1))
    out["next_uav_position"] = np.zeros((b_size, n_size, 2))
    out["uav_observation"] = np.zeros((b_size, n_size, 3 + per_u * r_size))
    out["next_sensor_observation"] = np.zeros((b_size, r_size, 5 + per_s * n_size))
    for b in range(b_size):
        qs, qu, f = state["sensor_position"][b], state["uav_position"][b], state["frequency"][b]
        s_max, f_max, data = state["s_max"][b], state["f_max"][b], state["data_size"][b]
        tasks = [[] for _ in range(n_size)]
        for r in range(r_size):  # 1. offloading: the first best score
            best = 0
            for n in range(1, n_size):
                if sensor_action[b, r, n] > sensor_action[b, r, best]:
                    best = n
            out["uav_index"][b, r] = best
            tasks[best].append(r)
        steps = [0.0] * r_size
        for n in range(n_size):  # 2-3. weights and steps, UAV by UAV
            weight = {r: (min(max(uav_action[b, n, 2 + r], -1.0), 1.0) + 1) / 2 for r in tasks[n]}
            if cfg.allocation == "clipped":
                want = {r: cfg.sensor_min_steps + w * (s_max[r] - cfg.sensor_min_steps)
                        for r, w in weight.items()}
                total = sum(want.values())
                scale = cfg.uav_step_budget / total if total > cfg.uav_step_budget else 1.0
                for r in tasks[n]:
                    steps[r] = want[r] * scale
            else:
                total = sum(weight.values())
                for r in tasks[n]:
                    share = weight[r] / total if total > 0 else 1.0 / len(tasks[n])
                    steps[r] = share * cfg.uav_step_budget
        task_delay = [0.0] * r_size
        utility = penalty_sum = 0.0
        for n in range(n_size):  # 4-6. fidelity, channel, delays
            for r in tasks[n]:
                frac = (steps[r] - cfg.sensor_min_steps) / (s_max[r] - cfg.sensor_min_steps)
                out["fidelity"][b, r] = f_max[r] * min(max(frac, 0.0), 1.0)
                d2 = (qu[n, 0] - qs[r, 0]) ** 2 + (qu[n, 1] - qs[r, 1]) ** 2 + h * h
                out["rate"][b, r] = cfg.bandwidth * math.log2(1 + snr_1m / d2)
                task_delay[r] = data[r] / out["rate"][b, r] + steps[r] / f[n]
                out["makespan"][b, n] += task_delay[r]
        for n in range(n_size):  # 7. utility and penalties
            for r in tasks[n]:
                delay = out["makespan"][b, n] if cfg.delay == "makespan" else task_delay[r]
                penalty = max(delay - cfg.deadline, 0) + max(cfg.sensor_min_fidelity - out["fidelity"][b, r], 0)
                out["steps"][b, r], out["delay"][b, r], out["penalty"][b, r] = steps[r], delay, penalty
                utility += cfg.phi_fidelity * out["fidelity"][b, r] - cfg.phi_delay * delay
                penalty_sum += penalty
        out["utility"][b, 0], out["reward"][b, 0] = utility, utility - penalty_sum
        for n in range(n_size):  # the UAV observation of this slot
            row = out["uav_observation"][b, n]
            row[0:3] = qu[n, 0] / l, qu[n, 1] / l, f[n] / u_hi
            for r in tasks[n]:
                feats = [1.0, s_max[r] / s_hi, f_max[r] / f_hi, qs[r, 0] / l, qs[r, 1] / l, data[r] / data_hi]
                if dist:
                    d = math.sqrt((qu[n, 0] - qs[r, 0]) ** 2 + (qu[n, 1] - qs[r, 1]) ** 2 + h * h)
                    feats.append(min(d / d_max, 1.0))
                row[3 + per_u * r: 3 + per_u * (r + 1)] = feats
        for n in range(n_size):  # 8. mobility
            a0, a1 = (min(max(uav_action[b, n, i], -1.0), 1.0) for i in (0, 1))
            theta, v = math.pi * a0, v_min + (a1 + 1) / 2 * (v_max - v_min)
            out["next_uav_position"][b, n, 0] = min(max(qu[n, 0] + v * cfg.slot_length * math.cos(theta), 0.0), l)
            out["next_uav_position"][b, n, 1] = min(max(qu[n, 1] + v * cfg.slot_length * math.sin(theta), 0.0), l)
        for r in range(r_size):  # the next slot's sensor observation
            row = out["next_sensor_observation"][b, r]
            row[0:5] = s_max[r] / s_hi, f_max[r] / f_hi, qs[r, 0] / l, qs[r, 1] / l, next_data[b, r] / data_hi
            for n in range(n_size):
                x, y = out["next_uav_position"][b, n]
                feats = [x / l, y / l, f[n] / u_hi]
                if dist:
                    feats.append(min(math.sqrt((x - qs[r, 0]) ** 2 + (y - qs[r, 1]) ** 2 + h * h) / d_max, 1.0))
                row[5 + per_s * n: 5 + per_s * (n + 1)] = feats
    return out


def env_rate(cfg: ITDTConfig, batch: int, seconds: float, pool: int = 8) -> float:
    """env-steps/s of ``step_and_maybe_reset`` with a cycled pool of random actions."""
    env = ITDTEnv(cfg, batch_size=[batch], seed=0)
    gen = torch.Generator().manual_seed(0)
    actions = [(torch.rand(batch, cfg.num_sensors, cfg.num_uavs, generator=gen) * 2 - 1,
                torch.rand(batch, cfg.num_uavs, cfg.uav_action_dim, generator=gen) * 2 - 1)
               for _ in range(pool)]
    td = env.reset()

    def run(k: int, td):
        for i in range(k):
            td.set(("sensor", "action"), actions[i % pool][0])
            td.set(("uav", "action"), actions[i % pool][1])
            _, td = env.step_and_maybe_reset(td)
        return td

    td = run(3, td)  # warm-up (first-touch of the buffers)
    k, elapsed = 1, 0.0
    while elapsed < seconds / 4:  # calibrate a repetition count
        start = time.perf_counter()
        td = run(k, td)
        elapsed = time.perf_counter() - start
        k *= 2 if elapsed < seconds / 4 else 1
    best = math.inf
    for _ in range(4):  # best of 4: the least disturbed by other processes
        start = time.perf_counter()
        td = run(k, td)
        best = min(best, (time.perf_counter() - start) / k)
    return batch / best


def loop_rate(cfg: ITDTConfig, batch: int, seconds: float) -> float:
    """env-steps/s of :func:`loop_slot` (its cost is linear in B, so a few envs suffice)."""
    env = ITDTEnv(cfg, batch_size=[batch], seed=0)
    td = env.reset()
    state = {k: td.get(v).numpy().astype(np.float64) for k, v in {
        "sensor_position": ("sensor", "position"), "data_size": ("sensor", "data_size"),
        "s_max": ("sensor", "s_max"), "f_max": ("sensor", "f_max"),
        "uav_position": ("uav", "position"), "frequency": ("uav", "frequency")}.items()}
    rng = np.random.default_rng(0)
    sa = rng.uniform(-1, 1, (batch, cfg.num_sensors, cfg.num_uavs))
    ua = rng.uniform(-1, 1, (batch, cfg.num_uavs, cfg.uav_action_dim))
    done, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        next_data = rng.uniform(*cfg.data_size_kb, (batch, cfg.num_sensors)) * cfg.bits_per_kb
        out = loop_slot(state, sa, ua, next_data, cfg)
        state["uav_position"], state["data_size"] = out["next_uav_position"], next_data
        done += batch
    return done / (time.perf_counter() - start)


def pettingzoo_rate(cfg: ITDTConfig, api: str, seconds: float, pool: int = 8) -> float:
    """Slots/s of one PettingZoo env (``api``: "parallel" or "aec") through its dict API."""
    from itdt_rl.envs.pettingzoo import ITDTAECEnv, ITDTParallelEnv

    env = ITDTParallelEnv(cfg) if api == "parallel" else ITDTAECEnv(cfg)
    for i, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(i)
    actions = [{a: env.action_space(a).sample() for a in env.possible_agents}
               for _ in range(pool)]
    turns_per_slot = 2 if api == "parallel" else len(env.possible_agents)
    env.reset(seed=0)
    slots, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        chosen = actions[slots % pool]
        for _ in range(turns_per_slot):
            if api == "parallel":
                env.step(chosen)
            else:
                env.step(chosen[env.agent_selection])
        slots += 1
        if slots % cfg.episode_length == 0:
            env.reset()
    return slots / (time.perf_counter() - start)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[1, 64, 1024, 8192])
    parser.add_argument("--num-uavs", type=int, default=5)
    parser.add_argument("--num-sensors", type=int, default=40)
    parser.add_argument("--seconds", type=float, default=3.0, help="per measurement")
    parser.add_argument("--loop-envs", type=int, default=16, help="envs in the loop baseline")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: all)")
    parser.add_argument("--no-malloc-tuning", action="store_true",
                        help="leave glibc's allocator at its defaults")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    tuned = False if args.no_malloc_tuning else keep_freed_memory()
    cfg = ITDTConfig(num_uavs=args.num_uavs, num_sensors=args.num_sensors)
    loop = loop_rate(cfg, args.loop_envs, args.seconds)
    print(f"N={cfg.num_uavs}, R={cfg.num_sensors}, torch threads {torch.get_num_threads()}, "
          f"{os.cpu_count()} CPUs, allocator tuned: {tuned}, load average "
          f"{os.getloadavg()[0]:.2f}\n")
    print(markdown_header(["B", "env-steps/s (ITDTEnv)", "env-steps/s (Python loop)", "speed-up"],
                          align="right"))
    for batch in args.batch_sizes:
        rate = env_rate(cfg, batch, args.seconds)
        print(markdown_row([batch, f"{rate:,.0f}", f"{loop:,.0f}", f"{rate / loop:,.0f}x"]),
              flush=True)
    try:
        import pettingzoo  # noqa: F401
    except ImportError:
        print("\n(pettingzoo not installed: no PettingZoo rows; pip install -e '.[pettingzoo]')")
        return
    print("\n" + markdown_header(["one env, dict API", "slots/s", "agent actions/s"],
                                 align="right"))
    agents = cfg.num_sensors + cfg.num_uavs
    for api in ("parallel", "aec"):
        rate = pettingzoo_rate(cfg, api, args.seconds)
        print(markdown_row([api, f"{rate:,.0f}", f"{rate * agents:,.0f}"]), flush=True)


if __name__ == "__main__":
    main()
