"""The command line: `python -m evolve` runs an experiment; reevaluate, replay, bench are sub-commands."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from evolve.config import BACKENDS, LAYOUTS, RANKS, TASKS, ConfigError, EvolveConfig

__all__ = ["main"]

_COMMANDS = ("run", "reevaluate", "replay", "bench", "sweep", "matrix", "damage", "anova")


_RESUME_FLAGS = ("generations", "workers", "backend", "quiet")
"""What ``--resume`` may be given with: the run's length and where it runs now."""


def _run_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m evolve",
                                description="Evolve a HyperNEAT construction controller. "
                                            "Other commands: " + ", ".join(_COMMANDS[1:]))
    p.add_argument("--task", default="level3", help=f"one of {', '.join(TASKS)}")
    p.add_argument("--morphology", default="3", help="1-5 or a name such as sectors-3-r20")
    p.add_argument("--generations", type=int, default=None,
                   help=f"default {EvolveConfig.generations} (the paper's: 100); with --resume, "
                   "extends the run")
    p.add_argument("--population", type=int, default=150)
    p.add_argument("--lifetimes", type=int, default=5, help="lifetimes per genome a generation")
    p.add_argument("--steps", type=int, default=None,
                   help="steps per lifetime (default: the task's, 1000; watson 120)")
    p.add_argument("--robots", type=int, default=None,
                   help="robots per team (default: the task's, 15; watson 30)")
    p.add_argument("--layouts", default="new", choices=LAYOUTS,
                   help="new layouts every generation (default), or the same ones all run as "
                        "in the papers")
    p.add_argument("--validation-lifetimes", type=int, default=EvolveConfig.validation_lifetimes,
                   metavar="N", help="held-out layouts a generation the champion is chosen on (0: "
                                     "best training fitness)")
    p.add_argument("--validation-top", type=int, default=EvolveConfig.validation_top, metavar="K",
                   help="best genomes of each generation scored on its held-out layouts, with the "
                        "contenders")
    p.add_argument("--validation-pool", type=int, default=EvolveConfig.validation_pool,
                   metavar="K", help="contenders (the champion among them) scored again on every "
                                     "generation's held-out layouts")
    p.add_argument("--validation-confirm", type=int, default=EvolveConfig.validation_confirm,
                   metavar="N", help="held-out sets a genome needs before it can become the "
                                     "champion")
    p.add_argument("--validation-rank", default=EvolveConfig.validation_rank, choices=RANKS,
                   help="the crown goes to the best running held-out mean less one standard "
                        "error (lcb), or to the best mean")
    p.add_argument("--race-top", type=int, default=0, metavar="K",
                   help="best K genomes of each generation re-scored on --race-lifetimes more "
                        "layouts before breeding (0: off)")
    p.add_argument("--race-lifetimes", type=int, default=10, metavar="N",
                   help="extra layouts each raced genome runs")
    p.add_argument("--max-weight", type=float, default=EvolveConfig.max_weight,
                   help="largest substrate weight (the CPPN's output scale; default 1.5, the "
                        "spec's 5.0 saturates the network)")
    p.add_argument("--threshold", type=float, default=0.2,
                   help="CPPN expression threshold: links with |w| below it are absent")
    p.add_argument("--carry-fitness", action=argparse.BooleanOptionalAction, default=False,
                   help="elites average their training fitness over every generation they ran")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (0, the default: all cores); with --resume, where it "
                        "runs now (the result is the same)")
    p.add_argument("--backend", default=None, choices=BACKENDS,
                   help="default processes; with --resume, as --workers")
    p.add_argument("--run-dir", default=None, help="default runs/<task>-m<M>-s<seed>-<time>")
    p.add_argument("--resume", default=None, metavar="DIR", help="carry on a killed run")
    p.add_argument("--neat-config", default=None, metavar="FILE",
                   help="a neat config file, or a shipped one by name: default (heritable "
                        "mutations) or paper (Putter & Nitschke's rates)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _cmd_run(argv: list[str]) -> int:
    from evolve.loop import default_run_dir, run

    parser = _run_parser()
    args = parser.parse_args(argv)
    if args.resume:
        fixed = [a for a in parser._actions if a.dest not in (*_RESUME_FLAGS, "resume", "help")
                 and getattr(args, a.dest) != a.default]
        if fixed:  # silently running the recorded settings instead would surprise
            allowed = ", ".join("--" + name for name in _RESUME_FLAGS)
            raise ConfigError(f"{fixed[0].option_strings[0]} cannot change a run being resumed "
                              f"(its settings are in {args.resume}/config.toml); with --resume "
                              f"give only {allowed}")
        print(f"resuming {args.resume}", file=sys.stderr)
        result = run(None, args.resume, resume=True, generations=args.generations,
                     progress=not args.quiet, workers=args.workers, backend=args.backend)
    else:
        config = EvolveConfig(task=args.task, morphology=args.morphology,
                              generations=(EvolveConfig.generations if args.generations is None
                                           else args.generations),
                              population=args.population,
                              lifetimes=args.lifetimes, steps=args.steps, robots=args.robots,
                              layouts=args.layouts,
                              validation_lifetimes=args.validation_lifetimes,
                              validation_top=args.validation_top,
                              validation_pool=args.validation_pool,
                              validation_confirm=args.validation_confirm,
                              validation_rank=args.validation_rank,
                              race_top=args.race_top, race_lifetimes=args.race_lifetimes,
                              carry_fitness=args.carry_fitness,
                              max_weight=args.max_weight, threshold=args.threshold,
                              seed=args.seed, workers=0 if args.workers is None else args.workers,
                              backend=args.backend or "processes",
                              neat_config=args.neat_config)
        from hyperneat.neat_config import load

        load(config.neat_config, coadaptive=config.coadaptive)  # bad configs fail before we start
        run_dir = Path(args.run_dir) if args.run_dir else default_run_dir(config)
        print(f"run directory: {run_dir}", file=sys.stderr)
        result = run(config, run_dir, progress=not args.quiet)
    stats = result.stats
    print(f"{result.path}: {len(stats)} generations, best fitness "
          f"{stats.best_fitness.max():.4f}, champion {result.path / 'champion.json'}")
    return 0


def _cmd_reevaluate(argv: list[str]) -> int:
    from evolve.reevaluate import reevaluate, summary
    from swarmenv.controllers import BASELINES

    p = argparse.ArgumentParser(prog="python -m evolve reevaluate",
                                description="Run a champion on other morphologies.")
    p.add_argument("run_dir")
    p.add_argument("--morphologies", default="1,2,3,4,5")
    p.add_argument("--lifetimes", type=int, default=20)
    p.add_argument("--steps", type=int, default=None, help="default: the run's steps")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--baselines", default=",".join(BASELINES),
                   help="baselines to run beside the champion on the same layouts ('' for none)")
    args = p.parse_args(argv)
    baselines = [b.strip() for b in args.baselines.split(",") if b.strip()]
    unknown = sorted(set(baselines) - set(BASELINES))
    if unknown:
        raise ConfigError(f"unknown baseline(s) {', '.join(unknown)}; valid: {', '.join(BASELINES)}")
    table = reevaluate(args.run_dir, [m.strip() for m in args.morphologies.split(",") if m.strip()],
                       args.lifetimes, args.steps, args.workers, baselines=baselines)
    from evolve.loop import load_run

    own = load_run(args.run_dir).config.morphology
    info = summary(table, own)
    bases = list(info["baselines"])
    print(f"{'morphology':<16} {'champion':>8} {'std':>8}" + "".join(f" {b:>8}" for b in bases))
    for m, mean in info["mean"].items():
        mark = "  (evolved on)" if m == own else ""
        row = "".join(f" {info['baselines'][b].get(m, float('nan')):>8.4f}" for b in bases)
        print(f"{m:<16} {mean:>8.4f} {info['std'][m]:>8.4f}{row}{mark}")
    if info.get("welch_vs_reactive"):
        w = info["welch_vs_reactive"]
        print(f"champion vs reactive on morphology {own}: t = {w['t']:.3f}, p = {w['p']:.4g}; "
              f"learned: {info['learned']}")
    if "welch_own_vs_others" in info:
        w = info["welch_own_vs_others"]
        print(f"Welch t-test, own vs others: t = {w['t']:.3f}, p = {w['p']:.4g}")
    if "verdict" in info:
        print(f"verdict: {info['verdict']}")
    print(f"wrote {Path(args.run_dir) / 'reevaluation.csv'}, reevaluation.png, reevaluation.json")
    return 0


def _cmd_replay(argv: list[str]) -> int:
    from evolve.replay import replay

    p = argparse.ArgumentParser(prog="python -m evolve replay",
                                description="Render one lifetime of a champion.")
    p.add_argument("run_dir")
    p.add_argument("--morphology", default=None)
    p.add_argument("--out", default=None, help="a .gif or .mp4 file")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=None)
    args = p.parse_args(argv)
    print(f"wrote {replay(args.run_dir, args.morphology, args.out, args.seed, args.steps)}")
    return 0


def _cmd_bench(argv: list[str]) -> int:
    from evolve.bench import bench

    p = argparse.ArgumentParser(prog="python -m evolve bench",
                                description="Time one generation: fast path against naive path.")
    p.add_argument("--task", default="level3")
    p.add_argument("--morphology", default="1")
    p.add_argument("--population", type=int, default=150)
    p.add_argument("--lifetimes", type=int, default=5)
    p.add_argument("--steps", type=int, default=None, help="steps per lifetime (default 100; "
                   "1000 with --generation)")
    p.add_argument("--generation", action="store_true",
                   help="time one default generation: 150 genomes x 5 lifetimes x 1000 steps")
    p.add_argument("--workers", type=int, default=0, help="fast-path processes (0: all cores)")
    p.add_argument("--backend", default="processes", choices=BACKENDS)
    p.add_argument("--naive-genomes", type=int, default=None,
                   help="lifetimes to time the naive path on (default 3; 1 with --generation)")
    args = p.parse_args(argv)
    EvolveConfig(task=args.task, morphology=args.morphology)  # validates both
    steps = args.steps or (1000 if args.generation else 100)
    naive = args.naive_genomes or (1 if args.generation else 3)
    bench(args.task, args.morphology, args.population, args.lifetimes, steps,
          workers=args.workers, naive_genomes=naive, backend=args.backend)
    return 0


def _cmd_sweep(argv: list[str]) -> int:
    from evolve.sweep import parse_seeds, sweep

    p = argparse.ArgumentParser(prog="python -m evolve sweep",
                                description="Run a grid of runs (task x morphology x seed), "
                                            "each re-evaluated on every morphology of the grid. "
                                            "The same command resumes a killed sweep.")
    p.add_argument("--tasks", default="level3", help=f"comma-separated, of {', '.join(TASKS)}")
    p.add_argument("--morphologies", default="1,2,3,4,5")
    p.add_argument("--seeds", default="0", help="e.g. 0-4 or 0,2,5")
    p.add_argument("--out", required=True, help="the sweep directory")
    p.add_argument("--generations", type=int, default=None,
                   help=f"default {EvolveConfig.generations}")
    p.add_argument("--population", type=int, default=None, help="default 150")
    p.add_argument("--lifetimes", type=int, default=None, help="default 5")
    p.add_argument("--steps", type=int, default=None, help="default: the task's")
    p.add_argument("--robots", type=int, default=None, help="default: the task's")
    p.add_argument("--layouts", default=None, choices=LAYOUTS)
    p.add_argument("--neat-config", default=None)
    p.add_argument("--validation-lifetimes", type=int, default=None, help="default 10")
    p.add_argument("--validation-top", type=int, default=None, help="default 3")
    p.add_argument("--validation-pool", type=int, default=None, help="default 6")
    p.add_argument("--validation-confirm", type=int, default=None, help="default 3")
    p.add_argument("--validation-rank", default=None, choices=RANKS, help="default lcb")
    p.add_argument("--race-top", type=int, default=None, help="default 0 (no racing)")
    p.add_argument("--race-lifetimes", type=int, default=None, help="default 10")
    p.add_argument("--reevaluation-lifetimes", type=int, default=20)
    p.add_argument("--workers", type=int, default=1, help="worker processes of each cell")
    p.add_argument("--parallel", type=int, default=0,
                   help="cells at once (0: as many as the cores, or Ray's CPUs, allow)")
    p.add_argument("--backend", default="processes", choices=BACKENDS,
                   help="ray: cells as Ray tasks on the cluster named by RAY_ADDRESS")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    split = [x.strip() for x in args.tasks.split(",") if x.strip()]
    morphs = [x.strip() for x in args.morphologies.split(",") if x.strip()]
    out = sweep(args.out, split, morphs, parse_seeds(args.seeds), parallel=args.parallel,
                cell_workers=args.workers, backend=args.backend,
                reevaluation_lifetimes=args.reevaluation_lifetimes, progress=not args.quiet,
                generations=args.generations, population=args.population,
                lifetimes=args.lifetimes, steps=args.steps, robots=args.robots,
                layouts=args.layouts, neat_config=args.neat_config,
                validation_lifetimes=args.validation_lifetimes, validation_top=args.validation_top,
                validation_pool=args.validation_pool, validation_confirm=args.validation_confirm,
                validation_rank=args.validation_rank,
                race_top=args.race_top, race_lifetimes=args.race_lifetimes)
    print(f"{out}: every cell finished; python -m evolve matrix {out}")
    return 0


def _cmd_matrix(argv: list[str]) -> int:
    from evolve.matrix import matrix

    p = argparse.ArgumentParser(prog="python -m evolve matrix",
                                description="The re-evaluation matrix of a sweep.")
    p.add_argument("sweep_dir")
    args = p.parse_args(argv)
    report = matrix(args.sweep_dir)
    for task, info in report["tasks"].items():
        cols = list(next(iter(info["means"].values())))
        print(f"{task}: mean fitness, evolved on (rows) x evaluated on (columns)")
        print(f"{'':<16}" + "".join(f" {c:>9}" for c in cols) + "  verdict")
        for r, row in info["means"].items():
            v = info["controllers"].get(r, {}).get("verdict", "")
            print(f"{r:<16}" + "".join(f" {'-' if x is None else f'{x:.4f}':>9}"
                                       for x in row.values()) + f"  {v}")
    print(f"wrote {Path(args.sweep_dir) / 'matrix.csv'} and per task matrix-, tests-, heatmap-, "
          "boxplot- files, matrix.json")
    return 0


def _cmd_damage(argv: list[str]) -> int:
    from evolve.damage import damage, damage_summary, damage_sweep

    p = argparse.ArgumentParser(prog="python -m evolve damage",
                                description="Re-run a champion (or every cell of a sweep) with "
                                            "sensors disabled, against itself intact.")
    p.add_argument("directory", help="a run directory or a sweep directory")
    p.add_argument("--counts", default="1,2,3", help="numbers of sensors to disable")
    p.add_argument("--draws", type=int, default=5, help="random sensor sets per count")
    p.add_argument("--lifetimes", type=int, default=20)
    p.add_argument("--seed", type=int, default=0, help="seeds the draws")
    p.add_argument("--workers", type=int, default=None)
    args = p.parse_args(argv)
    try:
        counts = [int(c) for c in args.counts.split(",") if c.strip()]
    except ValueError:
        raise ConfigError(f"bad --counts {args.counts!r}; write them as 1,2,3") from None
    directory = Path(args.directory)
    if (directory / "sweep.toml").is_file():
        table = damage_sweep(directory, counts, args.draws, args.lifetimes, args.seed,
                             args.workers)
        means = table.groupby(["task", "evolved_on", "disabled"])["fitness"].mean().unstack()
        print(means.to_string(float_format=lambda x: f"{x:.4f}"))
        print(f"wrote {directory / 'damage.csv'} and damage-<task>.csv")
        return 0
    info = damage_summary(damage(directory, counts, args.draws, args.lifetimes, args.seed,
                                 args.workers))
    print(f"{'disabled':>8} {'mean':>8} {'sd':>8} {'n':>5} {'p_holm':>8}")
    for k, row in info["counts"].items():
        print(f"{k:>8} {row['mean']:>8.4f} {row['sd'] or float('nan'):>8.4f} {row['n']:>5} "
              f"{row.get('p_holm', float('nan')):>8.4g}")
    print(f"wrote {directory / 'damage.csv'}, damage.json, damage.png")
    return 0


def _cmd_anova(argv: list[str]) -> int:
    from evolve.minimal import anova

    p = argparse.ArgumentParser(prog="python -m evolve anova",
                                description="Two-way ANOVA (sensor count x range) of a sweep "
                                            "over sectors-N-rR morphologies.")
    p.add_argument("sweep_dir")
    p.add_argument("--response", default="fitness", choices=["fitness", "best_fitness"],
                   help="champion on new layouts (default) or best training fitness")
    args = p.parse_args(argv)
    report = anova(args.sweep_dir, args.response)
    for task, info in report["tasks"].items():
        print(f"{task}: {info['runs']} runs, best sensor count {info['best_sensor_count']}")
        for term, row in (info["anova"] or {}).items():
            print(f"  {term:<16} F = {row['F'] if row['F'] is not None else float('nan'):.3f}"
                  f"  p = {row['p'] if row['p'] is not None else float('nan'):.4g}")
    print(f"wrote {Path(args.sweep_dir) / 'minimal.csv'}, anova-<task>.csv, minimal.json")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (2 for bad input)."""
    from evolve.loop import RunDirError
    from hyperneat.neat_config import NeatConfigError

    argv = list(sys.argv[1:] if argv is None else argv)
    command = argv.pop(0) if argv and argv[0] in _COMMANDS else "run"
    handler = {"run": _cmd_run, "reevaluate": _cmd_reevaluate, "replay": _cmd_replay,
               "bench": _cmd_bench, "sweep": _cmd_sweep, "matrix": _cmd_matrix,
               "damage": _cmd_damage, "anova": _cmd_anova}[command]
    try:
        return handler(argv)
    except (ConfigError, NeatConfigError, RunDirError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # e.g. a morphology name, a run without a champion
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: every finished generation is checkpointed; carry on with "
              "python -m evolve --resume <run directory>", file=sys.stderr)
        return 130
