"""Config reading: parts named by ``_target_``, their configs generated from their
signatures (hydra-zen) and built with errors that name the key (:mod:`itdt_rl.config.parts`)."""
from itdt_rl.config.parts import (
    TARGET,
    arguments,
    build_part,
    is_target,
    locate,
    part_node,
    read_part,
)

__all__ = ["TARGET", "arguments", "build_part", "is_target", "locate", "part_node", "read_part"]
