"""UAV trajectories over the sensor map, like the paper's Fig. 10.

Sensors are dots, each UAV's path a line through its positions at the start of every
slot and after the last one; the start is marked with text, the end with a red star. The
area is drawn from 0 to l with axes in metres. Drawn with matplotlib's object API and
the Agg canvas (no pyplot, no global backend state), so it works headless.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from tensordict import TensorDictBase

logger = logging.getLogger(__name__)


def rollout_trajectories(rollout: TensorDictBase, episode: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The sensor positions ``[R, 2]`` and UAV path ``[T + 1, N, 2]`` of one episode.

    Args:
        rollout: a rollout ``[B, T]`` of whole episodes (``env.rollout``).
        episode: the index b of the episode in the batch.

    Examples:
        >>> from itdt_rl.envs import ITDTConfig, ITDTEnv
        >>> env = ITDTEnv(ITDTConfig(num_uavs=2, num_sensors=3, episode_length=4),
        ...               batch_size=[2], seed=0)
        >>> sensors, path = rollout_trajectories(env.rollout(4))
        >>> sensors.shape, path.shape
        ((3, 2), (5, 2, 2))
    """
    ep = rollout[episode]
    starts = ep.get(("uav", "position"))  # [T, N, 2], the start of each slot
    last = ep.get(("next", "uav", "position"))[-1:]  # after the last slot
    path = np.concatenate([starts.detach().cpu().numpy(), last.detach().cpu().numpy()])
    sensors = ep.get(("sensor", "position"))[0].detach().cpu().numpy()
    return sensors, path


def policy_label(policy: str, checkpoint: Path | str | None = None) -> str:
    """The name of a policy in a figure: a baseline's name, else its run directory's name.

    A checkpoint under ``<run>/checkpoints/`` is named after ``<run>``, any other file
    (an exported policy) after its stem; an empty name falls back to ``"policy"``.

    Examples:
        >>> policy_label("greedy")
        'greedy'
        >>> policy_label("outputs/matd3/run7", "outputs/matd3/run7/checkpoints/last.pt")
        'run7'
        >>> policy_label("/checkpoints", "/checkpoints/last.pt")
        'policy'
    """
    if checkpoint is None:
        return str(policy).strip() or "policy"
    file = Path(checkpoint).expanduser().absolute()
    name = file.parent.parent.name if file.parent.name == "checkpoints" else file.stem
    return name or "policy"


def _titled(title: str | None, default: str) -> str:
    """``title``, with ``"policy"`` for an empty name before its first colon.

    Examples:
        >>> _titled(": episode 0 (N=5, R=40)", "")
        'policy: episode 0 (N=5, R=40)'
    """
    if not title:
        return default
    return f"policy{title.lstrip()}" if title.lstrip().startswith(":") else title


def plot_trajectories(sensor_position, uav_path, area_size: float, path: Path | str | None = None,
                      *, title: str | None = None, dpi: int = 150) -> Figure:
    """Draws UAV paths over the sensor map (Fig. 10); saves a PNG if ``path`` is given.

    Args:
        sensor_position: ``[R, 2]`` sensor positions (m).
        uav_path: ``[T + 1, N, 2]`` UAV positions (m), in time order.
        area_size: l, the side of the square area (m).
        path: where to save the figure (PNG), or None.

    Keyword Args:
        title: the figure's title (an empty name before its colon reads ``"policy"``; see
            :func:`policy_label`).
        dpi: resolution of the saved PNG.

    Returns:
        The matplotlib figure.

    Examples:
        >>> fig = plot_trajectories(np.array([[100.0, 200.0]]),
        ...                         np.array([[[0.0, 0.0]], [[80.0, 150.0]]]), 1000.0)
        >>> fig.axes[0].get_xlabel(), [float(v) for v in fig.axes[0].get_xlim()]
        ('x (m)', [0.0, 1000.0])
    """
    sensors = np.asarray(sensor_position, dtype=float).reshape(-1, 2)
    uavs = np.asarray(uav_path, dtype=float)
    if uavs.ndim != 3 or uavs.shape[-1] != 2:
        raise ValueError(f"uav_path must be [T + 1, N, 2], got shape {uavs.shape}")
    fig = Figure(figsize=(7.8, 6.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.scatter(sensors[:, 0], sensors[:, 1], s=14, c="tab:gray", label="roadside sensors",
               zorder=2)
    colors = [f"C{i % 10}" for i in range(uavs.shape[1])]
    for n, color in enumerate(colors):
        xy = uavs[:, n]
        ax.plot(xy[:, 0], xy[:, 1], "-o", color=color, markersize=2.5, linewidth=1.2,
                label=f"UAV {n + 1}", zorder=3)
        right, top = xy[0] > 0.5 * float(area_size)  # write the label toward the centre
        ax.annotate(f"UAV {n + 1} start", xy[0], textcoords="offset points",
                    xytext=(-5 if right else 5, -11 if top else 5), ha="right" if right else "left",
                    fontsize="small", color=color, zorder=5)
        ax.plot(*xy[-1], marker="*", color="red", markersize=14, markeredgecolor="black",
                markeredgewidth=0.5, linestyle="none", zorder=4,
                label="end" if n == 0 else None)
    ax.set_xlim(0.0, float(area_size))
    ax.set_ylim(0.0, float(area_size))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda i: labels[i] == "end")  # "end" last
    ax.legend([handles[i] for i in order], [labels[i] for i in order], fontsize="small",
              loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    default = f"UAV trajectories (N={uavs.shape[1]}, R={len(sensors)})"
    ax.set_title(_titled(title, default), fontsize="medium")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=dpi)
        logger.info("trajectories written to %s", path)
    return fig
