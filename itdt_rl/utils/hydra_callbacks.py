"""Hydra callbacks of the apps (``hydra.callbacks`` in ``itdt_rl/conf/config.yaml``)."""
from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from hydra.types import RunMode

logger = logging.getLogger(__name__)
FAILED_JOBS = "failed_jobs.txt"


class ReportFailedJobs(Callback):
    """Reports every failed job of a multirun with its overrides, as it ends.

    Hydra runs every job of a sweep, then raises the first failure alone; with this
    callback each failed job says on stderr which overrides it had and why it failed,
    and adds a line to ``<sweep dir>/failed_jobs.txt``, so a sweep with several diverged
    jobs names them all.

    Examples:
        >>> callback = ReportFailedJobs()
        >>> callback.line(3, ["seed=1", "algo.updater.critic_lr=1e+30"], ValueError("nan"))
        "job 3 failed, overrides ['seed=1', 'algo.updater.critic_lr=1e+30']: ValueError: nan"
    """

    @staticmethod
    def line(num: Any, overrides: list[str], error: BaseException) -> str:
        return f"job {num} failed, overrides {overrides}: {type(error).__name__}: {error}"

    def on_job_end(self, config, job_return: JobReturn, **kwargs: Any) -> None:
        if job_return.status != JobStatus.FAILED:
            return
        hydra = HydraConfig.get()
        if hydra.mode != RunMode.MULTIRUN:
            return
        line = self.line(hydra.job.num, list(job_return.overrides or []), job_return._return_value)
        print(line, file=sys.stderr, flush=True)
        with (Path(hydra.sweep.dir) / FAILED_JOBS).open("a") as out:
            out.write(line + "\n")
