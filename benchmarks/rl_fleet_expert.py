"""How many robots arrive when every agent of the multi-agent environment follows its expert.

For each seed the scene's world is written (the same world as the suite of that name holds
for it), then driven twice: by the PettingZoo environment (``apf_mj.rl.parallel_env``), every
agent stepping its ``infos[agent]["expert_action"]`` (``escape``), with the loop's own ends
(``RunConfig()``: 200 s, stuck detection; ``--no-stuck`` leaves the 200 s alone) and no step
limit of the environment's; and by ``apf-mj run --world FILE --method escape``. Each
robot's end and time are printed for both, and whether they are the same::

    nice -n 10 python benchmarks/rl_fleet_expert.py --scene swap --seeds 0-9
    nice -n 10 python benchmarks/rl_fleet_expert.py --scene circle --seeds 0-9
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import apf_mj.rl
from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.rl.fleet_worlds import FleetSource
from apf_mj.sim.config import RunConfig


def seeds(text: str) -> list[int]:
    """``A-B`` (:func:`~apf_mj.cli.common.seed_range`) or ``A,B,C`` as a list of seeds."""
    if "-" in text:
        return list(common.seed_range(text))
    return [common.seed(s) for s in text.split(",")]


def main() -> None:
    """Drive each world both ways and print the robots that arrived."""
    parser = common.Parser(prog="rl_fleet_expert.py", description=__doc__.splitlines()[0])
    parser.add_argument("--scene", choices=("swap", "circle", "corridor"), default="swap")
    parser.add_argument("--robots", type=common.whole_number, default=None,
                        help="circle or corridor robots")
    parser.add_argument("--seeds", type=seeds, default=seeds("0-9"))
    parser.add_argument("--no-stuck", action="store_true",
                        help="the environment's runs end at the goal, a collision or 200 s only")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="apf_mj_fleet_expert_"))
    scene = FleetSource(args.scene, robots=args.robots)
    files = []
    for seed in args.seeds:
        path = folder / f"{scene.name(seed)}.xml"
        path.write_text(scene.text(seed))
        files.append(path)
    config = RunConfig(stuck_window=1e6) if args.no_stuck else RunConfig()
    env = apf_mj.rl.parallel_env(worlds=files, expert="escape", config=config,
                                 max_episode_steps=None)
    totals = {"env": 0, "run": 0, "robots": 0, "same": 0}
    for k, path in enumerate(files):
        _, infos = env.reset(options={"world": k})
        ends = {}
        while env.agents:
            _, _, terminated, truncated, infos = env.step(
                {a: infos[a]["expert_action"] for a in env.agents})
            ends.update((a, (infos[a]["status"], round(infos[a]["sim_time"], 3)))
                        for a in terminated if terminated[a] or truncated[a])
        done = subprocess.run([sys.executable, "-m", "apf_mj", "run", "--world", str(path),
                               "--method", "escape", "--no-record", "--json"],
                              capture_output=True, text=True, check=False)
        loop = {name: (o["status"], round(o["sim_time"], 3))
                for name, o in json.loads(done.stdout)["per_robot"].items()}
        arrived_env = sum(status == "reached" for status, _ in ends.values())
        arrived_run = sum(status == "reached" for status, _ in loop.values())
        same = ends == loop
        totals["env"] += arrived_env
        totals["run"] += arrived_run
        totals["robots"] += len(loop)
        totals["same"] += same
        print(f"{path.stem}: environment {arrived_env}/{len(ends)}, apf-mj run "
              f"{arrived_run}/{len(loop)}, {'the same ends and times' if same else 'DIFFERENT'}"
              + ("" if same else f"\n  env {ends}\n  run {loop}"), flush=True)
    print(f"{args.scene}, {len(files)} worlds: the environment's experts brought "
          f"{totals['env']}/{totals['robots']} robots home, apf-mj run {totals['run']}/"
          f"{totals['robots']}; {totals['same']}/{len(files)} worlds ended the same")
    env.close()


if __name__ == "__main__":
    raise SystemExit(guarded(main, "rl_fleet_expert.py"))
