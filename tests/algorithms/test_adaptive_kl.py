"""The on-policy updaters' adaptive rate (``adaptive_kl``), against rates counted by hand.

Each group's KL is scripted (the loss's diagnostics are replaced by a given sequence), so
the rate before each step follows from the rule alone: divided by 1.5 above twice the
desired KL, multiplied by 1.5 under half of it, within [base / 100, base].
"""
from __future__ import annotations

import pytest
import torch
from torch import nn

from itdt_rl.updaters.on_policy import SequentialPPOUpdater, SimultaneousPPOUpdater
from itdt_rl.updaters.steps import adapt_rate
from tests.algorithms.conftest import tiny_ppo_batch

BASE, DESIRED = 1e-3, 0.02
#: One KL per minibatch of an update of 3 epochs x 2 minibatches.
SENSOR_KL = [0.0, 0.05, 0.05, 0.05, 0.02, 0.001]
#: The sensors' rate before each of their steps: capped at the base, three divisions,
#: unchanged inside [0.01, 0.04], one multiplication.
SENSOR_RATES = [1e-3, 1e-3 / 1.5, 1e-3 / 1.5 ** 2, 1e-3 / 1.5 ** 3, 1e-3 / 1.5 ** 3,
                1e-3 / 1.5 ** 2]
UAV_KL = [1.0] * 6
UAV_RATES = [1e-3 / 1.5 ** k for k in range(1, 7)]


def scripted_updater(kind, adaptive_kl=DESIRED):
    """A seeded tiny MAPPO/HAPPO updater whose groups report the scripted KLs, its batch
    of 4 envs x 3 slots, and the rate of every optimizer step, per group."""
    loss, batch = tiny_ppo_batch()
    kls = {"sensor": iter(SENSOR_KL), "uav": iter(UAV_KL)}
    actor_loss = loss.actor_loss

    def scripted(minibatch, group, agent=None, weight=None):
        value, info = actor_loss(minibatch, group, agent, weight=weight)
        return value, {**info, "kl_approx": next(kls[group])}

    loss.actor_loss = scripted
    updater = kind(loss, epochs=3, minibatches=2, actor_lr=BASE, sensor_actor_lr=BASE,
                   max_grad_norm=None, adaptive_kl=adaptive_kl)
    rates = {"sensor": [], "uav": []}
    for group, optimizer in updater.actor_optimizers.items():
        step = optimizer.step
        optimizer.step = lambda *a, _s=step, _o=optimizer, _g=group, **k: (
            rates[_g].append(_o.param_groups[0]["lr"]), _s(*a, **k))[1]
    return updater, batch, rates


@pytest.mark.parametrize("kind", [SimultaneousPPOUpdater, SequentialPPOUpdater])
def test_each_step_takes_the_rate_its_kl_gives(kind):
    updater, batch, rates = scripted_updater(kind)
    metrics = updater.update(batch)
    assert rates["sensor"] == pytest.approx(SENSOR_RATES, rel=1e-12)
    assert rates["uav"] == pytest.approx(UAV_RATES, rel=1e-12)
    assert metrics["actor_lr_sensor"] == pytest.approx(1e-3 / 1.5 ** 2, rel=1e-12)
    assert metrics["actor_lr_uav"] == pytest.approx(1e-3 / 1.5 ** 6, rel=1e-12)


def test_without_it_the_rates_stay_the_configured_ones():
    updater, batch, rates = scripted_updater(SimultaneousPPOUpdater, adaptive_kl=None)
    metrics = updater.update(batch)
    assert rates == {"sensor": [BASE] * 6, "uav": [BASE] * 6}
    assert (metrics["actor_lr_sensor"], metrics["actor_lr_uav"]) == (BASE, BASE)


def test_the_adapted_rate_is_in_the_updaters_state():
    updater, batch, _ = scripted_updater(SimultaneousPPOUpdater)
    updater.update(batch)
    fresh, _, _ = scripted_updater(SimultaneousPPOUpdater)
    fresh.load_state_dict(updater.state_dict())
    assert fresh.rates()["actor_lr_uav"] == pytest.approx(1e-3 / 1.5 ** 6, rel=1e-12)


def test_the_rate_stops_at_a_hundredth_of_the_configured_one():
    optimizer = torch.optim.SGD([{"params": nn.Linear(1, 1).parameters()},
                                 {"params": nn.Linear(1, 1).parameters()}], lr=0.1)
    for _ in range(12):  # 1.5 ** 12 = 129.7 > 100
        adapt_rate(optimizer, 1.0, DESIRED, 0.1)
    assert [g["lr"] for g in optimizer.param_groups] == pytest.approx([1e-3, 1e-3])


@pytest.mark.parametrize("bad", [0.0, -0.01, True])
def test_a_desired_kl_that_is_not_positive_is_refused(bad):
    with pytest.raises(ValueError, match=f"adaptive_kl must be positive or None, got {bad!r}"):
        scripted_updater(SimultaneousPPOUpdater, adaptive_kl=bad)


@pytest.mark.parametrize("kind", [SimultaneousPPOUpdater, SequentialPPOUpdater])
def test_the_kl_that_stops_a_group_lowers_its_rate(kind):
    # target_kl 0.03: the sensors step once (KL 0.0, the rate capped at the base), then
    # 0.05 stops them; the UAVs' first KL, 1.0, stops them before any step. Each stopping
    # measurement divides the rate once, so the next update starts at base / 1.5.
    updater, batch, rates = scripted_updater(kind)
    updater.target_kl = 0.03
    metrics = updater.update(batch)
    assert rates == {"sensor": [BASE], "uav": []}
    assert (metrics["actor_steps_sensor"], metrics["actor_steps_uav"]) == (1.0, 0.0)
    assert metrics["actor_lr_sensor"] == pytest.approx(BASE / 1.5, rel=1e-12)
    assert metrics["actor_lr_uav"] == pytest.approx(BASE / 1.5, rel=1e-12)
