"""A bench's outputs: the summary per method, ``runs.csv``, ``runs.json``, ``report.md``, pictures.

The pictures (a summary and one per world) need matplotlib (the ``plot`` extra).
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Sequence
from pathlib import Path

from apf_mj.bench.records import MOVING, RunRecord
from apf_mj.bench.suite import BenchPlan
from apf_mj.model.fleet import load_fleet
from apf_mj.model.world import load_scenario

RUN_FIELDS = [
    "world", "method", "status", "reached", "sim_time", "iterations", "path_length",
    "shortest_path", "path_ratio", "min_clearance", "final_distance",
    "heading_change_per_m", "yaw_reversals", "escapes", "diagnosis", "detail", "wall_time",
]
"""Columns of ``runs.csv``, in order."""


def summarise(records: Iterable[dict], methods: Sequence[str]) -> dict[str, dict]:
    """Per method: runs, success rate, collisions, and mean/median figures of its successes."""
    figures = ("sim_time", "iterations", "path_length", "path_ratio", "min_clearance",
               "heading_change_per_m", "yaw_reversals")
    summary: dict[str, dict] = {}
    records = list(records)
    for method in methods:
        mine = [r for r in records if r["method"] == method]
        good = [r for r in mine if r["reached"]]
        entry: dict[str, object] = {
            "runs": len(mine),
            "reached": len(good),
            "success_rate": len(good) / len(mine) if mine else None,
            "collisions": sum(r["status"] == "collision" for r in mine),
            "stuck": sum(r["status"] == "stuck" for r in mine),
            "timeouts": sum(r["status"] == "timeout" for r in mine),
            "errors": sum(r["status"] == "error" for r in mine),
        }
        for name in figures:
            values = [r[name] for r in good if r.get(name) is not None]
            entry[f"mean_{name}"] = statistics.fmean(values) if values else None
            entry[f"median_{name}"] = statistics.median(values) if values else None
        summary[method] = entry
    return summary


def write_outputs(out: Path, plan: BenchPlan, runs: Sequence[RunRecord], meta: dict,
                  plots_wanted: bool = True) -> dict[str, dict]:
    """Write runs.csv, runs.json, report.md and (with the plot extra) pictures into ``out``.

    Returns:
        The summary per method (:func:`summarise`).
    """
    records = [run.to_dict() for run in runs]
    from apf_mj.bench import plots, report

    methods = list(plan.methods)
    summary = summarise(records, methods)
    if plan.barn:
        meta["barn"] = report.barn_summary(records, methods)
    # The records first: should the disk fill, they are what matters.
    fields = RUN_FIELDS + (["optimal_time", "barn_time", "score"] if plan.barn else [])
    if any("min_mover_distance" in r for r in records):
        fields += list(MOVING)
    report.write_tables(out, records, summary, meta, fields)
    pictures: dict[str, str] = {}
    stopped: KeyboardInterrupt | None = None
    try:
        if plots_wanted and plots.available():
            _draw(out, plan, records, summary, pictures)
    except KeyboardInterrupt as exc:
        # Stopped while drawing (seconds of it): the report of the runs, which all finished,
        # is written still, with the pictures drawn so far, before the stop goes on.
        stopped = exc
    report.save(out / "report.md", report.markdown(records, summary, meta, methods, pictures))
    if stopped is not None:
        raise stopped
    return summary


def _draw(out: Path, plan: BenchPlan, records: list[dict], summary: dict[str, dict],
          pictures: dict[str, str]) -> None:
    """Draw the summary and each world's runs into ``out``, naming each in ``pictures``."""
    from apf_mj.bench import plots, report

    methods = list(plan.methods)
    plots.plot_summary(summary, methods, out / "summary.png", plan.title)
    pictures["summary"] = "summary.png"
    shown = report.barn_picks(records) if plan.barn else None
    robot = plan.jobs[0].robot
    fleets = {job.world for job in plan.jobs if job.fleet}
    for world in dict.fromkeys(job.world for job in plan.jobs):
        mine = [r for r in records if r["world_file"] == str(world)]
        if not mine or (shown is not None and mine[0]["world"] not in shown):
            continue
        if world in fleets:  # every robot's records, under the world's name
            fleet = load_fleet(world, robot)
            label, name = fleet.name, f"world_{fleet.name}.png"
            plots.plot_world(fleet.members[0].scenario, mine, out / name, label,
                             [(m.scenario.start, m.scenario.goal) for m in fleet.members])
        else:
            label = mine[0]["world"]
            name = f"{label}.png" if label.startswith("world_") else f"world_{label}.png"
            plots.plot_world(load_scenario(world, robot), mine, out / name, label)
        pictures[label] = name
