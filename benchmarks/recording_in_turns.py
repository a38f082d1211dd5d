"""What recording adds to a run's wall time, for two checkouts taking turns on a busy machine.

On a shared machine the load moves from second to second, so two ``apf-mj perf`` runs made a
minute apart compare two machines, not two versions of the code. Here two worker processes,
one per interpreter (this checkout's and ``--against``'s, each importing its own ``apf_mj``),
take turns: in its turn a worker runs the world without recording, with it (by a recording
process, as ``apf-mj run`` records), and without it again, and passes the turn on. Each
turn's extra is the recorded run's wall time less the mean of the two unrecorded ones around
it::

    python benchmarks/recording_in_turns.py --against ../other/.venv/bin/python [--turns 12]

It prints, per checkout, the medians of the unrecorded and recorded runs' wall times, and the
median and quartiles of the extra. A benchmark: its numbers depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.errors import InputError


def _worker(me: int, turns: int, world: str, duration: float, counter: Path, out: Path) -> None:
    import apf_mj
    from apf_mj.model.resources import builtin_worlds, default_robot
    from apf_mj.model.world import load_scenario
    from apf_mj.nav.methods import controller_for
    from apf_mj.record.observers import run_observers
    from apf_mj.sim.loop import run

    config = apf_mj.RunConfig(time_limit=duration)
    scenario = load_scenario(builtin_worlds()[world], default_robot())
    folder = Path(tempfile.mkdtemp())

    def once(k: int, record: bool) -> float:
        # As `apf-mj run` records: a recording process of its own, started before the run.
        path = folder / f"{k}.mcap" if record else None
        observers = run_observers(path, background=True).observers
        controller = controller_for(scenario.robot, "modified")
        started = time.perf_counter()  # the run and its observers' ends, as apf-mj perf times
        run(scenario, controller, config, observers)
        seconds = time.perf_counter() - started
        if path is not None:
            path.unlink()
        return seconds

    once(-1, True)  # the kernels loaded and the recording processes' server started
    rows = []
    for k in range(turns):
        while int(counter.read_text() or 0) % 2 != me:
            time.sleep(0.002)
        rows.append((once(k, False), once(k, True), once(k, False)))
        counter.write_text(str(int(counter.read_text()) + 1))
    folder.rmdir()
    out.write_text(json.dumps(rows))


def _report(name: str, rows: list[list[float]]) -> str:
    extra = sorted(rec - (a + b) / 2 for a, rec, b in rows)
    n = len(extra)
    return (f"{name}: without {1e3 * statistics.median(r[0] for r in rows):.0f} ms, with "
            f"{1e3 * statistics.median(r[1] for r in rows):.0f} ms; recording adds "
            f"{1e3 * statistics.median(extra):.0f} ms (quartiles {1e3 * extra[n // 4]:.0f}-"
            f"{1e3 * extra[(3 * n) // 4]:.0f})")


def main() -> None:
    """Start the two workers, wait for them, print."""
    parser = common.Parser(prog="recording_in_turns.py", description=__doc__.splitlines()[0])
    parser.add_argument("--against", required=True, help="the other checkout's python")
    parser.add_argument("--turns", type=common.count, default=12)
    parser.add_argument("--world", default="clutter", help="a built-in world's name")
    parser.add_argument("--duration", type=common.positive, default=20.0,
                        help="simulated time [s]")
    parser.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--counter", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker is not None:
        _worker(args.worker, args.turns, args.world, args.duration, args.counter, args.out)
        return
    # Checked here, once: a worker that fails says so in a traceback of its own checkout's.
    from apf_mj.model.resources import builtin_worlds

    if args.world not in builtin_worlds():
        raise InputError(f"--world {args.world}: not a built-in world ("
                         f"{', '.join(builtin_worlds())}), which both checkouts would run")
    found = shutil.which(args.against)
    if found is None or not os.access(found, os.X_OK) or Path(found).is_dir():
        raise InputError(f"--against {args.against}: no such program; give the other "
                         "checkout's python")
    with tempfile.TemporaryDirectory() as folder:
        counter = Path(folder) / "turn"
        counter.write_text("0")
        pythons = (sys.executable, args.against)
        outs = [Path(folder) / f"{k}.json" for k in range(2)]
        workers = [subprocess.Popen(
            [python, __file__, "--against", args.against, "--turns", str(args.turns),
             "--world", args.world, "--duration", str(args.duration), "--worker", str(k),
             "--counter", str(counter), "--out", str(outs[k])], cwd=folder)
            for k, python in enumerate(pythons)]
        while any(worker.poll() is None for worker in workers):
            if any(worker.returncode not in (None, 0) for worker in workers):
                for worker in workers:  # the other would wait for its turn for ever
                    worker.kill()
                sys.exit("a worker failed")
            time.sleep(0.1)
        if any(worker.returncode != 0 for worker in workers):
            sys.exit("a worker failed")
        for k, python in enumerate(pythons):
            print(_report(f"{'this' if k == 0 else 'against'} ({python})",
                          json.loads(outs[k].read_text())))


if __name__ == "__main__":
    raise SystemExit(guarded(main, "recording_in_turns.py"))
