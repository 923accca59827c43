"""Suite-wide settings.

The parts' defaults are registered in Hydra's ConfigStore, for the tests that compose
``itdt_rl/conf/`` themselves (the apps register them on import: ``itdt_rl.registry``).

``ITDT_TEST_THREADS=N`` runs the suite with torch at ``N`` intra-op threads (each run of
the trainer still sets its own ``train.threads``). A float comparison that holds at one
thread count only (a bitwise equality of values that BLAS summed in another order) then
fails here instead of on a user's machine::

    ITDT_TEST_THREADS=1 python -m pytest -n 2 --dist loadfile -q
    ITDT_TEST_THREADS=2 python -m pytest -n 2 --dist loadfile -q
"""
from __future__ import annotations

import os

import torch

from itdt_rl.registry import register

register()


def pytest_configure(config) -> None:
    threads = os.environ.get("ITDT_TEST_THREADS")
    if threads:
        torch.set_num_threads(int(threads))
