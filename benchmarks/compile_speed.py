"""What ``torch.compile`` buys on this CPU, per network of the defaults.

Each network (N=5, R=40, batch 256, one thread): its forward without gradient, and its
forward with backward, eager against a fully compiled copy. This is why
:func:`itdt_rl.utils.compiled.compile_inference` (``train.compile``) compiles only the
forwards that need no gradient; what that buys a whole update is measured by
``benchmarks/update_cost.py train.compile=true``.

    python benchmarks/compile_speed.py
"""
from __future__ import annotations

import argparse
import tempfile
import time

import torch
from train_throughput import run_config  # noqa: E402  (benchmarks/ is the script's folder)

from itdt_rl.training.trainer import Trainer  # noqa: E402
from itdt_rl.utils.compiled import CACHE_SIZE_LIMIT  # noqa: E402
from itdt_rl.utils.markdown import markdown_header, markdown_row
from itdt_rl.utils.performance import keep_freed_memory


def _ms(fn, repeats: int) -> float:
    for _ in range(3):
        fn()
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats * 1e3


def network_table(repeats: int) -> list[tuple[str, float, float, float, float]]:
    """(network, eager no-grad, compiled no-grad, eager fwd+bwd, compiled fwd+bwd) in ms."""
    trainer = Trainer(run_config("su_hatd3", 64, 1, 1), tempfile.mkdtemp())
    batch = trainer.env.rand_step(trainer.env.reset())
    while batch.batch_size[0] < 256:
        batch = torch.cat([batch, batch])
    batch = batch[:256]
    algo = trainer.algo
    sensor_obs = batch["sensor", "observation"]
    uav_obs = algo.policy.uav_observation(batch.clone())["uav", "observation"]
    critic = algo.loss.qvalue_network.module
    scores = torch.nn.functional.one_hot(batch["sensor", "action"].argmax(-1), 5).float() * 2 - 1
    inputs = {"sensor actor": (algo.networks()[0], (sensor_obs,)),
              "UAV actor": (algo.networks()[1], (uav_obs,)),
              "critic (chosen pairs)": (critic, (sensor_obs, scores, batch["uav", "action"]))}
    torch._dynamo.config.cache_size_limit = CACHE_SIZE_LIMIT
    rows = []
    for name, (net, args) in inputs.items():
        compiled = torch.compile(net)

        def no_grad(f):
            def run():
                with torch.no_grad():
                    f(*args)
            return run

        def with_backward(f):
            def run():
                out = f(*args)
                (out[0] if isinstance(out, tuple) else out).sum().backward()
            return run

        rows.append((name, _ms(no_grad(net), repeats), _ms(no_grad(compiled), repeats),
                     _ms(with_backward(net), repeats), _ms(with_backward(compiled), repeats)))
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args(argv)
    keep_freed_memory()
    torch.set_num_threads(1)
    print(markdown_header(["network (batch 256, 1 thread; ms)", "eager, no grad",
                           "compiled, no grad", "eager, fwd + bwd", "compiled, fwd + bwd"]))
    for name, *values in network_table(args.repeats):
        print(markdown_row([name, *(f"{v:.1f}" for v in values)]), flush=True)


if __name__ == "__main__":
    main()
