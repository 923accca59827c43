"""The command lines' handling of bad input: a value error ends a run with its message,
which names the key, instead of a traceback through the library."""
from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode

#: The errors that a bad value, an unknown name or a missing file raises before any work.
INPUT_ERRORS = (ValueError, FileNotFoundError, FileExistsError)


def short_errors(task: Callable[..., Any]) -> Callable[..., Any]:
    """Wraps a Hydra task function: an error of :data:`INPUT_ERRORS` in a single run prints
    the overrides and the message on stderr and exits with status 1. ``HYDRA_FULL_ERROR=1``
    keeps Hydra's full traceback, and a sweep's jobs keep Hydra's report of each failed job.

    Examples:
        >>> @short_errors
        ... def task(cfg):
        ...     raise ValueError("episodes must be a positive integer, got 0")
        >>> task(None)  # outside a Hydra app: raised as it is
        Traceback (most recent call last):
        ...
        ValueError: episodes must be a positive integer, got 0
    """
    @functools.wraps(task)
    def wrapper(cfg):
        try:
            return task(cfg)
        except INPUT_ERRORS as error:
            if (os.environ.get("HYDRA_FULL_ERROR") == "1" or not HydraConfig.initialized()
                    or HydraConfig.get().mode == RunMode.MULTIRUN):
                raise
            overrides = list(HydraConfig.get().overrides.task)
            print(f"Error executing job with overrides: {overrides}\n"
                  f"{type(error).__name__}: {error}\n"
                  "(set HYDRA_FULL_ERROR=1 for the traceback)", file=sys.stderr)
            sys.exit(1)
    return wrapper
