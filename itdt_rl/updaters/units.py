"""Update units: a whole group, or a single agent of a group (HARL's way)."""
from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import torch


@dataclass(frozen=True)
class Unit:
    """A set of agents whose actors are updated together: a group, or one of its agents.

    Examples:
        >>> Unit("uav", 1).mask({"sensor": 2, "uav": 3})
        {'sensor': tensor([False, False]), 'uav': tensor([False,  True, False])}
    """

    group: str
    agent: int | None = None

    def mask(self, n_agents: Mapping[str, int]) -> dict[str, torch.Tensor]:
        """Per group, a bool mask over its agents: True for the agents of this unit."""
        out = {g: torch.zeros(n, dtype=torch.bool) for g, n in n_agents.items()}
        if self.agent is None:
            out[self.group][:] = True
        else:
            out[self.group][self.agent] = True
        return out

    def __str__(self) -> str:
        return self.group if self.agent is None else f"{self.group}[{self.agent}]"


def make_units(
    n_agents: Mapping[str, int],
    *,
    kind: Literal["group", "agent"] = "group",
    order: Sequence[str] = ("sensor", "uav"),
) -> list[Unit]:
    """The units of one actor-update round, in ``order`` of groups.

    Examples:
        >>> [str(u) for u in make_units({"sensor": 2, "uav": 1}, kind="agent", order=["uav", "sensor"])]
        ['uav[0]', 'sensor[0]', 'sensor[1]']
        >>> make_units({"sensor": 2, "uav": 1}, order="sideways")
        Traceback (most recent call last):
        ...
        ValueError: order must be a list of groups, e.g. ['sensor', 'uav'], got 'sideways'
    """
    if isinstance(order, str):  # list("sideways") would be its letters
        raise ValueError(  # noqa: TRY004 (a config error)
            f"order must be a list of groups, e.g. ['sensor', 'uav'], got {order!r}")
    order = list(order)
    if sorted(order) != sorted(n_agents) or len(set(order)) != len(order):
        raise ValueError(f"order must name each of {sorted(n_agents)} once, got {order!r}")
    if kind == "group":
        return [Unit(g) for g in order]
    if kind == "agent":
        return [Unit(g, i) for g in order for i in range(n_agents[g])]
    raise ValueError(f"unit kind must be 'group' or 'agent', got {kind!r}")


def union_mask(units: Iterable[Unit], n_agents: Mapping[str, int]) -> dict[str, torch.Tensor]:
    """Per group, the agents covered by any of ``units``.

    Examples:
        >>> union_mask([Unit("sensor"), Unit("uav", 0)], {"sensor": 2, "uav": 2})
        {'sensor': tensor([True, True]), 'uav': tensor([ True, False])}
    """
    out = {g: torch.zeros(n, dtype=torch.bool) for g, n in n_agents.items()}
    for unit in units:
        for g, m in unit.mask(n_agents).items():
            out[g] |= m
    return out


def round_order(units: Sequence[Unit], shuffle: bool) -> list[Unit]:
    """The units of one update round: in their order, or shuffled with torch's RNG
    (HARL's default).

    Examples:
        >>> units = make_units({"sensor": 1, "uav": 1})
        >>> [str(u) for u in round_order(units, shuffle=False)]
        ['sensor', 'uav']
        >>> sorted(str(u) for u in round_order(units, shuffle=True))
        ['sensor', 'uav']
    """
    if not shuffle:
        return list(units)
    return [units[i] for i in torch.randperm(len(units)).tolist()]
