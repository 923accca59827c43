"""CSV scalar logs: TorchRL's :class:`~torchrl.record.loggers.CSVLogger` layout.

A run writes ``<run_dir>/csv/scalars/<name>.csv`` with one ``step,value`` row per
iteration (step = iteration index, from 1). On resume the rows past the checkpoint are
dropped first, so an interrupted and resumed run has exactly the rows of an
uninterrupted one.
"""
from __future__ import annotations

from pathlib import Path

from torchrl.record.loggers import CSVLogger

LOG_NAME = "csv"


def scalar_dir(run_dir: Path | str) -> Path:
    """Where a run's scalar CSVs live.

    Examples:
        >>> scalar_dir("outputs/run").as_posix()
        'outputs/run/csv/scalars'
    """
    return Path(run_dir) / LOG_NAME / "scalars"


def make_logger(run_dir: Path | str) -> CSVLogger:
    """TorchRL's CSV logger writing into ``run_dir`` (see :func:`read_scalars`).

    Examples:
        >>> import tempfile
        >>> make_logger(tempfile.mkdtemp()).exp_name
        'csv'
    """
    return CSVLogger(exp_name=LOG_NAME, log_dir=str(run_dir))


def truncate_scalars(run_dir: Path | str, last_step: int) -> None:
    """Drops every row whose step exceeds ``last_step`` from a run's scalar CSVs.

    Examples:
        >>> import tempfile
        >>> d = tempfile.mkdtemp(); logger = make_logger(d)
        >>> for step in (1, 2, 3): logger.log_scalar("return", float(step), step=step)
        >>> truncate_scalars(d, 2); read_scalars(d)["return"]
        ([1, 2], [1.0, 2.0])
    """
    for path in scalar_dir(run_dir).glob("**/*.csv"):
        rows = [r for r in path.read_text().splitlines() if r and int(r.split(",")[0]) <= last_step]
        path.write_text("".join(f"{r}\n" for r in rows))


def read_scalars(run_dir: Path | str) -> dict[str, tuple[list[int], list[float]]]:
    """Every scalar of a run: name -> (steps, values).

    Examples:
        >>> import tempfile
        >>> d = tempfile.mkdtemp()
        >>> logger = make_logger(d)
        >>> logger.log_scalar("return", 1.5, step=1); logger.log_scalar("return", 2.0, step=2)
        >>> read_scalars(d)["return"]
        ([1, 2], [1.5, 2.0])
    """
    out = {}
    root = scalar_dir(run_dir)
    for path in sorted(root.glob("**/*.csv")):
        steps, values = [], []
        for row in path.read_text().splitlines():
            if row:
                step, value = row.split(",")
                steps.append(int(step))
                values.append(float(value))
        out[str(path.relative_to(root).with_suffix(""))] = (steps, values)
    return out
