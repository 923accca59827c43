"""The coordinating sensor actors of :mod:`itdt_rl.modules.coordinated_sensors`.

The hand-worked cases set the networks to known functions: the per-sensor pair scores to
``s1_rn = -d_rn`` (score layer zero, distance weight -1), the coordination path to one
hidden unit that carries a count, so the expected scores follow from the class's
definition by hand. Every actor is built as a run builds it: ``model.sensor_actor`` names
the class, ``build_joint_policy`` builds it.
"""
from __future__ import annotations

import math

import pytest
import torch
from torch import nn

from itdt_rl.config import locate
from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.modules import JointPolicy, ModelConfig, actor_network, build_joint_policy
from itdt_rl.modules.builders import NETWORKS
from itdt_rl.modules.coordinated_sensors import SequentialScoreActor
from itdt_rl.modules.entities import SENSOR_OWN
from itdt_rl.modules.stochastic import make_stochastic_policy
from itdt_rl.objectives.behaviour import behaviour_losses
from itdt_rl.training.behaviour_cloning import clone_actors, reference_rollouts

N, R = 2, 3
CONFIG = ITDTConfig(num_uavs=N, num_sensors=R, episode_length=4)
OBS = CONFIG.sensor_obs_dim  # 5 own + 4 per UAV (x_n, y_n, f_n, d_n,r) = 13
COORDINATING = ("attention", "two_round", "sequential")
#: Every sensor actor class a run can name (``model.sensor_actor``'s options).
CLASSES = list(NETWORKS["sensor_actor"])


def _model(kind: str, **arguments) -> ModelConfig:
    """``model.sensor_actor=kind``, its factory's ``arguments`` set too."""
    model = ModelConfig(sensor_actor=kind)
    return model.with_arguments("sensor_actor", **arguments) if arguments else model


def _body(kind: str, config: ITDTConfig = CONFIG, **arguments) -> nn.Module:
    """The sensor actor body of class ``kind`` that the run's policy holds."""
    policy = build_joint_policy(config, _model(kind, **arguments))
    return actor_network(policy.sensor_actor, "sensor").body


def _randomized(kind: str, seed: int = 0, **arguments) -> nn.Module:
    """An actor of ``kind`` with every parameter random (the zero-initialized coordination
    layers too, so that they act)."""
    torch.manual_seed(seed)
    actor = _body(kind, num_cells=[8], **arguments)
    with torch.no_grad():
        for p in actor.parameters():
            p.copy_(0.5 * torch.randn_like(p))
    return actor


def _observation(distances: list[list[float]]) -> torch.Tensor:
    """One batch entry ``[1, R, OBS]`` of random features with the given d_n,r."""
    obs = torch.rand(1, len(distances), SENSOR_OWN + 4 * len(distances[0]))
    for r, row in enumerate(distances):
        for n, d in enumerate(row):
            obs[0, r, SENSOR_OWN + 4 * n + 3] = d
    return obs


def _minus_distance_pairs(actor: nn.Module) -> None:
    """The pair scores of ``actor`` set to ``s1_rn = -d_rn``."""
    with torch.no_grad():
        actor.pairs.out.weight.zero_()
        actor.pairs.out.bias.zero_()
        actor.pairs.distance_weight.fill_(-1.0)


def _swap_uavs(obs: torch.Tensor) -> torch.Tensor:
    """The observation with the blocks of UAVs 0 and 1 exchanged (N = 2)."""
    return torch.cat([obs[..., :SENSOR_OWN], obs[..., SENSOR_OWN + 4:], obs[..., SENSOR_OWN:SENSOR_OWN + 4]], -1)


def _with_uav_blocks_alike(obs: torch.Tensor) -> torch.Tensor:
    """The UAVs' own features (x_n, y_n, f_n) copied from sensor 0 to every sensor, as the
    environment writes them."""
    out = obs.clone()
    for n in range(N):
        block = slice(SENSOR_OWN + 4 * n, SENSOR_OWN + 4 * n + 3)
        out[..., block] = out[..., :1, block]
    return out


def test_the_coordinating_classes_are_options_of_the_sensor_actor():
    assert set(COORDINATING) < set(CLASSES) and CLASSES[0] == "two_round"  # the default


@pytest.mark.parametrize("kind", CLASSES)
def test_scores_have_the_per_sensor_actors_shape(kind):
    actor = _body(kind)
    assert actor(torch.rand(6, R, OBS)).shape == (6, R, N)
    assert actor(torch.rand(2, 4, R, OBS)).shape == (2, 4, R, N)  # any leading dims


@pytest.mark.parametrize("kind", COORDINATING)
def test_a_new_actor_scores_as_its_per_sensor_pairs(kind):
    """Every coordination path's last layer starts at zero."""
    torch.manual_seed(1)
    actor = _body(kind)
    obs = torch.rand(5, R, OBS)
    assert torch.allclose(actor(obs), actor.pairs(obs), atol=1e-6)


@pytest.mark.parametrize("kind", ("attention", "two_round"))
def test_equivariant_under_permutations_of_the_sensors(kind):
    actor = _randomized(kind)
    obs = _with_uav_blocks_alike(torch.rand(4, R, OBS))
    order = torch.tensor([2, 0, 1])
    assert torch.allclose(actor(obs[:, order]), actor(obs)[:, order], atol=1e-5)


@pytest.mark.parametrize("kind", COORDINATING)
def test_equivariant_under_permutations_of_the_uavs(kind):
    actor = _randomized(kind)
    obs = _with_uav_blocks_alike(torch.rand(4, R, OBS))
    assert torch.allclose(actor(_swap_uavs(obs)), actor(obs).flip(-1), atol=1e-5)


@pytest.mark.parametrize("kind", ("attention", "two_round"))
def test_a_sensors_scores_depend_on_the_other_sensors_observations(kind):
    actor = _randomized(kind)
    obs = _with_uav_blocks_alike(torch.rand(1, R, OBS))
    moved = obs.clone()
    moved[0, 2, :SENSOR_OWN] += 1.0  # sensor 2's own features only
    assert not torch.allclose(actor(moved)[0, 0], actor(obs)[0, 0], atol=1e-4)
    per_sensor = _body("per_uav")
    assert torch.allclose(per_sensor(moved)[0, 0], per_sensor(obs)[0, 0], atol=1e-7)  # it cannot


def test_attention_over_one_sensor_is_its_own_value():
    """With R = 1 the softmax over one key is 1: the block adds out_proj(v(LN x)), then
    the feed-forward, computed here by hand from the layers' weights."""
    torch.manual_seed(0)
    actor = _body("attention", ITDTConfig(num_uavs=2, num_sensors=1), num_cells=[8])
    with torch.no_grad():
        for p in actor.parameters():
            p.copy_(0.3 * torch.randn_like(p))
    obs = torch.rand(3, 1, OBS)
    hidden, lean = actor.pairs.pair_encoding(obs)
    block = actor.blocks[0]
    attention = block.attention
    width = attention.embed_dim
    w_v, b_v = attention.in_proj_weight[2 * width:], attention.in_proj_bias[2 * width:]
    x = actor.project(hidden)
    x = x + attention.out_proj(block.attention_norm(x) @ w_v.T + b_v)
    x = x + block.ff(block.ff_norm(x))
    expected = actor.pairs.out(hidden).squeeze(-1) + lean + actor.out(x).squeeze(-1)
    assert torch.allclose(actor(obs), expected, atol=1e-5)


def test_two_rounds_by_hand():
    """s1 = -d; requests p_r = softmax(s1_r); count_n = sum_r p_rn / (R/N); price_0 =
    count_n (one hidden unit); s2_rn = s1_rn - c price_n.

    Two sensors, both with d = (0, ln 3): p_r = (3/4, 1/4), R/N = 1, counts (3/2, 1/2).
    With c = 2: s2 = (0 - 3, -ln 3 - 1) = (-3, -2.0986): both now prefer UAV 1.
    """
    actor = _body("two_round", ITDTConfig(num_uavs=2, num_sensors=2), num_cells=[4],
                  distance_prior=1.0, price_features=2)
    _minus_distance_pairs(actor)
    with torch.no_grad():
        price = actor.price[0]  # MLP: Linear(3 + 1 + H, H), ReLU, Linear(H, P)
        first, last = price[0], price[-1]
        for layer in (first, last):
            layer.weight.zero_()
            layer.bias.zero_()
        first.weight[0, 3] = 1.0  # hidden 0 = relu(count_n)
        last.weight[0, 0] = 1.0  # price_0 = hidden 0
        rescore = actor.rescore[0].first  # FactorizedLinear([H, P], H)
        rescore.parts[0].weight.zero_()
        rescore.parts[0].bias.zero_()
        rescore.parts[1].weight.zero_()
        rescore.parts[1].weight[0, 0] = 1.0  # hidden 0 = relu(price_0)
        actor.rescore_out[0].weight.zero_()
        actor.rescore_out[0].weight[0, 0] = -2.0
        actor.rescore_out[0].bias.zero_()
    obs = _with_uav_blocks_alike(_observation([[0.0, math.log(3.0)]] * 2))
    expected = torch.tensor([[-3.0, -math.log(3.0) - 1.0]] * 2)
    assert torch.allclose(actor(obs)[0], expected, atol=1e-5)
    prices = actor.prices(obs)[0][0, :, 0]
    assert torch.allclose(prices, torch.tensor([1.5, 0.5]), atol=1e-6)


def _count_penalty_sequential(c: float) -> SequentialScoreActor:
    """s_rn = -d_rn - c k_n / (R/N), k_n the earlier sensors on UAV n."""
    actor = _body("sequential", num_cells=[4], distance_prior=1.0)
    _minus_distance_pairs(actor)
    with torch.no_grad():
        first = actor.update.first  # FactorizedLinear([H, 1 + H], H)
        first.parts[0].weight.zero_()
        first.parts[0].bias.zero_()
        first.parts[1].weight.zero_()
        first.parts[1].weight[0, 0] = 1.0  # hidden 0 = relu(k_n / (R/N))
        actor.update_out.weight.zero_()
        actor.update_out.weight[0, 0] = -c
        actor.update_out.bias.zero_()
    return actor


def test_sequential_by_hand():
    """Three sensors, every one at d = (1, 2); R/N = 3/2; c = 3:
    sensor 0: k = (0, 0), s = (-1, -2) -> UAV 0;
    sensor 1: k = (1, 0), s = (-1 - 3 / 1.5, -2) = (-3, -2) -> UAV 1;
    sensor 2: k = (1, 1), s = (-3, -2 - 2) = (-3, -4) -> UAV 0.
    """
    actor = _count_penalty_sequential(3.0)
    obs = _observation([[1.0, 2.0]] * 3)
    expected = torch.tensor([[-1.0, -2.0], [-3.0, -2.0], [-3.0, -4.0]])
    assert torch.allclose(actor(obs)[0], expected, atol=1e-5)


def test_sequential_choice_depends_on_earlier_choices_not_later_ones():
    actor = _count_penalty_sequential(3.0)
    obs = _observation([[1.0, 2.0]] * 3)
    base = actor(obs)[0]
    later = _observation([[1.0, 2.0], [1.0, 2.0], [5.0, 0.0]])  # sensor 2 moves
    assert torch.allclose(actor(later)[0, :2], base[:2], atol=1e-6)
    earlier = _observation([[5.0, 0.0], [1.0, 2.0], [1.0, 2.0]])  # sensor 0 now picks UAV 1
    # sensor 1: k = (0, 1), s = (-1, -2 - 2) = (-1, -4); sensor 2: k = (1, 1): (-3, -4)
    expected = torch.tensor([[-1.0, -4.0], [-3.0, -4.0]])
    assert torch.allclose(actor(earlier)[0, 1:], expected, atol=1e-5)
    random_actor = _randomized("sequential")  # and with every weight random
    obs = torch.rand(4, R, OBS)
    moved = obs.clone()
    moved[:, 2] = torch.rand(4, OBS)
    assert torch.allclose(random_actor(moved)[:, :2], random_actor(obs)[:, :2], atol=1e-6)


def _policy(kind: str, seed: int = 0, **arguments) -> JointPolicy:
    torch.manual_seed(seed)
    return build_joint_policy(CONFIG, _model(kind, num_cells=[16], **arguments))


@pytest.mark.parametrize("kind", COORDINATING)
def test_usable_as_deterministic_and_stochastic_actor(kind):
    policy = _policy(kind)
    td = ITDTEnv(CONFIG, batch_size=[4], seed=0).reset()
    out = policy(td.clone())
    action = out["sensor", "action"]
    assert action.shape == (4, R, N)
    assert torch.equal((action == 1.0).sum(-1), torch.ones(4, R, dtype=torch.long))  # one-hots
    sampled = make_stochastic_policy(policy)(td.clone())
    assert sampled["sensor", "action"].shape == (4, R, N)
    assert sampled["sensor", "log_prob"].shape == (4, R)
    assert bool((sampled["sensor", "log_prob"] <= 0).all())


@pytest.mark.parametrize("kind", COORDINATING)
def test_a_tiny_seeded_distillation_lowers_the_cloning_loss(kind):
    """Without the distance prior a new actor scores the UAVs about alike: its
    cross-entropy to the greedy reference's choices starts near ln 2 = 0.69."""
    data = reference_rollouts("greedy", CONFIG, 64, num_envs=4, seed=0)
    policy = _policy(kind, distance_prior=0.0)
    before = behaviour_losses(policy, data, ["sensor"])["sensor"].item()
    clone_actors(policy, data, steps=300, batch_size=32, seed=0)
    after = behaviour_losses(policy, data, ["sensor"])["sensor"].item()
    assert 0.5 < before < 0.9
    assert after < 0.6 * before


@pytest.mark.parametrize("kind, arguments, message", [
    ("auction", {}, "model.sensor_actor must be one of .*, got 'auction'"),
    ("attention", {"rounds": 2}, ("model.sensor_actor.rounds is not an argument of "
                                  "itdt_rl.modules.coordinated_sensors.attention_score_actor")),
    ("attention", {"heads": 3}, "heads must divide the attention width 16, got 3"),
    ("attention", {"layers": 0}, "layers must be an integer >= 1, got 0"),
    ("two_round", {"rounds": 1}, "rounds must be an integer >= 2, got 1"),
    ("two_round", {"price_features": 0}, "price_features must be an integer >= 1, got 0"),
])
def test_bad_arguments_are_refused(kind, arguments, message):
    with pytest.raises(ValueError, match=message):
        _body(kind, **arguments)


def test_bad_group_and_observations_are_refused():
    from itdt_rl.modules.coordinated_sensors import attention_score_actor
    with pytest.raises(ValueError, match="attention_score_actor is a sensor actor, got group 'uav'"):
        attention_score_actor(CONFIG, "uav")
    for kind in COORDINATING:
        actor = _body(kind)
        with pytest.raises(ValueError, match=r"\[\*B, R, obs\]; got shape \[13\]"):
            actor(torch.rand(OBS))
        with pytest.raises(ValueError, match="observation of length 12 does not hold"):
            actor(torch.rand(4, R, OBS - 1))


@pytest.mark.parametrize("kind", CLASSES)
def test_each_short_name_is_its_factorys_dotted_path(kind):
    """What ``model.sensor_actor._target_`` names builds the class of the short name."""
    path = ModelConfig(sensor_actor=kind).part("sensor_actor")._target_
    factory = locate(path, "model.sensor_actor._target_")
    by_target = actor_network(build_joint_policy(CONFIG, ModelConfig(
        sensor_actor={"_target_": path})).sensor_actor, "sensor").body
    assert type(factory(CONFIG, "sensor")) is type(by_target) is type(_body(kind))
