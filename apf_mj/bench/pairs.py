"""A sweep's outputs: success rate and path ratio per pair of swept parameters, and the report.

``runs.csv``, ``runs.json`` and ``report.md`` as ``apf-mj bench`` writes them, the report with a
table per pair of swept parameters and method, and a heat map per pair (``plot`` extra).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TypedDict

import numpy as np

from apf_mj.bench import outputs
from apf_mj.bench.records import WALL_CLOCK
from apf_mj.bench.sweep import Grid, Plan


def pair_tables(records: Sequence[dict], grid: Grid, methods: Sequence[str]) -> list[dict]:
    """Success rate and mean path-length ratio per pair of swept parameters and method.

    Each cell aggregates every run with those two values (all worlds, seeds and values of the
    other parameters). With one swept parameter, its values alone make the table.

    Returns:
        One table per (pair, method): ``rows``/``columns`` (parameter names), their values, and
        ``success``/``path_ratio``/``runs`` matrices (``None`` where no run reached the goal).
    """
    values = dict(grid.axes)
    tables: list[dict] = []
    for row, column in grid.pairs():
        for method in methods:
            mine = [r for r in records if r["method"] == method]
            cols = values[column] if column else (None,)
            success, ratio, count = [], [], []
            for a in values[row]:
                s_row, r_row, n_row = [], [], []
                for b in cols:
                    cell = [r for r in mine if r[row] == a and (column is None or r[column] == b)]
                    reached = [r["path_ratio"] for r in cell
                               if r["reached"] and r["path_ratio"] is not None]
                    n_row.append(len(cell))
                    s_row.append(sum(r["reached"] for r in cell) / len(cell) if cell else None)
                    r_row.append(float(np.mean(reached)) if reached else None)
                success.append(s_row)
                ratio.append(r_row)
                count.append(n_row)
            tables.append({"method": method, "rows": row, "columns": column,
                           "row_values": list(values[row]),
                           "column_values": list(cols) if column else [],
                           "success": success, "path_ratio": ratio, "runs": count})
    return tables


def tables_markdown(tables: Sequence[dict]) -> list[str]:
    """The pair tables as Markdown: success rate and mean path ratio in each cell."""
    lines = ["## Success rate and mean path-length ratio per parameter pair", "",
             "Each cell: share of runs that reached the goal / mean ratio of their path to the "
             "shortest collision-free path, over every world, seed and value of the other "
             "parameters.", ""]
    for t in tables:
        column = t["columns"]
        heads = [f"{column}={v:g}" for v in t["column_values"]] if column else ["all"]
        lines += [f"### {t['method']}: {t['rows']}" + (f" x {column}" if column else ""), "",
                  f"| {t['rows']} | " + " | ".join(heads) + " |",
                  "| --- |" + " --- |" * len(heads)]
        for a, s_row, r_row in zip(t["row_values"], t["success"], t["path_ratio"], strict=True):
            cells = ["-" if s is None else f"{100 * s:.0f} % / " + ("-" if r is None else
                                                                   f"{r:.2f}")
                     for s, r in zip(s_row, r_row, strict=True)]
            lines.append(f"| {a:g} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


class SweepOutputs(TypedDict):
    """What :func:`write_outputs` gives back."""

    summary: dict[str, dict]
    pairs: list[dict]


def write_outputs(out: Path, plan: Plan, records: Sequence[dict], meta: dict,
                  plots_wanted: bool) -> SweepOutputs:
    """``runs.csv``, ``runs.json``, ``report.md`` and a heat map per pair (``plot`` extra).

    Returns:
        The per-method summary and the pair tables.
    """
    from apf_mj.bench import plots, report

    methods = list(plan.methods)
    summary = outputs.summarise(records, methods)
    tables = pair_tables(records, plan.grid, methods)
    fields = ["run_id", *plan.grid.names, "seed",
              *[f for f in outputs.RUN_FIELDS if f not in WALL_CLOCK]]
    if plan.record:
        fields.append("recording")
    report.write_tables(out, records, {"methods": summary, "pairs": tables}, meta, fields)
    pictures: dict[str, str] = {}
    if plots_wanted and plots.available():
        for row, column in plan.grid.pairs():
            file = f"heatmap_{row}_{column}.png" if column else f"heatmap_{row}.png"
            mine = [t for t in tables if t["rows"] == row and t["columns"] == column]
            plots.plot_heatmaps(mine, out / file)
            pictures[f"{row} x {column}" if column else row] = file
    text = report.markdown(records, summary, meta, methods, pictures,
                           columns=plan.grid.names)
    head, _, tail = text.partition("## Runs that did not reach the goal")
    report.save(out / "report.md", head + "\n".join(tables_markdown(tables)) + "\n"
                + "## Runs that did not reach the goal" + tail)
    return {"summary": summary, "pairs": tables}
