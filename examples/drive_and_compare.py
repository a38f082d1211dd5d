"""Drive the shipped worlds with the paper's field and the project's navigator, and compare.

Run it from anywhere after ``pip install -e .``::

    python examples/drive_and_compare.py [--record out.mcap]

It prints one line per run, and records the navigator's run in ``gnron`` when asked.
"""

from __future__ import annotations

import argparse

import apf_mj


def main(argv: list[str] | None = None) -> int:
    """Run ``gnron`` and ``u_trap`` with ``modified`` and ``escape``; return 0 if escape won."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", default=None, help="MCAP file for the escape run in gnron")
    parser.add_argument("--time-limit", type=float, default=120.0, help="per run [s]")
    args = parser.parse_args(argv)
    config = apf_mj.RunConfig(time_limit=args.time_limit)
    reached = []
    for world in ("gnron", "u_trap"):
        for method in ("modified", "escape"):
            record = args.record if (world, method) == ("gnron", "escape") else None
            outcome = apf_mj.simulate(world=world, method=method, record=record, config=config)
            print(f"{world:<8} {method:<9} {outcome.status:<10} {outcome.sim_time:7.1f} s "
                  f"{outcome.path_length:6.1f} m")
            if method == "escape":
                reached.append(outcome.reached)
    return 0 if all(reached) else 1


if __name__ == "__main__":
    raise SystemExit(main())
