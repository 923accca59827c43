"""Markdown tables, as the benchmarks, the experiment scripts and the results page write them.

A table is a header line, an alignment line and one line per row; a script that prints
rows as they are measured writes :func:`markdown_header` first and then each
:func:`markdown_row`, one that has them all calls :func:`markdown_table`.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence

#: The alignment line's cell per alignment.
_ALIGN = {"left": "---", "right": "---:", "center": ":---:"}


def markdown_row(cells: Iterable[object]) -> str:
    """One table line: the cells as text, between pipes.

    Examples:
        >>> markdown_row(["SU-HATD3", 3, "+656"])
        '| SU-HATD3 | 3 | +656 |'
    """
    return "| " + " | ".join(str(c) for c in cells) + " |"


def markdown_header(names: Sequence[str], align: Sequence[str] | str = "left") -> str:
    """The header line and the alignment line (``align``: one of ``left``, ``right``,
    ``center`` for every column, or one per column).

    Raises:
        ValueError: an unknown alignment, or not one per column.

    Examples:
        >>> print(markdown_header(["B", "env-steps/s"], align=["left", "right"]))
        | B | env-steps/s |
        | --- | ---: |
        >>> markdown_header(["a"], align="middle")
        Traceback (most recent call last):
        ...
        ValueError: align must be one of ['center', 'left', 'right'] (one, or one per column), got 'middle'
    """
    aligns = [align] * len(names) if isinstance(align, str) else list(align)
    if len(aligns) != len(names) or any(a not in _ALIGN for a in aligns):
        raise ValueError(f"align must be one of {sorted(_ALIGN)} (one, or one per column), "
                         f"got {align!r}")
    return markdown_row(names) + "\n" + markdown_row(_ALIGN[a] for a in aligns)


def markdown_table(names: Sequence[str], rows: Iterable[Iterable[object]],
                   align: Sequence[str] | str = "left") -> str:
    """A whole table: :func:`markdown_header`, then one :func:`markdown_row` per row.

    Examples:
        >>> print(markdown_table(["a", "b"], [["1", "2"], [3, 4]]))
        | a | b |
        | --- | --- |
        | 1 | 2 |
        | 3 | 4 |
    """
    return "\n".join([markdown_header(names, align), *(markdown_row(r) for r in rows)])
