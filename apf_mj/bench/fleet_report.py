"""The run-level summary of a bench's multi-robot runs: every robot arrived, or not.

A multi-robot job gives one record per robot, its world named ``<world>/<robot>``
(:func:`~apf_mj.bench.jobs.run_fleet_job`); here the records of one world and method are one
run again.
"""

from __future__ import annotations

from collections.abc import Sequence

from apf_mj.bench.records import RunRecord


def fleet_runs(records: Sequence[RunRecord]) -> dict[tuple[str, str], list[RunRecord]]:
    """The robots' records of each multi-robot run, by (world, method)."""
    runs: dict[tuple[str, str], list[RunRecord]] = {}
    for record in records:
        world, sep, _ = record.world.rpartition("/")
        if sep:
            runs.setdefault((world, record.method), []).append(record)
    return runs


def fleet_summary(records: Sequence[RunRecord], methods: Sequence[str]
                  ) -> dict[str, dict[str, int]]:
    """Per method, how its multi-robot runs went.

    The counts: ``runs``; ``all_reached``, where every robot arrived; ``collision``, where a
    robot collided; ``at_fault``, where one drove into something; ``deadlock``, where one
    got stuck; and the ``robots`` and ``robots_reached`` of them all.
    """
    summary = {m: {"runs": 0, "all_reached": 0, "collision": 0, "at_fault": 0, "deadlock": 0,
                   "robots": 0, "robots_reached": 0} for m in methods}
    for (_, method), robots in fleet_runs(records).items():
        s = summary.setdefault(method, dict.fromkeys(summary[methods[0]], 0))
        s["runs"] += 1
        s["robots"] += len(robots)
        s["robots_reached"] += sum(r.reached for r in robots)
        s["all_reached"] += all(r.reached for r in robots)
        s["collision"] += any(r.status == "collision" for r in robots)
        s["at_fault"] += any(bool(r.at_fault) for r in robots)
        s["deadlock"] += any(r.status == "stuck" for r in robots)
    return summary
