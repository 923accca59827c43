"""skrl's MAPPO (or IPPO) on the ITDT task, through skrl's PettingZoo wrapper.

Runs in the venv of ``benchmarks/peers/setup_peer.sh skrl``. skrl reads the parallel
form (:class:`~itdt_rl.envs.pettingzoo.ITDTParallelEnv`, two steps a slot, every agent
acting at each): the learner is skrl's own, as a user would set it up, with one policy
and one value network per agent (skrl's MAPPO keeps per-agent networks, memories and
optimizers), the value networks reading the env's global ``state()`` (MAPPO) or the
agent's observation (IPPO). The discount is ``--gamma`` per slot, so gamma^(1/2) per
step; rewards are scaled by ``--reward-scale`` (our trainer's 0.01). The actions of the
group that does not act at a step reach the loss as they are (the cost of the parallel
form, docs/pettingzoo.md). Frames are slots (two steps each); updates are gradient steps
of one agent's networks (``learning_epochs x mini_batches`` per rollout).

The wall-clock loop below is skrl's ``SequentialTrainer`` loop (pre_interaction, act,
step, record_transition, post_interaction) with the budget and our validations added.

    benchmarks/peers/setup_peer.sh skrl
    .venv-skrl/bin/python benchmarks/peers/run_skrl.py --minutes 27 --seed 0 --out outputs/peers/skrl/0
"""
from __future__ import annotations

import copy
import dataclasses

import skrl
import torch
from common import PeerRun, parse_args  # benchmarks/peers/ is the script's folder
from skrl.envs.wrappers.torch import wrap_env
from skrl.memories.torch import RandomMemory
from skrl.multi_agents.torch.ippo import IPPO, IPPO_CFG
from skrl.multi_agents.torch.mappo import MAPPO, MAPPO_CFG
from skrl.utils import set_seed
from skrl.utils.model_instantiators.torch import deterministic_model, gaussian_model

from itdt_rl.envs import ITDTConfig
from itdt_rl.envs.pettingzoo import ITDTParallelEnv

#: One step of skrl's loop is half a slot; skrl's counters are steps.
STEPS_PER_SLOT = 2
_BIG = 10**9  # skrl's "timesteps" (only its schedules read it: none here)


class PolicyActor:
    """The mean actions of skrl's per-agent policies, for the scoring loop."""

    def __init__(self, policies: dict) -> None:
        self.policies = policies

    @torch.no_grad()
    def __call__(self, env: ITDTParallelEnv, observations: dict) -> dict:
        out = {}
        for agent in env.agents:
            inputs = {"observations": torch.as_tensor(observations[agent]).unsqueeze(0),
                      "states": None}
            _, extra = self.policies[agent].act(inputs, role="policy")
            out[agent] = extra["mean_actions"][0].clamp(-1.0, 1.0).numpy()
        return out


def _extra(parser) -> None:
    parser.add_argument("--algo", choices=("mappo", "ippo"), default="mappo")
    parser.add_argument("--rollouts", type=int, default=400, help="steps per update (2 a slot)")
    parser.add_argument("--epochs", type=int, default=5)
    parser.add_argument("--mini-batches", type=int, default=4)
    parser.add_argument("--lr", type=float, default=3e-4)
    parser.add_argument("--gamma", type=float, default=0.99, help="per slot")
    parser.add_argument("--reward-scale", type=float, default=0.01)
    parser.add_argument("--hidden", type=int, nargs="+", default=[256, 256])


def build(args, env):
    """skrl's agent (MAPPO or IPPO) with a Gaussian policy and a value net per agent."""
    mappo = args.algo == "mappo"
    network = [{"name": "net", "input": "OBSERVATIONS", "layers": args.hidden,
                "activations": "tanh"}]
    value_net = [{**network[0], "input": "STATES" if mappo else "OBSERVATIONS"}]
    models, memories = {}, {}
    for uid in env.possible_agents:
        models[uid] = {
            "policy": gaussian_model(observation_space=env.observation_spaces[uid],
                                     action_space=env.action_spaces[uid], network=network,
                                     output="ACTIONS", initial_log_std=-0.5),
            "value": deterministic_model(observation_space=env.observation_spaces[uid],
                                         state_space=env.state_spaces[uid],
                                         action_space=env.action_spaces[uid], network=value_net,
                                         output="ONE"),
        }
        memories[uid] = RandomMemory(memory_size=args.rollouts, num_envs=1)
    cfg_cls, agent_cls = (MAPPO_CFG, MAPPO) if mappo else (IPPO_CFG, IPPO)
    scale = args.reward_scale
    cfg = cfg_cls(rollouts=args.rollouts, learning_epochs=args.epochs,
                  mini_batches=args.mini_batches, discount_factor=args.gamma ** (1 / STEPS_PER_SLOT),
                  learning_rate=args.lr, rewards_shaper=lambda r, *_: r * scale,
                  time_limit_bootstrap=True)
    # skrl 2.1.1's cfg.expand() refuses its own empty-dict defaults (the *_kwargs fields:
    # "Specified keys (set()) do not match possible agents"): give them per agent.
    for field in dataclasses.fields(cfg):
        if getattr(cfg, field.name) == {}:
            setattr(cfg, field.name, {uid: {} for uid in env.possible_agents})
    cfg.experiment.directory = str(args.out / "skrl")
    cfg.experiment.write_interval = 0
    cfg.experiment.checkpoint_interval = 0
    kwargs = {"state_spaces": env.state_spaces} if mappo else {}
    agent = agent_cls(possible_agents=env.possible_agents, models=models, memories=memories,
                      observation_spaces=env.observation_spaces, action_spaces=env.action_spaces,
                      device="cpu", cfg=cfg, **kwargs)
    agent.init()
    return agent


def main(argv=None) -> None:
    args = parse_args(__doc__.split("\n")[0], argv, extra=_extra)
    torch.set_num_threads(args.threads)
    set_seed(args.seed)
    settings = {"algorithm": f"{args.algo.upper()}, one policy and value net per agent",
                "rollouts_steps": args.rollouts, "learning_epochs": args.epochs,
                "mini_batches": args.mini_batches, "lr": args.lr, "gamma_per_slot": args.gamma,
                "reward_scale": args.reward_scale, "hidden": args.hidden,
                "activations": "tanh", "initial_log_std": -0.5}
    run = PeerRun(args, f"skrl-{args.algo}", skrl.__version__, settings)
    env = wrap_env(ITDTParallelEnv(ITDTConfig(num_uavs=args.num_uavs,
                                              num_sensors=args.num_sensors)),
                   wrapper="pettingzoo")
    agent = build(args, env)
    policies = lambda: {uid: agent.policies[uid] for uid in env.possible_agents}
    rounds = step = 0
    run.validate_if_due(PolicyActor(policies()), 0, 0, snapshot=lambda: copy.deepcopy(policies()))
    observations, _ = env.reset()
    states = env.state()
    agent.enable_training_mode(True)
    while not run.out_of_time():
        agent.pre_interaction(timestep=step, timesteps=_BIG)
        with torch.no_grad():
            actions, _ = agent.act(observations, states, timestep=step, timesteps=_BIG)
            nxt, rewards, terminated, truncated, infos = env.step(actions)
            next_states = env.state()
            agent.record_transition(observations=observations, states=states, actions=actions,
                                    rewards=rewards, next_observations=nxt,
                                    next_states=next_states, terminated=terminated,
                                    truncated=truncated, infos=infos, timestep=step,
                                    timesteps=_BIG)
        agent.post_interaction(timestep=step, timesteps=_BIG)
        step += 1
        if step % args.rollouts == 0:
            rounds += 1
        if any(t.any() for t in truncated.values()):
            observations, _ = env.reset()
            states = env.state()
            agent.enable_training_mode(False)
            run.validate_if_due(PolicyActor(policies()), step // STEPS_PER_SLOT,
                                rounds * args.epochs * args.mini_batches,
                                snapshot=lambda: copy.deepcopy(policies()))
            agent.enable_training_mode(True)
        else:
            observations, states = nxt, next_states
    agent.enable_training_mode(False)
    policy_file = run.out / "policy.pt"
    torch.save({uid: p.state_dict() for uid, p in policies().items()}, policy_file)
    best = PolicyActor(run.best[1]) if run.best else None
    run.finish(PolicyActor(policies()), step // STEPS_PER_SLOT,
               rounds * args.epochs * args.mini_batches, best_actor=best,
               extra={"steps": step, "policy": str(policy_file)})
    print(f"policy (per-agent policy state dicts) in {policy_file}")


if __name__ == "__main__":
    main()
