"""The bench report's section on worlds with movers: fault, and the social measures."""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence

from apf_mj.bench.barn import OPTIMAL_SPEED, score


def _mean(values: Sequence[float]) -> str:
    return f"{statistics.fmean(values):.2f}" if values else "-"


def barn_style_score(record: dict) -> float:
    """BARN's score of a run, T_opt its shortest path's time at 2 m/s [-].

    The straight line from start to goal stands in for a missing shortest path; the time is
    the whole run's (BARN starts its clock once the robot has moved 0.1 m).
    """
    way = record.get("shortest_path")
    if way is None:
        way = math.dist(record["start"][:2], record["goal"])
    return score(bool(record["reached"]), float(record["sim_time"]), way / OPTIMAL_SPEED)


def moving_markdown(records: Sequence[dict], methods: Sequence[str]) -> list[str]:
    """Per method, over the runs in worlds with movers: success, fault, social measures.

    A collision is at fault unless the robot stood still when it was hit; the least distance
    to a person and the time within 0.5 m of one are means over the runs with people.
    """
    lines = ["## Worlds with movers", "",
             "A collision is at fault unless the robot stood still (both wheels under "
             "0.02 m/s) when it was hit. Distances are from the circle round the footprint; "
             "means over the runs in worlds with people. The BARN-style score is BARN's "
             "success x T_opt / clip(T, 2 T_opt, 8 T_opt), T_opt the shortest path at 2 m/s, "
             "averaged over the runs: not the DynaBARN organisers' score, which gives every "
             "success in a dynamic world the same value.", "",
             "| method | runs | success | at-fault collisions | hit standing still "
             "| least mover distance [m] | least person distance [m] "
             "| time within 0.5 m of a person [s] | path ratio | BARN-style score |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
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
            f"| {_mean([r['time_near_person'] for r in people])} | {_mean(ratios)} "
            f"| {statistics.fmean(barn_style_score(r) for r in runs):.3f} |")
    return [*lines, ""]
