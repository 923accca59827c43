"""Updaters: when and in which order the losses' terms step which optimizers."""
from itdt_rl.updaters.base import ActorCriticUpdater
from itdt_rl.updaters.on_policy import OnPolicyUpdater, SequentialPPOUpdater, SimultaneousPPOUpdater
from itdt_rl.updaters.protocol import Updater
from itdt_rl.updaters.sequential import SequentialUpdater
from itdt_rl.updaters.simultaneous import SimultaneousUpdater
from itdt_rl.updaters.units import Unit, make_units, union_mask

#: The library's updaters by short name: the options of the config group ``algo/updater``.
UPDATERS = {"sequential": SequentialUpdater, "simultaneous": SimultaneousUpdater,
            "sequential_ppo": SequentialPPOUpdater, "simultaneous_ppo": SimultaneousPPOUpdater}

__all__ = [
    "UPDATERS",
    "ActorCriticUpdater",
    "OnPolicyUpdater",
    "SequentialPPOUpdater",
    "SequentialUpdater",
    "SimultaneousPPOUpdater",
    "SimultaneousUpdater",
    "Unit",
    "Updater",
    "make_units",
    "union_mask",
]
