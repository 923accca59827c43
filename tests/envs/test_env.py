"""The TorchRL side of the environment: specs, seeding, partial resets, the UAV observation."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from itdt_rl.envs import ITDTConfig, ITDTEnv, UAVObservation, sensor_observation
from itdt_rl.envs.observation import STATE_KEYS

SMALL = dict(num_uavs=3, num_sensors=4, episode_length=3)


@pytest.mark.parametrize("batch", [1, 4])
@pytest.mark.parametrize("options", [{}, {"distance_features": False},
                                     {"allocation": "normalized", "delay": "per_task"}])
def test_check_env_specs(batch, options):
    env = ITDTEnv(ITDTConfig(**SMALL, **options), batch_size=[batch], seed=0)
    check_env_specs(env, seed=0)


def test_default_sizes_pass_check_env_specs():
    check_env_specs(ITDTEnv(batch_size=[2], seed=0), seed=0)


def test_reset_output_has_the_state_and_zero_diagnostics():
    td = ITDTEnv(ITDTConfig(**SMALL), batch_size=[2], seed=0).reset()
    assert td["sensor", "position"].shape == (2, 4, 2)
    assert td["uav", "frequency"].shape == (2, 3)
    assert td["sensor", "observation"].shape == (2, 4, 5 + 4 * 3)
    for key in [("sensor", k) for k in ("uav_index", "steps", "fidelity", "rate", "delay",
                                         "penalty")] + [("uav", "makespan"), ("utility",)]:
        assert not td[key].any(), key
    assert td["slot"].eq(0).all() and not td["done"].any()


def test_model_constants_are_readable_from_the_config():
    cfg = ITDTEnv(batch_size=[1]).config
    values = (cfg.area_size, cfg.altitude, cfg.slot_length, cfg.transmit_power,
              cfg.channel_gain_db, cfg.noise_power_dbm, cfg.bandwidth, cfg.phi_fidelity,
              cfg.phi_delay, cfg.deadline, cfg.uav_step_budget, cfg.uav_speed)
    assert values == (1000.0, 50.0, 1.0, 0.1, -50.0, -100.0, 50e3, 1.0, 5.0, 10.0, 1e6,
                      (70.0, 150.0))
    assert cfg.channel_gain == pytest.approx(1e-5) and cfg.noise_power == pytest.approx(1e-13)


def rollout(env: ITDTEnv, steps: int, action_seed: int = 0) -> TensorDict:
    """``steps`` transitions through ``step_and_maybe_reset`` with seeded random actions."""
    gen = torch.Generator().manual_seed(action_seed)
    td, out = env.reset(), []
    for _ in range(steps):
        for group, key in (("sensor", "action"), ("uav", "action")):
            shape = env.full_action_spec[group, key].shape
            td[group, key] = torch.rand(shape, generator=gen) * 2.4 - 1.2
        data, td = env.step_and_maybe_reset(td)
        out.append(data.clone())
    return torch.stack(out, dim=1)


def test_same_seed_same_rollout_across_truncation():
    a = rollout(ITDTEnv(ITDTConfig(**SMALL), batch_size=[2], seed=7), steps=7)
    b = rollout(ITDTEnv(ITDTConfig(**SMALL), batch_size=[2], seed=7), steps=7)
    assert a["next", "truncated"].any()  # T = 3: the 7 steps cross two resets
    assert (a == b).all()


def test_different_seed_different_rollout():
    a = rollout(ITDTEnv(ITDTConfig(**SMALL), batch_size=[2], seed=7), steps=4)
    b = rollout(ITDTEnv(ITDTConfig(**SMALL), batch_size=[2], seed=8), steps=4)
    assert not torch.equal(a["sensor", "position"], b["sensor", "position"])
    assert not torch.equal(a["next", "sensor", "data_size"], b["next", "sensor", "data_size"])


def test_set_seed_on_an_existing_env_reproduces():
    env = ITDTEnv(ITDTConfig(**SMALL), batch_size=[2], seed=1)
    rollout(env, steps=5)  # advance its generator
    env.set_seed(7)
    again = rollout(env, steps=7)
    assert (again == rollout(ITDTEnv(ITDTConfig(**SMALL), batch_size=[2], seed=7), 7)).all()


def test_partial_reset_keeps_the_other_envs():
    env = ITDTEnv(ITDTConfig(**SMALL), batch_size=[3], seed=0)
    td = env.rand_action(env.reset())
    _, td = env.step_and_maybe_reset(td)
    before = td.clone()
    td["_reset"] = torch.tensor([[False], [True], [False]])
    after = env.reset(td)
    for key in [*STATE_KEYS.values(), ("sensor", "observation"), ("slot",)]:
        assert torch.equal(after[key][[0, 2]], before[key][[0, 2]]), key
    assert after["slot"].flatten().tolist() == [1, 0, 1]
    assert not torch.equal(after["sensor", "position"][1], before["sensor", "position"][1])


def test_desynchronized_envs_reset_one_by_one_without_touching_stored_data():
    env = ITDTEnv(ITDTConfig(**SMALL), batch_size=[3], seed=0)
    td = env.rand_action(env.reset())
    _, td = env.step_and_maybe_reset(td)
    td["_reset"] = torch.tensor([[False], [True], [False]])
    td = env.reset(td)  # env 1 now runs one slot behind
    stored = []
    for _ in range(4):  # envs 0 and 2 truncate at step 2, env 1 at step 3
        data, td = env.step_and_maybe_reset(env.rand_action(td))
        stored.append((data, data["next"].clone()))
    done = [data["next", "done"].flatten().tolist() for data, _ in stored]
    assert done[1] == [True, False, True] and done[2] == [False, True, False]
    for data, snapshot in stored:  # the partial resets did not write into stored "next"s
        assert (data["next"] == snapshot).all()


def test_every_stored_transition_carries_its_own_uav_observation():
    # step_mdp carries the previous slot's UAV observation into the next input; a loop
    # without a policy must still store the observation of the slot's own sensor actions.
    env = ITDTEnv(ITDTConfig(**SMALL), batch_size=[2], seed=0)
    data = rollout(env, steps=5)
    builder = UAVObservation(env.config)
    for t in range(5):
        root = data[:, t].exclude("next", ("uav", "observation"))
        torch.testing.assert_close(
            builder(root)["uav", "observation"], data[:, t]["uav", "observation"], rtol=0, atol=0
        )


def test_sensor_observation_layout_is_exact_at_any_matmul_precision():
    # The layout is a matrix product by a 0/1 matrix; a reduced-precision matmul setting
    # (as a GPU training script may set) must not round the observation.
    env = ITDTEnv(ITDTConfig(**SMALL), batch_size=[64], seed=0)
    state = {name: env.reset()[key] for name, key in STATE_KEYS.items()}
    exact = sensor_observation(config=env.config, **state)
    previous = torch.get_float32_matmul_precision()
    try:
        torch.set_float32_matmul_precision("medium")
        assert torch.equal(sensor_observation(config=env.config, **state), exact)
    finally:
        torch.set_float32_matmul_precision(previous)


def test_observations_finite_when_a_range_high_end_underflows_float32() -> None:
    """A high end that is positive as a Python float but 0 in float32 (found by hypothesis:
    sensor_max_fidelity=(0, 9.6e-246)) must not divide 0 by 0 in the observations."""
    from itdt_rl.envs import ITDTConfig, ITDTEnv

    cfg = ITDTConfig(num_uavs=1, num_sensors=1, sensor_max_fidelity=(0.0, 9.6e-246))
    td = ITDTEnv(cfg, batch_size=[2], seed=0).rollout(2)
    assert torch.isfinite(td["sensor", "observation"]).all()
    assert torch.isfinite(td["next", "sensor", "observation"]).all()
