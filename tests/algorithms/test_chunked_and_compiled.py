"""The two cost levers that must not change what a network computes: the sensor actor's
chunked pair path (recomputed in the backward pass) and the compiled no-gradient forwards. Each is
held against the plain computation on the same weights and inputs, value and gradient,
to float tolerance (the slices and fused kernels sum in another order)."""
from __future__ import annotations

import copy

import pytest
import torch

from itdt_rl.assembly import AlgoConfig, build_algorithm
from itdt_rl.envs import ITDTConfig, ITDTEnv
from itdt_rl.modules import ModelConfig, actor_network
from itdt_rl.modules.chunked import chunked
from itdt_rl.modules.set_actors import PerUAVScoreActor
from itdt_rl.utils.compiled import compile_inference

ENV = ITDTConfig(num_uavs=3, num_sensors=7)
TOL = dict(rtol=1e-5, atol=1e-6)


def _batch(size: int = 10):
    env = ITDTEnv(ENV, batch_size=[size], seed=3)
    return env.rand_step(env.reset())


def _grads(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    return {k: p.grad.clone() for k, p in module.named_parameters() if p.grad is not None}


def test_chunked_gives_the_plain_value_and_gradient_of_a_batched_function():
    torch.manual_seed(0)
    w = torch.randn(4, 6, requires_grad=True)
    x = torch.randn(9, 3, 4, requires_grad=True)
    bias = torch.randn(1, 3, 6)  # broadcast along the batch: passed whole to each slice

    def f(x, b):
        return torch.tanh(x @ w + b), (x ** 2).sum(-1)

    plain = f(x, bias)
    (plain[0].sum() + plain[1].sum()).backward()
    expected = (w.grad.clone(), x.grad.clone())
    w.grad = x.grad = None
    out = chunked(f, x, bias, chunks=4)  # slices of 2, 2, 3, 2 (linspace bounds)
    (out[0].sum() + out[1].sum()).backward()
    for a, b in zip(out, plain):
        torch.testing.assert_close(a, b, **TOL)
    torch.testing.assert_close(w.grad, expected[0], **TOL)
    torch.testing.assert_close(x.grad, expected[1], **TOL)


@pytest.mark.parametrize("bad", [0, -2, 1.5, True])
def test_chunked_refuses_a_bad_chunk_count_by_name(bad):
    with pytest.raises(ValueError, match=f"chunks must be a positive integer, got {bad!r}"):
        chunked(torch.relu, torch.zeros(4, 2), chunks=bad)


def test_chunked_refuses_inputs_of_different_batch_sizes():
    with pytest.raises(ValueError, match=r"share their leading size.*\(4, 2\), \(3, 2\)"):
        chunked(torch.add, torch.zeros(4, 2), torch.zeros(3, 2), chunks=2)


def test_the_chunked_sensor_actor_equals_the_plain_one_in_value_and_gradient():
    torch.manual_seed(1)
    plain = PerUAVScoreActor(ENV.num_uavs, 4, num_cells=[16, 8], activation_class=torch.nn.ReLU,
                             distance_prior=2.0)
    sliced = copy.deepcopy(plain)
    sliced.pair_chunks = 3
    obs = _batch()["sensor", "observation"]  # [10, 7, 5 + 4 * 3]
    a, b = plain(obs), sliced(obs)
    torch.testing.assert_close(b, a, **TOL)
    weights = torch.randn_like(a)  # a loss that weighs every score differently
    (a * weights).sum().backward()
    (b * weights).sum().backward()
    expected, got = _grads(plain), _grads(sliced)
    assert set(got) == set(expected) and "distance_weight" in got
    for name in expected:
        torch.testing.assert_close(got[name], expected[name], **TOL, msg=name)


def test_a_chunked_algorithm_makes_the_plain_update():
    """The default algorithm with its sensor actor's pair path chunked (through the
    loss's functional parameters and the critic's gradient to the scores): the critic's
    loss, the sensors' actor loss and every gradient they give equal the plain one's.
    (The pooled critic needs no chunks: its differentiated paths hold R pairs per batch
    entry, its R x N pairs are built without a graph.)"""
    td = _batch(12)
    results = []
    for chunks in (1, 3):
        torch.manual_seed(0)
        algo = build_algorithm(ENV, ModelConfig(), AlgoConfig())
        actor_network(algo.policy.sensor_actor, "sensor").body.pair_chunks = chunks
        torch.manual_seed(1)  # the target smoothing noise
        critic_loss, _ = algo.loss.value_loss(td.clone())
        sensors = {"sensor": torch.ones(ENV.num_sensors, dtype=torch.bool),
                   "uav": torch.zeros(ENV.num_uavs, dtype=torch.bool)}
        actor_loss, _ = algo.loss.actor_loss(td.clone(), live=sensors)
        (critic_loss + actor_loss).backward()
        grads = {k: p.grad.clone() for k, p in algo.loss.named_parameters() if p.grad is not None}
        results.append((critic_loss.detach(), actor_loss.detach(), grads))
    (c_a, a_a, g_a), (c_b, a_b, g_b) = results
    torch.testing.assert_close(c_b, c_a, **TOL)
    torch.testing.assert_close(a_b, a_a, **TOL)
    assert set(g_b) == set(g_a) and any("sensor" in k for k in g_a)
    for name in g_a:
        torch.testing.assert_close(g_b[name], g_a[name], **TOL, msg=name)


def test_a_compiled_network_runs_compiled_without_gradient_and_eager_with_it():
    torch.manual_seed(3)
    net = PerUAVScoreActor(ENV.num_uavs, 4, num_cells=[8], activation_class=torch.nn.ReLU,
                           distance_prior=0.0)
    obs = _batch()["sensor", "observation"]
    eager = copy.deepcopy(net)
    compile_inference(net)
    with torch.no_grad():
        torch.testing.assert_close(net(obs), eager(obs), **TOL)
    assert net.__dict__["_compiled_for"] == id(net)  # the no-grad call went compiled
    out = net(obs)  # the weights need a gradient: the eager forward, with a graph
    assert out.grad_fn is not None
    copied = copy.deepcopy(net)  # a copy compiles for itself, with its own weights
    with torch.no_grad():
        copied.out.bias.add_(1.0)
        torch.testing.assert_close(copied(obs), eager(obs) + 1.0, **TOL)
        torch.testing.assert_close(net(obs), eager(obs), **TOL)
    assert list(dict(net.named_parameters())) == list(dict(eager.named_parameters()))
