"""``python -m swarmenv.terrain run [--arena A] [--robots N] [--seed S] [--time T] [--render F] [--json]``."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from swarmenv.terrain.scenario import ARENAS, run_scenario

VIDEO_SUFFIXES = (".gif", ".mp4")


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line (what is wrong and what is valid), exit status 2."""

    def error(self, message: str):
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def _whole(least: int, what: str):
    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < least:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}: a whole number, at least {least}")
        return value
    return check


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a time in seconds: a non-negative, finite number")
    return value


def _video(text: str) -> str:
    # checked before the run, not after minutes of simulation
    if Path(text).suffix.lower() not in VIDEO_SUFFIXES:
        raise argparse.ArgumentTypeError(f"{text!r} is not a video file name: it must end in "
                                         f"{' or '.join(VIDEO_SUFFIXES)}")
    return text


def main(argv: list[str] | None = None) -> int:
    p = _Parser(prog="python -m swarmenv.terrain",
                description="The three-task scenario (bridge, gap, objects) solved by SWARMORPH-script.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run the three-task script once and report the objects pushed")
    r.add_argument("--arena", choices=list(ARENAS), default="basic",
                   help="basic: 8 m x 2 m; scalable: 8 m x n/5 m, n/10 bridges, n/5 objects")
    r.add_argument("--robots", type=_whole(1, "a number of robots"), default=None,
                   help="s-bots (default 4 in the basic arena, 100 in the scalable one)")
    r.add_argument("--seed", type=_whole(0, "a seed"), default=0)
    r.add_argument("--time", type=_seconds, default=None, metavar="SECONDS",
                   help="simulated seconds (default 6000 basic, 1500 scalable); the run stops "
                        "early once every object is pushed")
    r.add_argument("--render", type=_video, default=None, metavar="FILE",
                   help="a .gif or .mp4 of the run, one frame each 5 simulated seconds")
    r.add_argument("--json", action="store_true", help="one JSON line instead of a table")
    args = p.parse_args(argv)
    scalable = args.arena == "scalable"
    robots = args.robots if args.robots is not None else (100 if scalable else 4)
    seconds = args.time if args.time is not None else (1500.0 if scalable else 6000.0)
    try:
        result = run_scenario(robots, args.arena, args.seed, seconds, args.render)
    except (ValueError, TypeError, OSError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = {"pushed": result.pushed, "times": result.times, "casualties": result.casualties,
           "robots": result.robots, "objects": result.objects, "seconds": result.seconds,
           "arena": args.arena, "seed": args.seed}
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:>10}: {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
