"""The updaters: which actions each actor unit sees, which parameters move, and when.

A recorder wraps the loss's ``actor_loss`` and the joint policy's ``forward`` to keep, for
every actor unit, its live mask, the joint action it was trained against and the actor
parameters at that moment. The expectations come from the spec (docs/algorithms.md):
sequential units see their predecessors' new actions, simultaneous units see the replay
batch's, per-agent units move only their own slice, actors and targets move every
``policy_delay`` updates, and ``target <- (1 - tau) target + tau param``.
"""
from __future__ import annotations

import math

import pytest
import torch

from itdt_rl.updaters import SequentialUpdater, SimultaneousUpdater

from .conftest import N, R, make_loss, replay_batch, tiny_config

UPDATERS = {"sequential": SequentialUpdater, "simultaneous": SimultaneousUpdater}


class Recorder:
    """Records every actor-loss call of an updater (see the module docstring)."""

    def __init__(self, loss, monkeypatch, updater=None) -> None:
        self.loss, self.calls, self._current = loss, [], None
        updater_of = [updater] if updater is not None else []
        policy = loss.policy
        actor_loss, forward = loss.actor_loss, policy.forward

        def recorded_actor_loss(td, *, live=None, from_buffer=None):
            with torch.no_grad():
                fresh = policy.sensor_actor(td.clone())["sensor", "action"]
            self._current = {
                "live": live,
                "from_buffer": from_buffer,
                "unit": _unit(live),
                "params": snapshot(policy),
                "moments": adam_moments(updater_of[0]) if updater_of else None,
                "fresh_sensor": fresh,
            }
            try:
                return actor_loss(td, live=live, from_buffer=from_buffer)
            finally:
                self.calls.append(self._current)
                self._current = None

        def recorded_forward(td, **kwargs):
            out = forward(td, **kwargs)
            if self._current is not None:  # inside an actor loss, not a target computation
                with torch.no_grad():
                    self._current["joint"] = out.select(
                        ("sensor", "action"), ("uav", "observation"), ("uav", "action")
                    ).detach().clone()
                    self._current["fresh_uav"] = policy.uav_actor(out.clone())["uav", "action"]
            return out

        monkeypatch.setattr(loss, "actor_loss", recorded_actor_loss)
        monkeypatch.setattr(policy, "forward", recorded_forward)


def _unit(live) -> tuple:
    """(group,) for a whole group, (group, agent) for a single agent."""
    groups = [g for g, m in live.items() if m.any()]
    assert len(groups) == 1
    mask = live[groups[0]]
    return (groups[0],) if mask.all() and mask.numel() > 1 else (groups[0], int(mask.nonzero()))


def snapshot(policy) -> dict[str, torch.Tensor]:
    return {name: p.detach().clone() for name, p in policy.named_parameters()}


def adam_moments(updater) -> dict[str, torch.Tensor]:
    """Every actor optimizer's Adam moments, by parameter name."""
    names = {id(p): n for n, p in updater.loss.policy.named_parameters()}
    out = {}
    for optimizer in updater.actor_optimizers.values():
        for p, state in optimizer.state.items():
            for k in ("exp_avg", "exp_avg_sq"):
                if k in state:
                    out[f"{names[id(p)]}:{k}"] = state[k].clone()
    return out


def flat_clone(params) -> dict:
    return {k: v.detach().clone() for k, v in params.items(True, True)}


def changed(before: dict, after: dict) -> bool:
    return any(not torch.equal(before[k], after[k]) for k in before)


def build(kind="sequential", *, loss_kind="td3", share_params=True, **kwargs):
    loss = make_loss(loss_kind, share_params=share_params, critic_cells=(16,))
    kwargs.setdefault("actor_lr", 0.05)  # large steps: an update visibly changes the actions
    kwargs.setdefault("sensor_actor_lr", None)  # every group at actor_lr
    kwargs.setdefault("policy_delay", 1)
    return loss, UPDATERS[kind](loss, tiny_config(), **kwargs)


def sensor_output(loss, batch) -> torch.Tensor:
    with torch.no_grad():
        return loss.policy.sensor_actor(batch.clone())["sensor", "action"]


# ----------------------------------------------------------------------------- teammates
def test_sequential_uav_unit_sees_the_updated_sensor_actor(monkeypatch):
    loss, updater = build("sequential")
    batch = replay_batch(envs=8, steps=2)
    rec = Recorder(loss, monkeypatch)
    before = sensor_output(loss, batch)
    updater.update(batch)
    after = sensor_output(loss, batch)
    assert (after - before).abs().max() > 1e-2  # the sensor step changed the sensor policy
    assert [c["unit"] for c in rec.calls] == [("sensor",), ("uav",)]
    sensor_call, uav_call = rec.calls
    # the actor's forward inside the update, against the test's own (no_grad) forward
    torch.testing.assert_close(sensor_call["joint"]["sensor", "action"], before, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(uav_call["joint"]["sensor", "action"], after, rtol=1e-5, atol=1e-6)  # fresh
    # and the UAV observation it trained on is rebuilt from those new sensor actions
    rebuilt = batch.clone().set(("sensor", "action"), after)
    loss.policy.uav_observation(rebuilt)
    torch.testing.assert_close(uav_call["joint"]["uav", "observation"], rebuilt["uav", "observation"],
                               rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("teammates", ["buffer", "policy"])
def test_simultaneous_uav_unit_sees_buffer_or_pre_update_sensor_actions(monkeypatch, teammates):
    loss, updater = build("simultaneous", teammates=teammates)
    batch = replay_batch(envs=8, steps=2)
    rec = Recorder(loss, monkeypatch)
    before = sensor_output(loss, batch)
    updater.update(batch)
    after = sensor_output(loss, batch)
    assert (after - before).abs().max() > 1e-2
    uav_call = next(c for c in rec.calls if c["unit"] == ("uav",))
    seen = uav_call["joint"]["sensor", "action"]
    expected = batch["sensor", "action"] if teammates == "buffer" else before
    torch.testing.assert_close(seen, expected, rtol=1e-5, atol=1e-6)  # a copy (buffer) or another forward
    assert not torch.allclose(seen, after)


def test_simultaneous_default_takes_teammates_from_the_buffer():
    _, updater = build("simultaneous")
    assert updater.teammates == "buffer"
    _, updater = build("sequential")
    assert updater.teammates == "policy"


@pytest.mark.parametrize("unit", ["group", "agent"])
def test_sequential_buffer_teammates_are_the_not_yet_updated_units(monkeypatch, unit):
    loss, updater = build("sequential", unit=unit, teammates="buffer")
    batch = replay_batch(envs=8, steps=2)
    rec = Recorder(loss, monkeypatch)
    updater.update(batch)
    units = [c["unit"] for c in rec.calls]
    expected_units = ([("sensor",), ("uav",)] if unit == "group"
                      else [("sensor", i) for i in range(R)] + [("uav", i) for i in range(N)])
    assert units == expected_units
    for k, call in enumerate(rec.calls):
        done_or_live = {"sensor": torch.zeros(R, dtype=torch.bool),
                        "uav": torch.zeros(N, dtype=torch.bool)}
        for u in units[: k + 1]:
            if len(u) == 1:
                done_or_live[u[0]][:] = True
            else:
                done_or_live[u[0]][u[1]] = True
        joint = call["joint"]
        fresh = {"sensor": call["fresh_sensor"], "uav": call["fresh_uav"]}
        for group, n in (("sensor", R), ("uav", N)):
            for agent in range(n):
                used = joint[group, "action"][:, agent]
                source = fresh[group] if done_or_live[group][agent] else batch[group, "action"]
                assert torch.equal(used, source[:, agent]), (k, group, agent)


# ----------------------------------------------------------------------------- units
def test_agent_units_are_a_seeded_permutation_of_all_agents_each_round(monkeypatch):
    def rounds(seed):
        torch.manual_seed(seed)
        loss, updater = build("sequential", unit="agent", shuffle=True)
        batch = replay_batch(envs=4, steps=2, seed=seed)  # seeds torch's RNG again
        rec = Recorder(loss, monkeypatch)
        for _ in range(4):
            updater.update(batch)
        units = [c["unit"] for c in rec.calls]
        return [units[i: i + R + N] for i in range(0, len(units), R + N)]

    first = rounds(0)
    everyone = sorted([("sensor", i) for i in range(R)] + [("uav", i) for i in range(N)])
    assert len(first) == 4
    for order in first:
        assert sorted(order) == everyone  # every agent exactly once
    assert len({tuple(o) for o in first}) > 1  # the order is reshuffled
    assert rounds(0) == first  # seeded: the same orders again
    assert rounds(1) != first


@pytest.mark.parametrize("order", [["sensor", "uav"], ["uav", "sensor"]])
def test_unshuffled_agent_units_follow_the_group_order(monkeypatch, order):
    loss, updater = build("sequential", unit="agent", order=order)
    rec = Recorder(loss, monkeypatch)
    updater.update(replay_batch(envs=4, steps=2))
    agents = {"sensor": [("sensor", i) for i in range(R)], "uav": [("uav", i) for i in range(N)]}
    assert [c["unit"] for c in rec.calls] == agents[order[0]] + agents[order[1]]


def _slice_changes(before: dict, after: dict, group: str, n: int) -> list[bool]:
    """Per agent of ``group``: did any of its parameter slices change?"""
    keys = [k for k in before if k.startswith(f"{group}_actor.")]
    return [any(not torch.equal(before[k][i], after[k][i]) for k in keys) for i in range(n)]


def test_agent_unit_with_per_agent_params_moves_only_its_own_slice(monkeypatch):
    loss, updater = build("sequential", unit="agent", share_params=False)
    batch = replay_batch(envs=8, steps=2)
    rec = Recorder(loss, monkeypatch, updater)
    for _ in range(3):  # later rounds have Adam moments for every slice
        updater.update(batch)
    snapshots = [c["params"] for c in rec.calls] + [snapshot(loss.policy)]
    moments = [c["moments"] for c in rec.calls] + [adam_moments(updater)]
    for k, call in enumerate(rec.calls):
        group, agent = call["unit"]
        for g, n in (("sensor", R), ("uav", N)):
            expected = [g == group and i == agent for i in range(n)]
            assert _slice_changes(snapshots[k], snapshots[k + 1], g, n) == expected, (k, g)
            if k >= R + N:  # Adam's moments of the other slices stay as they were, too
                assert _slice_changes(moments[k], moments[k + 1], g, n) == expected, (k, g)


def test_group_unit_moves_only_its_group(monkeypatch):
    loss, updater = build("sequential")
    rec = Recorder(loss, monkeypatch)
    updater.update(replay_batch(envs=8, steps=2))
    snaps = [c["params"] for c in rec.calls] + [snapshot(loss.policy)]
    for k, group in enumerate(["sensor", "uav"]):
        for g in ("sensor", "uav"):
            keys = [n for n in snaps[k] if n.startswith(f"{g}_actor.")]
            moved = any(not torch.equal(snaps[k][n], snaps[k + 1][n]) for n in keys)
            assert moved == (g == group)


# ----------------------------------------------------------------------------- schedule
@pytest.mark.parametrize("kind", ["sequential", "simultaneous"])
def test_policy_delay_moves_actors_and_targets_every_kth_update_only(kind):
    loss, updater = build(kind, policy_delay=3)
    batch = replay_batch(envs=8, steps=2)
    parts = {
        "actors": lambda: snapshot(loss.policy),
        "target_actors": lambda: flat_clone(loss.target_actor_network_params),
        "critics": lambda: flat_clone(loss.qvalue_network_params),
        "target_critics": lambda: flat_clone(loss.target_qvalue_network_params),
    }
    for step in range(1, 8):
        before = {name: get() for name, get in parts.items()}
        metrics = updater.update(batch)
        after = {name: get() for name, get in parts.items()}
        actor_round = step % 3 == 0
        assert ("loss_actor" in metrics) == actor_round, step
        assert changed(before["critics"], after["critics"]), step
        for name in ("actors", "target_actors", "target_critics"):
            assert changed(before[name], after[name]) == actor_round, (step, name)
    assert updater.num_updates == 7


@pytest.mark.parametrize("kind", ["sequential", "simultaneous"])
def test_critic_warmup_trains_the_critics_alone_for_its_updates(kind):
    """critic_warmup_updates=3, policy_delay=1: updates 1-3 move the critics and their
    targets and leave the actors where they are; update 4 is the first actor round."""
    loss, updater = build(kind, critic_warmup_updates=3)
    batch = replay_batch(envs=8, steps=2)
    for step in range(1, 6):
        actors = snapshot(loss.policy)
        critics = flat_clone(loss.qvalue_network_params)
        targets = flat_clone(loss.target_qvalue_network_params)
        metrics = updater.update(batch)
        assert ("loss_actor" in metrics) == (step > 3), step
        assert changed(actors, snapshot(loss.policy)) == (step > 3), step
        assert changed(critics, flat_clone(loss.qvalue_network_params)), step
        assert changed(targets, flat_clone(loss.target_qvalue_network_params)), step


@pytest.mark.parametrize("kind,loss_kind", [("sequential", "td3"), ("simultaneous", "ddpg")])
def test_soft_update_after_an_actor_round(kind, loss_kind):
    tau = 0.1
    loss, updater = build(kind, loss_kind=loss_kind, tau=tau)
    batch = replay_batch(envs=8, steps=2)
    with torch.no_grad():  # targets away from the parameters, so the mix is visible
        for params in (loss.target_actor_network_params, loss.target_qvalue_network_params):
            for p in params.values(True, True):
                p.add_(torch.randn_like(p) * 0.1)
    pairs = [(loss.actor_network_params, loss.target_actor_network_params),
             (loss.qvalue_network_params, loss.target_qvalue_network_params)]
    old_targets = [flat_clone(t) for _, t in pairs]
    updater.update(batch)
    for (source, target), old in zip(pairs, old_targets):
        new_source, new_target = flat_clone(source), flat_clone(target)
        for key in old:
            expected = (1 - tau) * old[key] + tau * new_source[key]
            torch.testing.assert_close(new_target[key], expected, rtol=0, atol=1e-6)
            assert not torch.equal(new_target[key], old[key]) or torch.equal(old[key], new_source[key])


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"actor_lr": -1e-3}, "actor_lr"),
        ({"critic_lr": 0.0}, "critic_lr"),
        ({"policy_delay": 0}, "policy_delay"),
        ({"critic_warmup_updates": -1}, "critic_warmup_updates must be a non-negative integer, got -1"),
        ({"tau": 0.0}, "tau"),
        ({"tau": 1.5}, "tau"),
        ({"teammates": "team"}, "teammates"),
        ({"unit": "squad"}, "unit"),
        ({"order": ["uav"]}, "order"),
        ({"max_grad_norm": -1.0}, "max_grad_norm"),
    ],
)
def test_updater_rejects_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        build("sequential", **kwargs)


# ----------------------------------------------------------------------------- lr decay
def _rates(updater):
    return (updater.critic_optimizer.param_groups[0]["lr"],
            updater.actor_optimizers["sensor"].param_groups[0]["lr"],
            updater.actor_optimizers["uav"].param_groups[0]["lr"])


@pytest.mark.parametrize("kind", ["sequential", "simultaneous"])
def test_linear_lr_decay_sets_the_rates_of_every_update_by_hand(kind):
    """Linear from 1 to 0.5 over 4 updates: update u (0-based) runs at 1 - 0.5 u / 4 of
    each initial rate, and at 0.5 from update 4 on; the metrics carry the factor."""
    torch.manual_seed(0)
    _, updater = build(kind, actor_lr=0.01, sensor_actor_lr=0.03, critic_lr=0.1,
                       lr_decay="linear", lr_decay_updates=4, lr_final_fraction=0.5)
    batch = replay_batch()
    for u, factor in enumerate([1.0, 0.875, 0.75, 0.625, 0.5, 0.5]):
        metrics = updater.update(batch)
        assert metrics["lr_factor"] == pytest.approx(factor)
        assert _rates(updater) == pytest.approx((0.1 * factor, 0.03 * factor, 0.01 * factor)), u


def test_cosine_lr_decay_resumes_where_its_checkpoint_left_it():
    """Cosine from 1 to 0 over 4 updates: 1, 0.854, 0.5, 0.146, 0. A fresh updater that
    loads the state after two updates runs its next update at the third factor, 0.5."""
    torch.manual_seed(0)
    kwargs = {"critic_lr": 0.1, "lr_decay": "cosine", "lr_decay_updates": 4,
              "lr_final_fraction": 0.0}
    _, updater = build("sequential", **kwargs)
    batch = replay_batch()
    updater.update(batch), updater.update(batch)
    state = updater.state_dict()
    _, resumed = build("sequential", **kwargs)
    resumed.load_state_dict(state)
    assert resumed.update(batch)["lr_factor"] == pytest.approx(0.5)
    assert resumed.critic_optimizer.param_groups[0]["lr"] == pytest.approx(0.05)
    assert resumed.update(batch)["lr_factor"] == pytest.approx((1 + math.cos(0.75 * math.pi)) / 2)


def test_constant_rates_are_the_default_and_log_no_factor():
    _, updater = build("sequential", critic_lr=0.1)
    metrics = updater.update(replay_batch())
    assert "lr_factor" not in metrics and _rates(updater)[0] == 0.1


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"lr_decay": "step"}, r"lr_decay must be one of \['constant', 'linear', 'cosine'\], got 'step'"),
        ({"lr_decay": "linear"}, "lr_decay_updates must be a positive integer .* got None"),
        ({"lr_decay": "cosine", "lr_decay_updates": 0}, "lr_decay_updates .* got 0"),
        ({"lr_final_fraction": 1.5}, r"lr_final_fraction must be in \[0, 1\], got 1.5"),
    ],
)
def test_lr_decay_rejects_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        build("sequential", **kwargs)
