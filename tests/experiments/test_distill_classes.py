"""benchmarks/distill.py builds its classes as a run does: ``--classes`` are the options of
``model.sensor_actor``, an unknown one is refused naming it, and a short fit keeps its
record's fields."""
from __future__ import annotations

import pytest

from itdt_rl.envs import ITDTConfig
from itdt_rl.modules import actor_network
from itdt_rl.modules.builders import NETWORKS
from itdt_rl.modules.coordinated_sensors import TwoRoundScoreActor
from itdt_rl.training.behaviour_cloning import reference_rollouts
from tests.loading import ROOT, load_script

distill = load_script(ROOT / "benchmarks" / "distill.py")
SMALL = ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4)


def test_the_classes_are_the_sensor_actors_options_and_follow_them(monkeypatch):
    assert distill._arguments([]).classes == [
        "two_round", "attention", "sequential", "per_uav", "mlp"] == list(NETWORKS["sensor_actor"])
    # a class added to the config is one of --classes with nothing else to change
    monkeypatch.setitem(NETWORKS["sensor_actor"], "mine", NETWORKS["sensor_actor"]["per_uav"])
    assert distill._arguments(["--classes", "mine", "sequential"]).classes == ["mine",
                                                                              "sequential"]


@pytest.mark.parametrize("argv, named", [
    (["--classes", "auction"], "invalid choice: 'auction'"),
    (["--arguments", '{"auction": {"rounds": 3}}'], "unknown classes ['auction']"),
    (["--patience", "0"], "--patience must be a positive integer, got 0"),
])
def test_unknown_classes_and_bad_numbers_are_refused_naming_them(argv, named, capsys):
    with pytest.raises(SystemExit):
        distill._arguments(argv)
    assert named in capsys.readouterr().err


def test_a_class_is_built_by_the_model_config_with_its_own_arguments():
    policy = distill.distillable_policy("two_round", SMALL, 0, rounds=3)
    body = actor_network(policy.sensor_actor, "sensor").body
    assert isinstance(body, TwoRoundScoreActor) and len(body.price) == 2  # rounds - 1
    with pytest.raises(ValueError, match="model.sensor_actor must be one of .*'auction'"):
        distill.distillable_policy("auction", SMALL, 0)
    with pytest.raises(ValueError, match="model.sensor_actor.rounds is not an argument"):
        distill.distillable_policy("attention", SMALL, 0, rounds=3)


def test_a_short_fit_keeps_the_best_validation_and_says_when():
    data = reference_rollouts("greedy", SMALL, 32, num_envs=4, seed=0)
    policy = distill.distillable_policy("sequential", SMALL, 0)
    record = distill.distil(policy, data, SMALL, max_steps=20, eval_every=10, patience=2)
    assert set(record) == {"validation_utility", "best_step", "steps", "fit_s"}
    assert record["steps"] == 20 and record["best_step"] in (0, 10, 20)
    # the policy is left at its best: its validation utility is the record's
    assert distill.validation_utility(policy, SMALL) == pytest.approx(
        record["validation_utility"], abs=1e-6)
