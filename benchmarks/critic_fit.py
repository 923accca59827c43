"""How well does a critic architecture represent a slot's reward? A held-out fit.

With ``gamma = 0`` a critic's target is the slot's reward itself, so Q(o, a) should equal
the Monte-Carlo return of one slot. This script collects transitions from the greedy
reference with exploration noise (offloading scores and UAV actions perturbed, so that
loads and steps vary), trains each critic on them with the library's own value loss
(``gamma = 0``, batch 256), and reports on held-out transitions the R^2 of the predicted
value against the realized (scaled) reward, and the R^2 of each sensor's predicted
marginal value of its UAV against the true effect of moving it (one random sensor per
transition, moved to a random other UAV and the slot re-evaluated exactly).

It also asks whether a UAV actor can represent the greedy reference's bang-bang steps
(w = 1 where phi1 F^max / S^max exceeds phi2 k_n / f_n, else 0: the step depends on the
task and on how many tasks share its UAV): each UAV actor is fitted by regression to the
greedy steps of the same transitions, and scored by the share of held-out tasks whose
step it gets on the right side of 1/2.

Usage::

    python benchmarks/critic_fit.py                       # flat vs pooled, 1500 updates
    python benchmarks/critic_fit.py --updates 3000 --critics pooled --actors
"""
from __future__ import annotations

import argparse
import time

import torch

from itdt_rl.assembly import AlgoConfig, build_algorithm
from itdt_rl.baselines import make_baseline
from itdt_rl.baselines import greedy_weights
from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.envs.physics import evaluate_slot
from itdt_rl.modules import ModelConfig
from itdt_rl.replay.buffer import RebuildObservations
from itdt_rl.utils.markdown import markdown_header, markdown_row
from itdt_rl.utils.performance import keep_freed_memory

MODELS = {
    "mlp": {"sensor_actor": "mlp", "uav_actor": "mlp", "critic": "mlp",
            "critic_cells": [256, 256], "offloading_head": "tanh"},
    "pooled": {},  # the defaults
}


def collect(config: ITDTConfig, envs: int, seed: int, noise: float) -> torch.Tensor:
    """Whole episodes of the greedy reference with Gaussian noise on every action."""
    env = ITDTEnv(config, batch_size=[envs], seed=seed)
    greedy = make_baseline("greedy", config, seed)

    def policy(td):
        td = greedy(td)
        for key in (("sensor", "action"), ("uav", "action")):
            td[key] = (td[key] + noise * torch.randn_like(td[key])).clamp(-1, 1)
        return td

    with torch.no_grad():
        return env.rollout(config.episode_length, policy, break_when_any_done=False).reshape(-1)


def r2(pred: torch.Tensor, target: torch.Tensor) -> float:
    """The coefficient of determination of ``pred`` against ``target``.

    Examples:
        >>> r2(torch.tensor([1.0, 2.0, 3.0]), torch.tensor([1.0, 2.0, 3.0]))
        1.0
    """
    return 1.0 - ((pred - target).square().sum() / (target - target.mean()).square().sum()).item()


def moved_effect(config: ITDTConfig, batch, generator) -> tuple[torch.Tensor, torch.Tensor]:
    """One sensor per transition moved to another UAV: the new scores and the true change
    of the (scaled) reward, re-evaluated exactly."""
    scores = batch["sensor", "action"].clone()
    b, r, n = scores.shape
    sensor = torch.randint(r, (b,), generator=generator)
    index = scores.argmax(-1)[torch.arange(b), sensor]
    other = (index + torch.randint(1, n, (b,), generator=generator)) % n
    scores[torch.arange(b), sensor] = -1.0
    scores[torch.arange(b), sensor, other] = 1.0
    state = {"sensor_position": batch["sensor", "position"],
             "uav_position": batch["uav", "position"], "frequency": batch["uav", "frequency"],
             "data_size": batch["sensor", "data_size"], "s_max": batch["sensor", "s_max"],
             "f_max": batch["sensor", "f_max"]}
    before = evaluate_slot(batch["sensor", "action"], batch["uav", "action"], config=config, **state)
    after = evaluate_slot(scores, batch["uav", "action"], config=config, **state)
    return scores, (after.reward - before.reward).squeeze(-1)


def fit(name: str, config: ITDTConfig, train, test, updates: int, scale: float) -> dict:
    torch.manual_seed(0)
    algo = build_algorithm(config, ModelConfig(**MODELS[name]), AlgoConfig.from_mapping({
        "objective": {"gamma": 0.0, "reward_scale": scale,
                      "reward": "per_uav" if name == "pooled" else "shared"}}))
    loss, optimizer = algo.loss, algo.updater.critic_optimizer
    start = time.perf_counter()
    for _ in range(updates):
        batch = train[torch.randint(len(train), (256,))]
        value, _ = loss.value_loss(batch)
        optimizer.zero_grad(set_to_none=True)
        value.backward()
        optimizer.step()
    seconds = time.perf_counter() - start
    params = loss.qvalue_network_params[0].detach().flatten_keys(".")
    critic = loss.qvalue_network

    def q(td):
        with torch.no_grad():
            out = torch.func.functional_call(critic, dict(params.items()), (td.select(*critic.in_keys),))
        return out["state_action_value"].sum(-1)

    pred, target = q(test), scale * test["next", "reward"].squeeze(-1)
    moved = test.clone()
    moved["sensor", "action"], effect = moved_effect(config, test, torch.Generator().manual_seed(1))
    RebuildObservations(config)(moved)
    return {"critic": name, "updates/s": updates / seconds, "value R2": r2(pred, target),
            "move R2": r2(q(moved) - pred, scale * effect)}


def fit_steps(name: str, config: ITDTConfig, train, test, updates: int) -> dict:
    """Regresses the UAV actor's step actions on the greedy ones (+-1) of the assigned
    tasks; the held-out share of tasks on the right side."""
    torch.manual_seed(0)
    actor = build_algorithm(config, ModelConfig(**MODELS[name]), AlgoConfig.from_mapping(
        {"objective": {"reward": "per_uav" if name == "pooled" else "shared"}})).policy.uav_actor
    optimizer = torch.optim.Adam(actor.parameters(), lr=1e-3)

    def targets(td):  # the greedy step of each task under the transition's own offloading
        index = td["sensor", "action"].argmax(-1)
        alpha = torch.nn.functional.one_hot(index, config.num_uavs).transpose(-1, -2).bool()
        wanted = 2.0 * greedy_weights(td, index, config) - 1.0  # [B, R]
        return alpha, wanted.unsqueeze(-2).expand(alpha.shape)

    train_alpha, train_wanted = targets(train)
    for _ in range(updates):
        i = torch.randint(len(train), (256,))
        steps = actor(train[i].select(("uav", "observation")).clone())["uav", "action"][..., 2:]
        loss = ((steps - train_wanted[i]).square() * train_alpha[i]).sum() / train_alpha[i].sum()
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
    alpha, wanted = targets(test)
    with torch.no_grad():
        steps = actor(test.select(("uav", "observation")).clone())["uav", "action"][..., 2:]
    right = ((steps > 0) == (wanted > 0))[alpha].float().mean().item()
    return {"actor": name, "right side": right}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=1500)
    parser.add_argument("--critics", nargs="+", default=["mlp", "pooled"], choices=sorted(MODELS))
    parser.add_argument("--noise", type=float, default=0.5)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--actors", action="store_true", help="also fit the UAV step heads")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    keep_freed_memory()
    config = ITDTConfig()
    train, test = collect(config, 64, 0, args.noise), collect(config, 16, 1, args.noise)
    print(f"{len(train)} training and {len(test)} held-out transitions, noise {args.noise}")
    print(markdown_header(["critic", "updates/s", "value R^2 (held out)",
                           "R^2 of the effect of moving a sensor"]))
    for name in args.critics:
        row = fit(name, config, train, test, args.updates, 0.01)
        print(markdown_row([row["critic"], f"{row['updates/s']:.1f}", f"{row['value R2']:.3f}",
                            f"{row['move R2']:.3f}"]), flush=True)
    if args.actors:
        print("\n" + markdown_header(["UAV actor", "held-out tasks whose greedy step it gets right"]))
        for name in args.critics:
            row = fit_steps(name, config, train, test, args.updates)
            print(markdown_row(["per_sensor" if name == "pooled" else "mlp",
                                f"{row['right side']:.3f}"]), flush=True)


if __name__ == "__main__":
    main()
