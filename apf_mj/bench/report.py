"""Bench results on disk: ``runs.csv``, ``runs.json``, ``report.md`` and pictures."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

PAPER_RESULTS = {
    "paper_env1": {"classic": (200, 400.0), "modified": (150, 300.0)},
    "paper_env2": {"classic": (190, 380.0), "modified": (160, 320.0)},
    "paper_env3": {"classic": (180, 360.0), "modified": (170, 340.0)},
}
"""The paper's Tables 1 and 2: (iterations, navigation time [s]) of the existing (classic) and
proposed (modified) method in its three environments."""


def _fmt(value: object, digits: int = 2) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def write_tables(out: Path, records: Sequence[dict], summary: dict, meta: dict,
                 fields: Sequence[str]) -> dict[str, Path]:
    """Write ``runs.csv`` and ``runs.json``; return their paths."""
    csv_path, json_path = out / "runs.csv", out / "runs.json"
    with csv_path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(fields), extrasaction="ignore")
        writer.writeheader()
        for record in records:
            writer.writerow({k: record.get(k) for k in fields})
    runs = [{k: v for k, v in r.items() if k != "trail"} for r in records]
    json_path.write_text(json.dumps({"meta": meta, "summary": summary, "runs": runs}, indent=1))
    return {"csv": csv_path, "json": json_path}


def markdown(records: Sequence[dict], summary: dict, meta: dict, methods: Sequence[str],
             pictures: dict[str, str], columns: Sequence[str] = ()) -> str:
    """The bench report as Markdown; ``columns`` are record fields shown after the method."""
    shape = meta.get("shape", f"{meta['worlds']} worlds x {len(methods)} methods")
    lines = [f"# apf-mj {meta.get('kind', 'bench')}: {meta.get('title', 'report')}", ""]
    lines += [f"- command: `{meta['command']}`",
              f"- {len(records)} runs: {shape}, "
              f"{meta['jobs']} jobs, {meta['wall_time']:.1f} s wall time",
              f"- apf-mj {meta['apf_mj_version']}, mujoco {meta['mujoco_version']}, "
              f"robot {meta['robot']}"
              + (f", settings profile {meta['profile'] or 'none'}" if "profile" in meta else ""),
              ""]
    lines += ["## Per method", "",
              "Figures are over the runs that reached the goal: mean (median).", "",
              "| method | success | collisions | stuck | timeouts | sim time [s] | iterations "
              "| path [m] | path ratio | min clearance [m] | heading change [rad/m] "
              "| yaw reversals |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for method in methods:
        s = summary[method]

        def pair(name: str, digits: int = 2, s: dict = s) -> str:
            return f"{_fmt(s[f'mean_{name}'], digits)} ({_fmt(s[f'median_{name}'], digits)})"

        rate = "-" if s["success_rate"] is None else f"{100 * s['success_rate']:.1f} %"
        lines.append(
            f"| {method} | {s['reached']}/{s['runs']} ({rate}) | {s['collisions']} "
            f"| {s['stuck']} | {s['timeouts']} | {pair('sim_time', 1)} | {pair('iterations', 0)} "
            f"| {pair('path_length', 1)} | {pair('path_ratio')} | {pair('min_clearance', 3)} "
            f"| {pair('heading_change_per_m')} | {pair('yaw_reversals', 0)} |")
    lines.append("")

    if "barn" in meta:
        lines += barn_markdown(records, meta)
    if any("min_mover_distance" in r for r in records):
        from apf_mj.bench.moving_report import moving_markdown

        lines += moving_markdown(records, methods)

    paper = [w for w in PAPER_RESULTS if any(r["world"] == w for r in records)]
    if paper and {"classic", "modified"} <= set(methods):
        lines += ["## The paper's Tables 1 and 2: existing (classic) vs proposed (modified)", "",
                  "The paper's iterations are 2 s steps of a point robot; ours are controller "
                  "updates (every control period) of the diffbot, so compare navigation times. "
                  "Our environments are reconstructions: the paper's figures are not in its text.",
                  "",
                  "| environment | method | paper: iterations | paper: time [s] | ours: outcome "
                  "| ours: iterations | ours: time [s] | ours: path [m] |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for world in paper:
            for method in ("classic", "modified"):
                its, secs = PAPER_RESULTS[world][method]
                ours = next((r for r in records if r["world"] == world and r["method"] == method),
                            None)
                if ours is None:
                    continue
                lines.append(f"| {world} | {method} | {its} | {secs:.0f} | {ours['status']} "
                             f"| {ours['iterations']} | {ours['sim_time']:.1f} "
                             f"| {ours['path_length']:.1f} |")
        lines.append("")

    failures = [r for r in records if not r["reached"]]
    lines += ["## Runs that did not reach the goal", ""]
    extra_head = "".join(f" {c} |" for c in columns)
    extra_rule = " --- |" * len(columns)

    def extra(r: dict) -> str:
        return "".join(f" {_fmt(r.get(c), 3)} |" for c in columns)

    if failures:
        lines += [f"| world | method |{extra_head} outcome | why | final distance [m] | detail |",
                  f"| --- | --- |{extra_rule} --- | --- | --- | --- |"]
        for r in failures:
            lines.append(f"| {r['world']} | {r['method']} |{extra(r)} {r['status']} "
                         f"| {r['diagnosis']} | {_fmt(r['final_distance'])} | {r['detail']} |")
    else:
        lines.append("None: every run reached its goal.")
    lines += ["", "Why: `local minimum` = the robot all but stopped (moved < 0.5 m in its last "
              "10 s); `oscillation` = its yaw rate reversed more than once a second; "
              "`wandering` = it kept moving without getting closer.", ""]

    lines += ["## Every run", "",
              f"| world | method |{extra_head} outcome | sim time [s] | iterations | path [m] "
              "| shortest [m] | ratio | min clearance [m] | heading change [rad/m] "
              "| yaw reversals | escapes |",
              f"| --- | --- |{extra_rule} --- | --- | --- | --- | --- | --- | --- | --- | --- "
              "| --- |"]
    for r in records:
        lines.append(
            f"| {r['world']} | {r['method']} |{extra(r)} {r['status']} | {r['sim_time']:.1f} "
            f"| {r['iterations']} | {r['path_length']:.1f} | {_fmt(r['shortest_path'], 1)} "
            f"| {_fmt(r['path_ratio'])} | {_fmt(r['min_clearance'], 3)} "
            f"| {r['heading_change_per_m']:.2f} | {r['yaw_reversals']} | {r.get('escapes', 0)} |")
    lines.append("")
    if pictures:
        lines += ["## Pictures", ""]
        for name, file in pictures.items():
            lines.append(f"![{name}]({file})")
        lines.append("")
    return "\n".join(lines)


def _barn_index(record: dict) -> int:
    return int(str(record["world"]).rsplit("_", 1)[-1])


def barn_summary(records: Sequence[dict], methods: Sequence[str]) -> dict[str, dict]:
    """Per method and part (``all``, ``tuning``, ``held_out``): the benchmark's figures.

    Rates are over the worlds; mean time is over successful runs [s]; mean score over all.
    """
    from apf_mj.bench.barn import is_tuning_world

    parts = {
        "all": lambda i: True,
        "tuning": is_tuning_world,
        "held_out": lambda i: not is_tuning_world(i),
    }
    result: dict[str, dict] = {}
    for method in methods:
        mine = [r for r in records if r["method"] == method]
        result[method] = {}
        for part, keep in parts.items():
            chosen = [r for r in mine if keep(_barn_index(r))]
            n = len(chosen)
            good = [r for r in chosen if r["reached"]]
            result[method][part] = {
                "worlds": n,
                "success": len(good) / n if n else 0.0,
                "collision": sum(r["status"] == "collision" for r in chosen) / n if n else 0.0,
                "timeout": sum(r["status"] not in ("reached", "collision") for r in chosen) / n
                if n else 0.0,
                "mean_time": sum(r.get("barn_time", r["sim_time"]) for r in good) / len(good)
                if good else None,
                "score": sum(r["score"] for r in chosen) / n if n else 0.0,
            }
    return result


def barn_picks(records: Sequence[dict], count: int = 6) -> set[str]:
    """A few worlds worth a picture: the failures first, then the best and worst successes."""
    ordered = sorted(records, key=lambda r: (r["reached"], r.get("score", 0.0)))
    failures = [r["world"] for r in ordered if not r["reached"]][: count // 2]
    successes = [r["world"] for r in ordered if r["reached"]]
    chosen = failures + successes[:1] + successes[-1:]
    for world in successes[len(successes) // 2:]:
        if len(set(chosen)) >= count:
            break
        chosen.append(world)
    return set(chosen[: max(count, len(failures))])


def barn_markdown(records: Sequence[dict], meta: dict) -> list[str]:
    """The BARN section of a report."""
    lines = ["## BARN: the challenge's metrics", "",
             f"Success = within 1 m of the goal, no collision, within 100 s; score = success "
             f"x T_opt / clip(T, 2 T_opt, 8 T_opt). Profile: {meta.get('profile') or 'none'}. "
             "The even-numbered worlds were used for tuning; the odd ones are held out.", "",
             "| method | worlds | part | success | collision | timeout | mean time [s] "
             "| mean score |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for method, parts in meta["barn"].items():
        for part, b in parts.items():
            if b["worlds"]:
                lines.append(f"| {method} | {b['worlds']} | {part} | {b['success']:.3f} "
                             f"| {b['collision']:.3f} | {b['timeout']:.3f} "
                             f"| {_fmt(b['mean_time'], 1)} | {b['score']:.4f} |")
    lines += ["", "| world | method | outcome | time [s] | T_opt [s] | score | min clearance [m] |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in sorted(records, key=lambda r: (_barn_index(r), r["method"])):
        lines.append(f"| {r['world']} | {r['method']} | {r['status']} | {r['sim_time']:.1f} "
                     f"| {r['optimal_time']:.2f} | {r['score']:.4f} "
                     f"| {_fmt(r['min_clearance'], 3)} |")
    lines.append("")
    return lines
