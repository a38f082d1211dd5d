"""Pictures of bench results (matplotlib, headless; the ``plot`` extra)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from apf_mj.model.floorplan import floor_plan, world_bounds
from apf_mj.model.world import Pose2D, Scenario

METHOD_COLOURS = {"classic": "tab:red", "modified": "tab:blue", "escape": "tab:green"}


def available() -> bool:
    """Whether matplotlib is installed."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


MISSING = ("note: no pictures: they need matplotlib, the plot extra "
           "(pip install 'apf-mj[plot]'); --no-plots skips them without this note")
"""What a command says, once, when it would draw pictures but matplotlib is not installed."""


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    """Write ``fig`` as a PNG file, whole or not at all.

    Raises:
        WriteFailed: The file cannot be written (a full disk).
    """
    import io

    from apf_mj.outputs import write_whole

    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=90, format="png")
    write_whole(path, buffer.getvalue(), overwrite=True, label="picture")


def plot_world(scenario: Scenario, records: Sequence[dict], path: Path, title: str,
               tasks: Sequence[tuple[Pose2D, np.ndarray]] | None = None) -> None:
    """The world's floor plan with the trajectory of every method, start and goal marked.

    ``tasks`` are the starts and goals of a world of several robots (one record per robot
    and method); ``scenario``'s own if not given. There, each method gets one legend entry
    with how many of its robots arrived.
    """
    plt = _pyplot()
    lower, upper = world_bounds(scenario, margin=1.0)
    resolution = 0.05
    occupied, origin = floor_plan(scenario.obstacles, lower, upper, resolution, [0.05, 0.2])
    fig, ax = plt.subplots(figsize=(6, 6 * (upper[1] - lower[1]) / (upper[0] - lower[0]) + 0.6))
    extent = (origin[0], origin[0] + occupied.shape[0] * resolution,
              origin[1], origin[1] + occupied.shape[1] * resolution)
    ax.imshow(occupied.T, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=1.6,
              interpolation="nearest")
    several = tasks is not None
    labelled: set[str] = set()
    for record in records:
        trail = np.array(record["trail"]).reshape(-1, 2)
        method = record["method"]
        colour = METHOD_COLOURS.get(method, None)
        if several:
            mine = [r for r in records if r["method"] == method]
            label = (f"{method}: {sum(r['reached'] for r in mine)}/{len(mine)} reached"
                     if method not in labelled else None)
            labelled.add(method)
        else:
            label = f"{method}: {record['status']}"
        ax.plot(trail[:, 0], trail[:, 1], color=colour, lw=1.6, label=label)
        if not record["reached"] and len(trail):
            ax.plot(*trail[-1], "x", color=colour, ms=9, mew=2)
    for k, (s, goal) in enumerate(tasks or [(scenario.start, scenario.goal)]):
        ax.plot(s.x, s.y, "o", ms=7, color="black", label="start" if k == 0 else None)
        ax.annotate("", xy=(s.x + np.cos(s.yaw), s.y + np.sin(s.yaw)), xytext=(s.x, s.y),
                    arrowprops={"arrowstyle": "->", "color": "black", "lw": 1.5})
        ax.plot(*goal, "*", ms=16, color="gold", mec="black", label="goal" if k == 0 else None)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8, framealpha=0.8)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def plot_summary(summary: dict, methods: Sequence[str], path: Path, title: str) -> None:
    """Success rate and median path ratio per method."""
    plt = _pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.6))
    colours = [METHOD_COLOURS.get(m, "grey") for m in methods]
    rates = [100 * (summary[m]["success_rate"] or 0) for m in methods]
    left.bar(methods, rates, color=colours)
    for x, rate in enumerate(rates):
        left.text(x, rate + 1, f"{rate:.0f} %", ha="center")
    left.set_ylim(0, 110)
    left.set_ylabel("reached the goal [%]")
    ratios = [summary[m]["median_path_ratio"] or 0 for m in methods]
    right.bar(methods, ratios, color=colours)
    right.axhline(1.0, color="black", lw=0.8, ls="--")
    right.set_ylabel("median path / shortest path")
    fig.suptitle(title)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def plot_heatmaps(tables: Sequence[dict], path: Path) -> None:
    """One heat map per method of a sweep's pair table: success rate, path ratio written in."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(tables), figsize=(4.2 * len(tables), 3.8), squeeze=False)
    for ax, t in zip(axes[0], tables, strict=True):
        success = np.array([[np.nan if s is None else 100 * s for s in row]
                            for row in t["success"]], dtype=float)
        image = ax.imshow(success, origin="lower", cmap="viridis", vmin=0, vmax=100,
                          aspect="auto")
        columns = t["column_values"] or ["all"]
        ax.set_xticks(range(len(columns)), [f"{c:g}" if t["columns"] else c for c in columns])
        ax.set_yticks(range(len(t["row_values"])), [f"{v:g}" for v in t["row_values"]])
        ax.set_xlabel(t["columns"] or "")
        ax.set_ylabel(t["rows"])
        ax.set_title(t["method"])
        for i, row in enumerate(t["success"]):
            for j, s in enumerate(row):
                if s is None:
                    continue
                ratio = t["path_ratio"][i][j]
                label = f"{100 * s:.0f} %" + ("" if ratio is None else f"\n{ratio:.2f}")
                ax.text(j, i, label, ha="center", va="center", fontsize=8,
                        color="white" if s < 0.6 else "black")
    fig.colorbar(image, ax=axes[0].tolist(), label="reached the goal [%]")
    fig.suptitle("success rate (and mean path / shortest path)")
    _save(fig, path)
    plt.close(fig)
