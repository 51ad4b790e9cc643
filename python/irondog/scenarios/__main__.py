"""The command line of the scenarios: ``python -m irondog.scenarios NAME [--quick] [--json PATH]
[--plot PATH] [--seed N] [--physics ENGINE]``; prints the measured table and writes the plot
(default ``out/scenarios/NAME.png``). Exits 1 when the scenario's criteria do not hold."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from irondog.envs import PHYSICS_ENGINES
from irondog.scenarios import NAMES, run


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv``, run the scenario, print its report; the exit status."""
    p = argparse.ArgumentParser(
        prog="python -m irondog.scenarios",
        description="Run one of the paper's scenarios in physics and print what it measured.",
    )
    p.add_argument("name", choices=NAMES, help="the scenario")
    p.add_argument("--quick", action="store_true", help="a short version (for tests)")
    p.add_argument("--json", type=Path, default=None, help="also write the result as JSON here")
    p.add_argument(
        "--plot",
        type=Path,
        default=None,
        help="the figure's path (default out/scenarios/NAME.png)",
    )
    p.add_argument("--seed", type=int, default=0, help="the episodes' seed (default 0)")
    p.add_argument(
        "--physics",
        choices=PHYSICS_ENGINES,
        default=None,
        help="the physics engine (default: the config's physics.engine)",
    )
    args = p.parse_args(argv)
    plot = args.plot if args.plot is not None else Path("out") / "scenarios" / f"{args.name}.png"
    result = run(args.name, quick=args.quick, plot=plot, seed=args.seed, physics=args.physics)
    print(result.report())
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result.to_json(), indent=2) + "\n", encoding="utf-8")
    return 0 if result.passed else 1


if __name__ == "__main__":
    sys.exit(main())
