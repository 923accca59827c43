"""Solve time of the exact per-slot program (:func:`~itdt_rl.baselines.slot_solver.solve_slot`).

Draws slots like the spec's default config (f_n ~ U[100, 400] steps/s, S_max ~ U[400, 600],
F_max ~ U[50, 150], s_r ~ U[0, 24] KB with 1 KB = 8192 bits, sensor and UAV positions
uniform in the 1000 m square, UAVs at H = 50 m, every other constant at its default) and
prints a markdown table of the wall time per slot (build + heuristic + HiGHS) for each
configuration, with the share of slots proven optimal. Timings depend on the machine and
on its load: HiGHS runs single-threaded here.

    python benchmarks/solve_time.py                        # 20 slots per configuration
    python benchmarks/solve_time.py --slots 5 --sizes 5x40 --delays makespan
    python benchmarks/solve_time.py --methods counts milp  # the count search against one MILP
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from itdt_rl.baselines.slot_program import SlotInstance, rate_at_distance
from itdt_rl.baselines.slot_solver import solve_slot
from itdt_rl.utils.markdown import markdown_header, markdown_row


def draw_slot(rng: np.random.Generator, num_uavs: int, num_sensors: int, **options) -> SlotInstance:
    """One slot of the default config, with positions drawn uniformly in the area."""
    sensors = rng.uniform(0.0, 1000.0, (num_sensors, 2))
    uavs = rng.uniform(0.0, 1000.0, (num_uavs, 2))
    ground = np.linalg.norm(uavs[:, None] - sensors[None], axis=-1)
    return SlotInstance(rate=rate_at_distance(np.hypot(ground, 50.0)),
                        data_bits=rng.uniform(0.0, 24.0, num_sensors) * 8192,
                        frequency=rng.uniform(100.0, 400.0, num_uavs),
                        s_max=rng.uniform(400.0, 600.0, num_sensors),
                        f_max=rng.uniform(50.0, 150.0, num_sensors), **options)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--slots", type=int, default=20, help="random slots per configuration")
    parser.add_argument("--sizes", nargs="+", default=["5x40", "10x80"], help="NxR")
    parser.add_argument("--delays", nargs="+", default=["makespan", "per_task"])
    parser.add_argument("--allocation", default="clipped", choices=["clipped", "normalized"])
    parser.add_argument("--time-limit", type=float, default=None, help="per slot (s)")
    parser.add_argument("--methods", nargs="+", default=["counts"], choices=["counts", "milp"],
                        help="makespan solvers (per_task always uses the MILP)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(markdown_header(["N", "R", "delay", "allocation", "method", "slots", "mean ms",
                           "median ms", "max ms", "optimal"]))
    for size in args.sizes:
        num_uavs, num_sensors = (int(v) for v in size.lower().split("x"))
        for delay in args.delays:
            for method in args.methods if delay == "makespan" else ["milp"]:
                rng = np.random.default_rng([args.seed, num_uavs, num_sensors])
                times, optimal = [], 0
                for _ in range(args.slots):
                    inst = draw_slot(rng, num_uavs, num_sensors, delay=delay,
                                     allocation=args.allocation)
                    start = time.perf_counter()
                    sol = solve_slot(inst, time_limit=args.time_limit, method=method)
                    times.append(1e3 * (time.perf_counter() - start))
                    optimal += sol.status == "optimal"
                print(markdown_row([num_uavs, num_sensors, delay, args.allocation, method,
                                    args.slots, f"{np.mean(times):.0f}", f"{np.median(times):.0f}",
                                    f"{np.max(times):.0f}", f"{optimal}/{args.slots}"]), flush=True)


if __name__ == "__main__":
    main()
