"""Updaters: when and in which order the losses' terms step which optimizers."""
from itdt_rl.updaters.base import ActorCriticUpdater
from itdt_rl.updaters.sequential import SequentialUpdater
from itdt_rl.updaters.simultaneous import SimultaneousUpdater
from itdt_rl.updaters.units import Unit, make_units, union_mask

UPDATERS = {"sequential": SequentialUpdater, "simultaneous": SimultaneousUpdater}

__all__ = [
    "UPDATERS",
    "ActorCriticUpdater",
    "SequentialUpdater",
    "SimultaneousUpdater",
    "Unit",
    "make_units",
    "union_mask",
]
