"""Registers the parts' defaults in Hydra's ConfigStore, for the tests that compose
``conf/`` themselves (the apps register them on import: itdt_rl.config.store)."""
from itdt_rl.config.store import register

register()
