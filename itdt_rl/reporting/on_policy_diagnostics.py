"""What the on-policy campaign's delivered policies do on the scoring episodes, beside
greedy's and the optimum's: the diagnostics table of the results page's on-policy section
(the goal's "what stands in the way")."""
from __future__ import annotations

from collections.abc import Sequence
from statistics import mean

from itdt_rl.reporting.constants import LABELS
from itdt_rl.utils.markdown import markdown_table

#: The scoring episodes' diagnostics that the campaign reads against the references'.
DIAGNOSTICS = ("fidelity", "delay", "penalty", "load_max", "nearest_share", "step_fraction")


def diagnostics(records: Sequence[dict]) -> dict[str, float | None]:
    """The mean over the records of each of :data:`DIAGNOSTICS` on the scoring episodes
    (None where a record's score lacks it).

    Examples:
        >>> runs = [{"score": {"delay_mean": 8.0}}, {"score": {"delay_mean": 10.0}}]
        >>> diagnostics(runs)["delay"], diagnostics(runs)["penalty"]
        (9.0, None)
    """
    out = {}
    for key in DIAGNOSTICS:
        values = [r["score"].get(f"{key}_mean") for r in records]
        out[key] = None if any(v is None for v in values) else mean(values)
    return out


def diagnostics_table(summary: dict) -> str:
    """Each learner's diagnostics on the scoring episodes (the mean over its seeds) beside
    greedy's and the optimum's: what a learner does differently from the optimum.

    Examples:
        >>> row = {"fidelity": 58.0, "delay": 10.9, "penalty": 63.5, "load_max": 12.9,
        ...        "nearest_share": 0.27, "step_fraction": 0.525}
        >>> s = {"learners": {"mappo": {"seeds": [0], "diagnostics": row}},
        ...      "references": {"optimum": dict(row, nearest_share=0.534)}}
        >>> print(diagnostics_table(s).splitlines()[3])
        | optimum (reference) |  | 58.00 | 10.90 | 63.5 | 12.9 | 0.534 | 0.525 |
    """
    header = ["learner", "seeds", "fidelity", "delay", "penalty", "most tasks on one UAV",
              "nearest share", "step fraction"]
    formats = {"fidelity": "{:.2f}", "delay": "{:.2f}", "penalty": "{:.1f}",
               "load_max": "{:.1f}", "nearest_share": "{:.3f}", "step_fraction": "{:.3f}"}

    def cells(values: dict) -> list[str]:
        return ["" if values.get(k) is None else formats[k].format(values[k])
                for k in DIAGNOSTICS]

    rows = [[LABELS.get(a, a), len(e["seeds"]), *cells(e["diagnostics"])]
            for a, e in summary["learners"].items()]
    rows += [[f"{p} (reference)", "", *cells(v)] for p, v in summary.get("references", {}).items()]
    return markdown_table(header, rows)
