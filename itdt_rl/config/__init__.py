"""Config reading: the parts named by ``_target_`` (or a short alias) and their checks
(:mod:`itdt_rl.config.parts`), and the defaults Hydra composes (:mod:`itdt_rl.config.store`)."""
from itdt_rl.config.parts import (
    ALIASES,
    DEFAULT_ALIAS,
    PARTS,
    REWARD_KEYS,
    TARGET,
    PartKind,
    TargetConfig,
    build_part,
    check_arguments,
    is_target,
    locate,
    resolve_alias,
    signature_defaults,
    target_config,
)

__all__ = [
    "ALIASES",
    "DEFAULT_ALIAS",
    "PARTS",
    "REWARD_KEYS",
    "TARGET",
    "PartKind",
    "TargetConfig",
    "build_part",
    "check_arguments",
    "is_target",
    "locate",
    "resolve_alias",
    "signature_defaults",
    "target_config",
]
