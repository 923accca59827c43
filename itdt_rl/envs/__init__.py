"""The ITDT environment: config, slot physics, observations and the batched EnvBase."""
from itdt_rl.envs.config import ITDTConfig
from itdt_rl.envs.itdt_env import REWARD_KEYS, ITDTEnv
from itdt_rl.envs.observation import UAVObservation, sensor_observation, uav_observation
from itdt_rl.envs.physics import SlotOutcome, evaluate_slot, move_uavs, offloading_decision

__all__ = [
    "REWARD_KEYS",
    "ITDTConfig",
    "ITDTEnv",
    "SlotOutcome",
    "UAVObservation",
    "evaluate_slot",
    "move_uavs",
    "offloading_decision",
    "sensor_observation",
    "uav_observation",
]
