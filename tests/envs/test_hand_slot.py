"""One slot of 2 UAVs and 3 sensors, worked out by hand for the default config and each option.

The state is written into the tensordict returned by ``reset`` (the environment reads its
state from there), then ``env.step`` evaluates the slot. Every expected number is a
literal worked out on paper (a calculator for the logarithms and square roots); the
arithmetic is in the comments. Constants at the defaults: l = 1000 m, H = 50 m, tau = 1 s,
P = 0.1 W, h0 = -50 dB = 1e-5, sigma^2 = -100 dBm = 1e-13 W, B = 50 kHz, D^max = 10 s,
phi1 = 1, phi2 = 5, S^min = F^min = 0, S_n = 1e6, v in [70, 150] m/s.

The slot (positions in m, data in bits, 1 KB = 8192 bits):

- UAV 0 at (100, 100), f = 200 steps/s; UAV 1 at (600, 600), f = 250 steps/s.
- sensor 0 at (100, 100): right below UAV 0, 24 KB = 196608 bits, S^max 500, F^max 100;
- sensor 1 at (100, 220): 120 m north of UAV 0, 12 KB = 98304 bits, S^max 400, F^max 50;
- sensor 2 at (600, 600): right below UAV 1, no data, S^max 600, F^max 150.
- Sensor scores: s0 (0.9, -0.3) -> UAV 0; s1 (0.5, 0.5), a tie -> the lowest index, UAV 0;
  s2 (-1, 1) -> UAV 1.
- UAV 0: a = (0, 1 | 1, 0, -1): theta = 0, v = 70 + (1+1)/2 * 80 = 150, w0 = 1, w1 = 0.5
  (w2 is ignored: sensor 2 is not UAV 0's task). UAV 1: a = (0.5, -1 | 0.7, 0.9, 0):
  theta = pi/2, v = 70, w2 = 0.5 (w0, w1 ignored).

Shared hand results (default channel):
- d(s0, U0) = sqrt(0^2 + 0^2 + 50^2) = 50; SNR = 0.1 * 1e-5 / 1e-13 / 50^2 = 1e7 / 2500 = 4000;
  R = 50e3 * log2(4001) = 50e3 * 11.96614491 = 598307.2457 bits/s. Same for (s2, U1).
- d(s1, U0) = sqrt(120^2 + 50^2) = 130 (5-12-13); SNR = 1e7 / 16900 = 591.7159763;
  R = 50e3 * log2(592.7159763) = 50e3 * 9.211197135 = 460559.8567 bits/s.
- D^trans: s0 196608 / 598307.2457 = 0.3286070851 s; s1 98304 / 460559.8567 = 0.2134445687 s;
  s2 0 / 598307.2457 = 0 s.
"""
from __future__ import annotations

import math

import pytest
import torch

from itdt_rl.envs import ITDTConfig, ITDTEnv, sensor_observation

SENSOR_POSITION = [[100.0, 100.0], [100.0, 220.0], [600.0, 600.0]]
DATA_BITS = [196608.0, 98304.0, 0.0]
S_MAX = [500.0, 400.0, 600.0]
F_MAX = [100.0, 50.0, 150.0]
UAV_POSITION = [[100.0, 100.0], [600.0, 600.0]]
FREQUENCY = [200.0, 250.0]
SENSOR_ACTION = [[0.9, -0.3], [0.5, 0.5], [-1.0, 1.0]]
UAV_ACTION = [[0.0, 1.0, 1.0, 0.0, -1.0], [0.5, -1.0, 0.7, 0.9, 0.0]]

RATE = [598307.2457, 460559.8567, 598307.2457]
# d_max = sqrt(2 * 1000^2 + 50^2) = sqrt(2002500) = 1415.097170 m
D_MAX = 1415.097170


def run_slot(uav_action=UAV_ACTION, **options):
    """Writes the hand state into a reset tensordict, steps once, returns the step output."""
    env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3, **options), batch_size=[1], seed=0)
    td = env.reset()
    for key, value in {
        ("sensor", "position"): SENSOR_POSITION,
        ("sensor", "data_size"): DATA_BITS,
        ("sensor", "s_max"): S_MAX,
        ("sensor", "f_max"): F_MAX,
        ("uav", "position"): UAV_POSITION,
        ("uav", "frequency"): FREQUENCY,
        ("sensor", "action"): SENSOR_ACTION,
        ("uav", "action"): uav_action,
    }.items():
        td[key] = torch.tensor([value])
    return env.step(td)


def check(out, **expected):
    """Compares ``out["next", ...]`` with the hand values (float32: 1e-5 relative)."""
    keys = {
        "uav_index": ("sensor", "uav_index"), "steps": ("sensor", "steps"),
        "fidelity": ("sensor", "fidelity"), "rate": ("sensor", "rate"),
        "delay": ("sensor", "delay"), "penalty": ("sensor", "penalty"),
        "makespan": ("uav", "makespan"), "utility": ("utility",), "reward": ("reward",),
        "reward_share": ("uav", "reward_share"),
        "position": ("uav", "position"),
    }
    for name, value in expected.items():
        actual = out.get(("next", *keys[name]))[0]
        if name == "uav_index":
            assert actual.tolist() == value, name
        else:
            want = torch.tensor(value, dtype=actual.dtype).reshape(actual.shape)
            torch.testing.assert_close(actual, want, rtol=1e-5, atol=1e-4, msg=name)


def test_default_config():
    out = run_slot()
    check(
        out,
        uav_index=[0, 0, 1],  # argmax of (0.9, -0.3), tie (0.5, 0.5) -> 0, argmax of (-1, 1)
        # S = S^max * w: 500 * 1, 400 * 0.5, 600 * 0.5; UAV 0 asks 700 <= 1e6: no scaling
        steps=[500.0, 200.0, 300.0],
        # F = F^max * S / S^max: 100 * 500/500, 50 * 200/400, 150 * 300/600
        fidelity=[100.0, 25.0, 75.0],
        rate=RATE,
        # D^infer = S / f: 500/200 = 2.5, 200/200 = 1, 300/250 = 1.2
        # D_U0 = 0.3286070851 + 2.5 + 0.2134445687 + 1 = 4.042051654; D_U1 = 0 + 1.2
        makespan=[4.042051654, 1.2],
        delay=[4.042051654, 4.042051654, 1.2],  # every task is charged its UAV's makespan
        penalty=[0.0, 0.0, 0.0],  # 4.04 < 10 and 1.2 < 10; F^min = 0
        # U = (100 + 25 + 75) - 5 * (4.042051654 * 2 + 1.2) = 200 - 46.42051654
        utility=[153.5794835],
        reward=[153.5794835],  # no penalty
        # per UAV: U0 (100 + 25) - 5 * 4.042051654 * 2 = 84.57948346; U1 75 - 5 * 1.2 = 69
        reward_share=[84.57948346, 69.0],
        # U0: (100 + 150 cos 0, 100 + 150 sin 0); U1: (600 + 70 cos(pi/2), 600 + 70 sin(pi/2))
        position=[[250.0, 100.0], [600.0, 670.0]],
    )
    assert not out["next", "done"].any()
    assert out["next", "slot"].item() == 1


def test_uav_observation_of_the_slot_with_distances():
    obs = run_slot()["uav", "observation"][0]  # built in the step, from this slot's choices
    # head [x/l, y/l, f/400]; then per sensor [alpha, S/600, F/150, x/l, y/l, s/196608, d/d_max]
    # d/d_max: 50 / 1415.097170 = 0.03533326, 130 / 1415.097170 = 0.09186648
    uav0 = [0.1, 0.1, 0.5,
            1.0, 500 / 600, 100 / 150, 0.1, 0.1, 1.0, 0.03533326,
            1.0, 400 / 600, 50 / 150, 0.1, 0.22, 0.5, 0.09186648,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    uav1 = [0.6, 0.6, 250 / 400,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            1.0, 600 / 600, 150 / 150, 0.6, 0.6, 0.0, 0.03533326]
    torch.testing.assert_close(obs, torch.tensor([uav0, uav1]), rtol=1e-5, atol=1e-6)


def test_uav_observation_without_distances():
    obs = run_slot(distance_features=False)["uav", "observation"][0]
    uav0 = [0.1, 0.1, 0.5,
            1.0, 500 / 600, 100 / 150, 0.1, 0.1, 1.0,
            1.0, 400 / 600, 50 / 150, 0.1, 0.22, 0.5,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    uav1 = [0.6, 0.6, 0.625,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            1.0, 1.0, 1.0, 0.6, 0.6, 0.0]
    torch.testing.assert_close(obs, torch.tensor([uav0, uav1]), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("distance_features", [True, False])
def test_sensor_observation_layout(distance_features):
    cfg = ITDTConfig(num_uavs=2, num_sensors=3, distance_features=distance_features)
    obs = sensor_observation(
        torch.tensor(SENSOR_POSITION), torch.tensor(DATA_BITS), torch.tensor(S_MAX),
        torch.tensor(F_MAX), torch.tensor(UAV_POSITION), torch.tensor(FREQUENCY), cfg,
    )
    # own [S/600, F/150, x/l, y/l, s/196608], then per UAV [x_n/l, y_n/l, f_n/400, d/d_max]
    # d(s0,U1) = d(s2,U0) = sqrt(500^2 + 500^2 + 50^2) = sqrt(502500) = 708.8723439
    #   -> 708.8723439 / 1415.097170 = 0.5009355; d(s1,U1) = sqrt(500^2 + 380^2 + 50^2)
    #   = sqrt(396900) = 630 -> 0.4451991; 50 -> 0.03533326; 130 -> 0.09186648
    u0, u1 = [0.1, 0.1, 0.5], [0.6, 0.6, 0.625]
    rows = [
        ([500 / 600, 100 / 150, 0.1, 0.1, 1.0], 0.03533326, 0.5009355),
        ([400 / 600, 50 / 150, 0.1, 0.22, 0.5], 0.09186648, 0.4451991),
        ([1.0, 1.0, 0.6, 0.6, 0.0], 0.5009355, 0.03533326),
    ]
    expected = [
        own + u0 + ([d0] if distance_features else []) + u1 + ([d1] if distance_features else [])
        for own, d0, d1 in rows
    ]
    torch.testing.assert_close(obs, torch.tensor(expected), rtol=1e-5, atol=1e-6)


def test_next_sensor_observation_sees_the_moved_uavs():
    out = run_slot()
    obs = out["next", "sensor", "observation"][0]
    # UAVs now at (250, 100) and (600, 670): features [0.25, 0.1, 0.5] and [0.6, 0.67, 0.625]
    torch.testing.assert_close(obs[:, 5:8], torch.tensor([[0.25, 0.1, 0.5]] * 3))
    torch.testing.assert_close(obs[:, 9:12], torch.tensor([[0.6, 0.67, 0.625]] * 3))
    # d(s0, U0) = sqrt(150^2 + 0^2 + 50^2) = sqrt(25000) = 158.1138830 -> 0.1117336
    # d(s2, U1) = sqrt(0^2 + 70^2 + 50^2) = sqrt(7400) = 86.02325267 -> 0.06078962
    assert obs[0, 8].item() == pytest.approx(0.1117336, rel=1e-5)
    assert obs[2, 12].item() == pytest.approx(0.06078962, rel=1e-5)
    # s_r,t+1 is a fresh draw; its feature is s / (24 * 8192)
    data = out["next", "sensor", "data_size"][0]
    torch.testing.assert_close(obs[:, 4], data / 196608.0)


def test_normalized_allocation():
    # eq. 20 literally with S_n = 900: UAV 0's weights 1 and 0.5 share 900 as 2:1;
    # UAV 1's only task has weight 0 (a = -1): an all-zero UAV splits evenly, 900 / 1.
    action = [UAV_ACTION[0], [0.5, -1.0, 0.7, 0.9, -1.0]]
    out = run_slot(action, allocation="normalized", uav_step_budget=900.0)
    check(
        out,
        steps=[600.0, 300.0, 900.0],  # 1/1.5 * 900, 0.5/1.5 * 900, 900
        # F: 100 * min(600/500, 1) = 100, 50 * 300/400 = 37.5, 150 * min(900/600, 1) = 150
        fidelity=[100.0, 37.5, 150.0],
        # D^infer: 600/200 = 3, 300/200 = 1.5, 900/250 = 3.6
        # D_U0 = 0.3286070851 + 3 + 0.2134445687 + 1.5 = 5.042051654; D_U1 = 3.6
        makespan=[5.042051654, 3.6],
        delay=[5.042051654, 5.042051654, 3.6],
        # U = (100 + 37.5 + 150) - 5 * (2 * 5.042051654 + 3.6) = 287.5 - 68.42051654
        utility=[219.0794835],
        reward=[219.0794835],
    )


def test_normalized_allocation_all_zero_weights_split_evenly():
    action = [[0.0, 1.0, -1.0, -1.0, 0.3], [0.5, -1.0, 0.7, 0.9, -1.0]]
    out = run_slot(action, allocation="normalized", uav_step_budget=900.0)
    check(out, steps=[450.0, 450.0, 900.0])  # UAV 0: 900 / 2 each; UAV 1: 900 / 1


def test_per_task_delay():
    out = run_slot(delay="per_task")
    check(
        out,
        # D_r = D^trans_r + D^infer_r: 0.3286070851 + 2.5, 0.2134445687 + 1, 0 + 1.2
        delay=[2.828607085, 1.213444569, 1.2],
        makespan=[4.042051654, 1.2],  # the UAV's makespan is reported either way
        # U = 200 - 5 * (2.828607085 + 1.213444569 + 1.2) = 200 - 5 * 5.242051654
        utility=[173.7897417],
        reward=[173.7897417],
    )


def test_binding_step_budget_scales_onto_c3():
    out = run_slot(uav_step_budget=600.0)
    check(
        out,
        # UAV 0 asks 500 + 200 = 700 > 600: both scaled by 600/700 = 6/7;
        # 500 * 6/7 = 428.5714286, 200 * 6/7 = 171.4285714. UAV 1 asks 300 <= 600: kept.
        steps=[428.5714286, 171.4285714, 300.0],
        # F: 100 * 428.5714286/500 = 85.71428571, 50 * 171.4285714/400 = 21.42857143, 75
        fidelity=[85.71428571, 21.42857143, 75.0],
        # D_U0 = 0.3286070851 + 428.5714286/200 + 0.2134445687 + 171.4285714/200
        #      = 0.3286070851 + 2.142857143 + 0.2134445687 + 0.8571428571 = 3.542051654
        makespan=[3.542051654, 1.2],
        # U = (85.71428571 + 21.42857143 + 75) - 5 * (2 * 3.542051654 + 1.2)
        #   = 182.1428571 - 41.42051654
        utility=[140.7223406],
        reward=[140.7223406],
    )
    steps = out["next", "sensor", "steps"][0]
    assert steps[:2].sum().item() <= 600.0 * (1 + 1e-6)  # C3 holds


def test_binding_deadline_penalty():
    out = run_slot(deadline=3.0)
    check(
        out,
        # rho = max(D - 3, 0): 4.042051654 - 3 = 1.042051654 for s0 and s1; 1.2 < 3 for s2
        penalty=[1.042051654, 1.042051654, 0.0],
        utility=[153.5794835],  # the utility does not see the deadline
        # r = 153.5794835 - 2 * 1.042051654 = 151.4953802
        reward=[151.4953802],
        # U0's tasks carry both penalties: 84.57948346 - 2.084103308; U1 unchanged
        reward_share=[82.49537815, 69.0],
    )


def test_fidelity_requirement_penalty():
    out = run_slot(sensor_min_fidelity=50.0)
    check(
        out,
        penalty=[0.0, 25.0, 0.0],  # max(50 - F, 0) for F = 100, 25, 75
        utility=[153.5794835],
        reward=[128.5794835],  # 153.5794835 - 25
    )


def test_paper_channel_gain_of_1_db():
    out = run_slot(channel_gain_db=1.0)
    check(
        out,
        # h0 = 10^(1/10) = 1.258925412; SNR(1 m) = 0.1 * 1.258925412 / 1e-13 = 1.258925412e12
        # d = 50: SNR = 5.035701647e8, R = 50e3 * log2(1 + 5.035701647e8) = 50e3 * 28.90761757
        # d = 130: SNR = 7.449262792e7, R = 50e3 * log2(1 + 7.449262792e7) = 50e3 * 26.15059434
        rate=[1445380.879, 1307529.717, 1445380.879],
        # D^trans: 196608 / 1445380.879 = 0.1360250457; 98304 / 1307529.717 = 0.07518299486
        # D_U0 = 0.1360250457 + 2.5 + 0.07518299486 + 1 = 3.711208041; D_U1 = 1.2
        makespan=[3.711208041, 1.2],
        # U = 200 - 5 * (2 * 3.711208041 + 1.2) = 200 - 43.11208041
        utility=[156.8879196],
    )


def test_hand_values_agree_with_closed_forms():
    # A guard on the hand arithmetic above, not on the environment.
    assert 50e3 * math.log2(4001) == pytest.approx(RATE[0], rel=1e-9)
    assert 50e3 * math.log2(1 + 1e7 / 16900) == pytest.approx(RATE[1], rel=1e-9)
    assert math.sqrt(2002500) == pytest.approx(D_MAX, rel=1e-9)
