"""``apf-mj models`` (or ``apf-mj list``): what is shipped, by name, and where it is installed."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from apf_mj.model import resources
from apf_mj.profiles import shipped_profiles


def register(commands: argparse._SubParsersAction) -> None:
    """Add ``models`` (alias ``list``) and its options."""
    parser = commands.add_parser(
        "models", aliases=["list"],
        help="list the shipped worlds, robots, suites, profiles and the Foxglove layout",
        description="List what apf-mj ships, with the installed path of each: worlds and robots "
                    "(any command takes them by name: --world gnron, --robot jackal), suites "
                    "(bench --suite), settings profiles (--profile) and the Foxglove layout "
                    "to import.")
    parser.set_defaults(handler=execute)
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def catalogue() -> dict:
    """Every shipped item by kind and name, with its path (paths as strings)."""
    worlds = resources.builtin_worlds()
    suites: dict[str, dict] = {"all": {"worlds": list(worlds)}}
    suites.update({name: {"worlds": list(members)} for name, members in resources.SUITES.items()})
    suites.update({name: {"generated": "written by seed on first use under logs/suites/"}
                   for name in resources.GENERATED_SUITES})
    return {
        "models_dir": str(resources.models_dir()),
        "worlds": {name: str(path) for name, path in worlds.items()},
        "robots": {name: str(path) for name, path in resources.shipped_robots().items()},
        "suites": suites,
        "profiles": {name: str(path) for name, path in shipped_profiles().items()},
        "layout": str(resources.layout_file()),
    }


def _rows(items: dict[str, str]) -> list[str]:
    width = max((len(name) for name in items), default=0)
    return [f"  {name:<{width}}  {path}" for name, path in items.items()]


def execute(args: argparse.Namespace) -> int:
    """Print the catalogue."""
    found = catalogue()
    if args.json:
        print(json.dumps(found))
        return 0
    suites = {name: (", ".join(s["worlds"]) if "worlds" in s else s["generated"])
              for name, s in found["suites"].items()}
    suites["all"] = f"every world above ({len(found['worlds'])})"
    layout = Path(found["layout"])
    lines = [f"models in {found['models_dir']}",
             "worlds (--world NAME)", *_rows(found["worlds"]),
             "robots (--robot NAME)", *_rows(found["robots"]),
             "suites (bench --suite NAME)", *_rows(suites),
             "profiles (--profile NAME)", *_rows(found["profiles"]),
             "Foxglove layout (Layout > Import from file)",
             f"  {layout}" + ("" if layout.is_file() else "  (missing from this installation)")]
    print("\n".join(lines))
    return 0
