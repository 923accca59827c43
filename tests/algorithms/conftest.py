"""Shared helpers of the algorithm tests: tiny configs, hand-set networks, replay batches.

Every expected number in these tests is worked out from the spec's formulas (or by hand),
never taken from the code under test. To make that possible, the helpers here set
networks to known functions:

- :func:`set_constant_actor`: last layer weight 0 and bias b, so the actor's action is
  ``tanh(b)`` whatever it observes;
- :func:`set_linear_critics`: critics with one hidden unit whose pre-activation stays
  positive, so ``Q_k(x) = v_k . x + c_k`` exactly, where ``x`` is the joined critic input
  (sensor observations, UAV observations, sensor scores, UAV actions, each flattened
  agent by agent; the order of :data:`itdt_rl.modules.critics.CRITIC_IN_KEYS`).
"""
from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDictBase

from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.modules import ModelConfig, build_critics, build_joint_policy
from itdt_rl.objectives import MultiGroupDDPGLoss, MultiGroupTD3Loss

#: N=2 UAVs, R=3 sensors: sensor obs 5 + 4N = 13, UAV obs 3 + 7R = 24, actions N=2 / 2+R=5.
TINY = {"num_uavs": 2, "num_sensors": 3, "episode_length": 5}
N, R = TINY["num_uavs"], TINY["num_sensors"]
SENSOR_OBS, UAV_OBS, SENSOR_ACT, UAV_ACT = 5 + 4 * N, 3 + 7 * R, N, 2 + R
OBS_DIM = R * SENSOR_OBS + N * UAV_OBS  # 87: the observation part of the critic input
ACT_DIM = R * SENSOR_ACT + N * UAV_ACT  # 16: the action part
HIDDEN_BIAS = 10.0  # keeps the single hidden ReLU unit of a linear critic active
#: The paper's flat networks, whose parameters the helpers below set by hand.
FLAT = {"sensor_actor": "mlp", "uav_actor": "mlp", "critic": "mlp", "offloading_head": "tanh"}

#: Tiny training overrides (Hydra syntax), shared by the config and training tests.
TINY_OVERRIDES = [
    "env.num_uavs=2",
    "env.num_sensors=3",
    "env.episode_length=5",
    "model.actor_cells=[8]",
    "model.sensor_actor_cells=[8]",
    "model.critic_cells=[8]",
    "replay.capacity=1000",
    "replay.batch_size=8",
    "train.num_envs=2",
    "train.total_frames=20",
    "train.updates_per_iteration=2",
    "train.eval_every=1",
    "train.eval_episodes=2",
    "train.checkpoint_every=1",
    "train.threads=1",
    "train.progress=false",
    "algo.exploration.warmup_frames=10",
]


@pytest.fixture(autouse=True)
def _seeded():
    """Every test starts from the same global RNG state, on one thread (2 shared cores)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    yield
    torch.set_num_threads(threads)


def tiny_config(**overrides) -> ITDTConfig:
    return ITDTConfig(**{**TINY, **overrides})


def make_loss(kind: str = "td3", *, share_params: bool = True, critic_cells=(1,), **kwargs):
    """A TD3 (twin critics) or DDPG (one critic) loss over tiny nets of the tiny config."""
    cfg = tiny_config()
    model = ModelConfig(actor_cells=[8], sensor_actor_cells=[8], critic_cells=list(critic_cells),
                        share_params=share_params, **FLAT)
    n = 2 if kind == "td3" else 1
    cls = MultiGroupTD3Loss if kind == "td3" else MultiGroupDDPGLoss
    return cls(build_joint_policy(cfg, model), build_critics(cfg, model, n), **kwargs)


def replay_batch(config: ITDTConfig | None = None, *, envs: int = 4, steps: int = 2,
                 seed: int = 0) -> TensorDictBase:
    """A flat batch of ``envs * steps`` transitions of random actions (env-built observations)."""
    config = config or tiny_config()
    env = ITDTEnv(config, batch_size=[envs], seed=seed)
    torch.manual_seed(seed)
    return env.rollout(steps).reshape(-1)


def tiny_ppo_batch():
    """A seeded tiny MAPPO loss (8-unit actors, a pooled value of 4-unit layers) and its
    batch of 4 envs x 3 slots with the advantages estimated."""
    from itdt_rl.modules.probabilistic import make_probabilistic_policy
    from itdt_rl.modules.values import make_pooled_value
    from itdt_rl.objectives.ppo import MultiGroupPPOLoss

    torch.manual_seed(0)
    cfg = tiny_config()
    model = ModelConfig(actor_cells=[8], sensor_actor_cells=[8], **FLAT)
    policy = make_probabilistic_policy(build_joint_policy(cfg, model))
    loss = MultiGroupPPOLoss(policy, make_pooled_value(cfg, pair_cells=[4], head_cells=[4]))
    with torch.no_grad():
        batch = loss.estimate_advantages(ITDTEnv(cfg, batch_size=[4], seed=0).rollout(3, policy))
    return loss, batch


def last_layer(mlp) -> str:
    """The key of the last Linear of a TorchRL MultiAgentMLP's parameters."""
    return max(mlp.params.keys(), key=int)  # only the Linear layers hold parameters


def set_constant_actor(actor, bias) -> None:
    """Zeroes the last layer's weight of a group actor and sets its bias: action = tanh(bias)."""
    mlp = actor.module[0]
    key = last_layer(mlp)
    with torch.no_grad():
        mlp.params[key, "weight"].zero_()
        mlp.params[key, "bias"].copy_(torch.as_tensor(bias, dtype=torch.float32))


def critic_input(td: TensorDictBase) -> torch.Tensor:
    """The joined critic input ``[*B, OBS_DIM + ACT_DIM]``, flattened agent by agent."""
    parts = [
        td.get(("sensor", "observation")),
        td.get(("uav", "observation")),
        td.get(("sensor", "action")),
        td.get(("uav", "action")),
    ]
    return torch.cat([p.flatten(-2) for p in parts], dim=-1)


def set_linear_critics(params, vs, cs) -> None:
    """Sets stacked one-hidden-unit critics (``critic_cells=[1]``) to ``Q_k = v_k . x + c_k``.

    ``relu(v . x + 10) = v . x + 10`` while ``|v . x| < 10``, then the output layer
    (weight 1, bias c - 10) gives ``v . x + c``.
    """
    mlp = params["module", "mlp"]
    with torch.no_grad():
        for k, (v, c) in enumerate(zip(vs, cs)):
            mlp["0", "weight"][k, 0].copy_(torch.as_tensor(v, dtype=torch.float32))
            mlp["0", "bias"][k].fill_(HIDDEN_BIAS)
            mlp["2", "weight"][k].fill_(1.0)
            mlp["2", "bias"][k].fill_(c - HIDDEN_BIAS)


def action_only(v_sensor, v_uav) -> torch.Tensor:
    """A critic weight vector over the action part only (zeros on the observations).

    ``v_sensor`` ``[R, N]`` weighs the sensor scores, ``v_uav`` ``[N, 2+R]`` the UAV actions.
    """
    return torch.cat([torch.zeros(OBS_DIM), torch.as_tensor(v_sensor).flatten(),
                      torch.as_tensor(v_uav).flatten()]).float()


def expected_uav_observation(td, choice, cfg: ITDTConfig) -> torch.Tensor:
    """Spec eq. 18 with the documented distance feature, written out entry by entry.

    UAV n: [x_n/l, y_n/l, f_n/f_high], then for every sensor slot r: [alpha, S^max/600,
    F^max/150, x_r/l, y_r/l, s/(24*8192), d_{n,r}/sqrt(2 l^2 + H^2)] if r offloads to n,
    zeros otherwise.
    """
    l, h = cfg.area_size, cfg.altitude
    d_max = math.sqrt(2 * l * l + h * h)
    sp, up = td["sensor", "position"], td["uav", "position"]
    out = torch.zeros(td.batch_size[0], N, UAV_OBS)
    for b in range(td.batch_size[0]):
        for n in range(N):
            row = [up[b, n, 0] / l, up[b, n, 1] / l, td["uav", "frequency"][b, n] / 400.0]
            for r in range(R):
                if int(choice[b, r]) == n:
                    d = math.sqrt(float((up[b, n, 0] - sp[b, r, 0]) ** 2
                                        + (up[b, n, 1] - sp[b, r, 1]) ** 2) + h * h)
                    row += [1.0, td["sensor", "s_max"][b, r] / 600.0,
                            td["sensor", "f_max"][b, r] / 150.0, sp[b, r, 0] / l,
                            sp[b, r, 1] / l, td["sensor", "data_size"][b, r] / (24 * 8192),
                            d / d_max]
                else:
                    row += [0.0] * 7
            out[b, n] = torch.tensor([float(x) for x in row])
    return out
