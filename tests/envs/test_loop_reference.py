"""The benchmark's per-env, per-agent Python loop computes the same slot as the env."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.envs.observation import STATE_KEYS
from tests.loading import ROOT, load_script

bench = load_script(ROOT / "benchmarks" / "env_throughput.py")


@pytest.mark.parametrize("options", [
    {},
    {"num_uavs": 3, "num_sensors": 6, "distance_features": False},
    {"num_uavs": 3, "num_sensors": 6, "allocation": "normalized", "delay": "per_task"},
    {"num_uavs": 2, "num_sensors": 7, "uav_step_budget": 900.0, "deadline": 2.0,
     "sensor_min_fidelity": 60.0, "sensor_min_steps": 20.0, "channel_gain_db": 1.0},
])
def test_loop_matches_the_env(options):
    cfg = ITDTConfig(**options)
    env = ITDTEnv(cfg, batch_size=[3], seed=0)
    td = env.reset()
    gen = torch.Generator().manual_seed(1)
    td["sensor", "action"] = torch.rand(3, cfg.num_sensors, cfg.num_uavs, generator=gen) * 2 - 1
    td["sensor", "action"][0, :, -1] = td["sensor", "action"][0, :, 0]  # ties
    td["uav", "action"] = torch.rand(3, cfg.num_uavs, cfg.uav_action_dim, generator=gen) * 3 - 1.5
    state = {name: td[key].double().numpy() for name, key in STATE_KEYS.items()}
    sa, ua = td["sensor", "action"].double().numpy(), td["uav", "action"].double().numpy()
    out = env.step(td)
    loop = bench.loop_slot(state, sa, ua, out["next", "sensor", "data_size"].double().numpy(), cfg)
    np.testing.assert_array_equal(loop["uav_index"], out["next", "sensor", "uav_index"].numpy())
    pairs = {
        "steps": ("next", "sensor", "steps"), "fidelity": ("next", "sensor", "fidelity"),
        "rate": ("next", "sensor", "rate"), "delay": ("next", "sensor", "delay"),
        "penalty": ("next", "sensor", "penalty"), "makespan": ("next", "uav", "makespan"),
        "utility": ("next", "utility"), "reward": ("next", "reward"),
        "next_uav_position": ("next", "uav", "position"),
        "uav_observation": ("uav", "observation"),
        "next_sensor_observation": ("next", "sensor", "observation"),
    }
    for name, key in pairs.items():
        np.testing.assert_allclose(out[key].double().numpy(), loop[name], rtol=2e-5, atol=2e-4,
                                   err_msg=name)
