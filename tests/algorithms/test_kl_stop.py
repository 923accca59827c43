"""The on-policy updaters' KL stop (``target_kl``), counted by hand.

A tiny MAPPO/HAPPO with a huge learning rate: the first step moves every actor far from
the collecting policy, so each group's KL on the next minibatch is far above a small
``target_kl`` and its steps end there. With E epochs of K minibatches a group then steps
once instead of E x K times; without a target (or with a huge one) it steps E x K times.
"""
from __future__ import annotations

import pytest
import torch

from itdt_rl.updaters.on_policy import SequentialPPOUpdater, SimultaneousPPOUpdater
from tests.algorithms.conftest import tiny_ppo_batch

EPOCHS, MINIBATCHES = 3, 2


def updater_and_batch(kind, target_kl, calls=None):
    """A seeded tiny loss, its batch of 4 envs x 3 slots, and the updater (lr 1.0)."""
    loss, batch = tiny_ppo_batch()
    if calls is not None:  # record the group of every actor term the round computes
        actor_loss = loss.actor_loss
        loss.actor_loss = lambda mb, g, a=None, weight=None: (
            calls.append(g), actor_loss(mb, g, a, weight=weight))[1]
    updater = kind(loss, epochs=EPOCHS, minibatches=MINIBATCHES, actor_lr=1.0,
                   sensor_actor_lr=1.0, max_grad_norm=None, target_kl=target_kl)
    return updater, batch


@pytest.mark.parametrize("kind", [SimultaneousPPOUpdater, SequentialPPOUpdater])
def test_without_a_target_every_minibatch_steps(kind):
    for target_kl in (None, 1e6):
        updater, batch = updater_and_batch(kind, target_kl)
        metrics = updater.update(batch)
        assert metrics["actor_steps_sensor"] == EPOCHS * MINIBATCHES
        assert metrics["actor_steps_uav"] == EPOCHS * MINIBATCHES


@pytest.mark.parametrize("kind", [SimultaneousPPOUpdater, SequentialPPOUpdater])
def test_a_group_past_the_target_stops_after_its_first_step(kind):
    calls = []
    updater, batch = updater_and_batch(kind, 1e-3, calls)
    metrics = updater.update(batch)
    # minibatch 1: KL 0 (the collecting policy), a step; minibatch 2: KL far above 1e-3,
    # no step, and no further term of that group
    assert metrics["actor_steps_sensor"] == 1 and metrics["actor_steps_uav"] == 1
    assert metrics["kl_approx_sensor"] > 1e-3 / 2 and metrics["kl_approx_uav"] > 1e-3 / 2
    if kind is SimultaneousPPOUpdater:
        assert calls == ["sensor", "uav", "sensor", "uav"]  # both on each minibatch
    else:
        assert calls == ["sensor", "sensor", "uav", "uav"]  # one unit after the other


def test_a_stopped_group_keeps_its_parameters():
    updater, batch = updater_and_batch(SimultaneousPPOUpdater, 1e-3)
    actor = updater.loss.policy.actor("uav")
    calls = []
    original = updater.actor_optimizers["uav"].step
    updater.actor_optimizers["uav"].step = lambda *a, **k: (calls.append(1), original(*a, **k))[1]
    updater.update(batch)
    assert len(calls) == 1  # the one step before the stop
    assert all(torch.isfinite(p).all() for p in actor.parameters())


@pytest.mark.parametrize("bad", [0.0, -0.01, True])
def test_a_target_that_is_not_positive_is_refused(bad):
    with pytest.raises(ValueError, match=f"target_kl must be positive or None, got {bad!r}"):
        updater_and_batch(SimultaneousPPOUpdater, bad)
