"""``python -m swarmenv.swarmorph run SCRIPT --robots N [--seed] [--time] [--target] [--render] [--json]``."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from swarmenv.envs.assembly.config import AssemblyConfig
from swarmenv.swarmorph.errors import ScriptError
from swarmenv.swarmorph.library import SCRIPTS, load_shape, script_target
from swarmenv.swarmorph.shape import ShapeError
from swarmenv.swarmorph.trial import MASTER_ONLY, run_trial, team_scripts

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


def _positive(what: str, extra: tuple[str, ...] = ()):
    def check(text: str) -> float | str:
        if text in extra:
            return text
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            also = "".join(f" or '{e}'" for e in extra)
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}: a positive, finite number{also}")
        return value
    return check


def _video(text: str) -> str:
    # checked before the trial, not after minutes of simulation
    if Path(text).suffix.lower() not in VIDEO_SUFFIXES:
        raise argparse.ArgumentTypeError(f"{text!r} is not a video file name: it must end in "
                                         f"{' or '.join(VIDEO_SUFFIXES)}")
    return text


def main(argv: list[str] | None = None) -> int:
    p = _Parser(prog="python -m swarmenv.swarmorph",
                description="Grow a morphology with SWARMORPH-script on simulated s-bots.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one trial and report whether the target formed and when")
    r.add_argument("script", help=f"a library script ({', '.join(SCRIPTS)}) or a script file")
    r.add_argument("--robots", type=_whole(1, "a number of robots"), default=6)
    r.add_argument("--seed", type=_whole(0, "a seed"), default=0)
    r.add_argument("--time", type=_positive("a time in seconds"), default=600.0, metavar="SECONDS")
    r.add_argument("--target", default=None, metavar="SHAPE", help="a library name or a .shape file")
    r.add_argument("--bandwidth", type=_positive("a bandwidth in bits/s", ("instant",)), default=0.8,
                   help="bits/s between connected robots, or 'instant'")
    r.add_argument("--arena", type=_positive("an arena side in metres"), default=None, metavar="METRES",
                   help="side of the arena (default: 2 m; 3 m for 12 robots or more; 4 m for the "
                        "communicated replicators, whose master backs off before it starts)")
    r.add_argument("--render", type=_video, default=None, metavar="FILE", help="a .gif or .mp4 file")
    r.add_argument("--json", action="store_true", help="one JSON line instead of a table")
    args = p.parse_args(argv)
    far = AssemblyConfig().start_ring[1]
    if args.arena is not None and not args.arena > 2 * far:
        r.error(f"argument --arena: {args.arena:g} m is too small: robots start up to {far:g} m from "
                f"the centre, so the arena side must be more than {2 * far:g} m")
    try:
        scripts = team_scripts(args.script, args.robots)
        if args.target is not None:
            target = load_shape(args.target)
        else:
            target = script_target(args.script) if args.script in SCRIPTS else None
        bandwidth = None if args.bandwidth == "instant" else args.bandwidth
        arena = args.arena
        if arena is None:
            arena = 4.0 if args.script in MASTER_ONLY else 3.0 if args.robots >= 12 else 2.0
        trial = run_trial(scripts, args.robots, target, args.seed, args.time, args.render,
                          bandwidth=bandwidth, arena=arena)
    except (ScriptError, ShapeError) as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except (ValueError, TypeError, OSError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    result = {"formed": trial.formed, "seconds": trial.seconds, "copies": trial.copies,
              "graph": trial.graph, "bad_frames": trial.bad_frames, "script": args.script,
              "robots": args.robots, "seed": args.seed, "arena": arena}
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:>8}: {v}")
    return 0 if trial.formed else 1


if __name__ == "__main__":
    raise SystemExit(main())
