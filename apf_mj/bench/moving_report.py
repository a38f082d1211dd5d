"""The bench report's section on worlds with movers: fault, and the social measures."""

from __future__ import annotations

import statistics
from collections.abc import Sequence


def _mean(values: Sequence[float]) -> str:
    return f"{statistics.fmean(values):.2f}" if values else "-"


def moving_markdown(records: Sequence[dict], methods: Sequence[str]) -> list[str]:
    """Per method, over the runs in worlds with movers: success, fault, social measures.

    A collision is at fault unless the robot stood still when it was hit; the least distance
    to a person and the time within 0.5 m of one are means over the runs with people.
    """
    lines = ["## Worlds with movers", "",
             "A collision is at fault unless the robot stood still (both wheels under "
             "0.02 m/s) when it was hit. Distances are from the circle round the footprint; "
             "means over the runs in worlds with people.", "",
             "| method | runs | success | at-fault collisions | hit standing still "
             "| least mover distance [m] | least person distance [m] "
             "| time within 0.5 m of a person [s] | path ratio |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for method in methods:
        runs = [r for r in records if r["method"] == method and "min_mover_distance" in r]
        if not runs:
            continue
        n = len(runs)
        reached = sum(r["reached"] for r in runs)
        fault = sum(r["status"] == "collision" and r.get("at_fault", True) for r in runs)
        struck = sum(r["status"] == "collision" and r.get("at_fault") is False for r in runs)
        people = [r for r in runs if r.get("min_person_distance") is not None]
        ratios = [r["path_ratio"] for r in runs if r.get("path_ratio") is not None]
        lines.append(
            f"| {method} | {n} | {reached}/{n} ({100 * reached / n:.1f} %) "
            f"| {fault} ({100 * fault / n:.1f} %) | {struck} "
            f"| {_mean([r['min_mover_distance'] for r in runs])} "
            f"| {_mean([r['min_person_distance'] for r in people])} "
            f"| {_mean([r['time_near_person'] for r in people])} | {_mean(ratios)} |")
    return [*lines, ""]
