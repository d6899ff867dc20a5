"""Why evolution did (not) learn: layout noise, heritability of CPPN mutations, and the substrate's reach.

Usage:
  python experiments/learning_diagnostics.py noise --task level3 --morphology 3 [--run RUN]
  python experiments/learning_diagnostics.py heritability --task level1 --presets default,paper
  python experiments/learning_diagnostics.py direct --task level3 --generations 50  # .[experiments]
  python experiments/learning_diagnostics.py expression --morphology 3
  python experiments/learning_diagnostics.py reactive --task level1 --morphology 3

`noise` scores the same genomes (generation 0, or a run's last checkpointed population and its
champion) on two independent sets of layouts and prints their rank correlation, and with a
run where its champion ranks in its population; `heritability` mutates the
30 best genomes of generation 0 four times each under each neat preset and compares children
with parents on the same layouts; `direct` optimises the substrate weights themselves with
CMA-ES on the same batched evaluation, to see whether the network can express a controller
that beats the baselines (if it can, the search is at fault, not the representation);
`expression` says what share of generation 0's substrate weights is expressed and how its
networks drive with nothing in sight; `reactive` tunes the reactive baseline (gain, wander
turn, turn while pushing) on 20 layouts of its own and runs the best and the stock one on the
20 test layouts, to see how far hand-tuning the baseline gets. Each prints a table and one
JSON line; figures are on layouts no run trains on.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import random
import time

import neat
import numpy as np
import torch
from scipy import stats

from evolve.config import EvolveConfig
from evolve.evaluation import Evaluator, generation_seeds
from evolve.reevaluate import REEVALUATION_STREAM, baseline_lifetimes
from hyperneat.neat_config import PRESETS, load
from hyperneat.substrate import SubstrateWeights

NOISE_STREAM = 500_000
"""Layout streams of these diagnostics: apart from training, held-out and re-evaluation ones."""


def _scale(args) -> tuple[float, float]:
    """The expression threshold and weight scale: the run's, or 0.2 and ``--max-weight``."""
    if args.run:
        from evolve.loop import load_run

        cfg = load_run(args.run).config
        return cfg.threshold, cfg.max_weight
    return 0.2, args.max_weight


def _population(args) -> tuple[list[neat.DefaultGenome], neat.Config, str]:
    if args.run:
        from evolve import checkpoint
        from evolve.loop import load_run

        run = load_run(args.run)
        last = checkpoint.latest(run.path / "checkpoints")
        pop, _ = checkpoint.restore(last, run.neat_config)
        genomes = list(pop.population.values())
        if run.champion is not None:  # last: its ranks are reported
            genomes = [g for g in genomes if g.key != run.champion.key] + [run.champion]
        return genomes, run.neat_config, f"{last.name} of {run.path}"
    config = load(args.preset)
    config.pop_size = args.population
    return list(neat.Population(config, seed=args.seed).population.values()), config, "generation 0"


def noise(args) -> dict:
    genomes, config, what = _population(args)
    with Evaluator(args.task, args.morphology, 15, args.steps, args.workers, "processes",
                   *_scale(args)) as ev:
        a, _ = ev.evaluate(genomes, config, generation_seeds(args.seed, NOISE_STREAM, args.lifetimes))
        b, _ = ev.evaluate(genomes, config, generation_seeds(args.seed, NOISE_STREAM + 1, args.lifetimes))
    a, b = a.mean(axis=1), b.mean(axis=1)
    top = np.argsort(-a)[:10]
    result = {"experiment": "noise", "task": args.task, "morphology": args.morphology,
              "population": what, "genomes": len(genomes), "lifetimes": args.lifetimes,
              "spearman": float(stats.spearmanr(a, b).statistic),
              "spearman_top_half": float(stats.spearmanr(a[a >= np.median(a)],
                                                         b[a >= np.median(a)]).statistic),
              "share_zero": float((a == 0).mean()), "mean": float(a.mean()),
              "top10_on_a": a[top].round(4).tolist(), "top10_on_b": b[top].round(4).tolist()}
    print(f"{what}, {args.task}, morphology {args.morphology}: {len(genomes)} genomes on two sets of "
          f"{args.lifetimes} layouts")
    print(f"rank correlation {result['spearman']:.3f} (top half {result['spearman_top_half']:.3f}), "
          f"{100 * result['share_zero']:.0f} % score 0")
    print("the 10 best on set A:", result["top10_on_a"], "\n       on set B:", result["top10_on_b"])
    if args.run:
        result.update({"champion_a": float(a[-1]), "champion_b": float(b[-1]),
                       "champion_rank_a": int((a > a[-1]).sum()) + 1,
                       "champion_rank_b": int((b > b[-1]).sum()) + 1,
                       "best_on_a_scores_on_b": float(b[top[0]])})
        print(f"the run's champion: {a[-1]:.4f} on A (rank {result['champion_rank_a']}), "
              f"{b[-1]:.4f} on B (rank {result['champion_rank_b']}); the best on A scores "
              f"{b[top[0]]:.4f} on B")
    return result


def expression(args) -> dict:
    if args.run:  # the run's champion, with the run's own substrate settings
        from evolve.loop import load_run

        run = load_run(args.run)
        genomes, config, morphology = [run.champion], run.neat_config, run.config.morphology
        threshold, max_weight, what = run.config.threshold, run.config.max_weight, f"champion of {args.run}"
    else:
        config = load(args.preset)
        config.pop_size = args.population
        genomes = list(neat.Population(config, seed=args.seed).population.values())
        morphology, threshold, max_weight = args.morphology, 0.2, args.max_weight
        what = f"generation 0 ({args.preset}, {len(genomes)} genomes)"
    ev = Evaluator("level1", morphology, 15, args.steps, 1, "processes", threshold, max_weight)
    w = ev.weights(genomes, config)
    flat = torch.cat([w.w_ih.flatten(1), w.w_ho.flatten(1)], 1).numpy()
    x = torch.zeros(len(genomes), 1, w.w_ih.shape[1], dtype=w.w_ih.dtype)
    h = torch.sigmoid(4.9 * (torch.bmm(x, w.w_ih) + w.b_h[:, None, :]))
    out = torch.sigmoid(4.9 * (torch.bmm(h, w.w_ho) + w.b_o[:, None, :]))[:, 0].numpy()
    drive = 2 * out - 1  # wheel drive with nothing in sight
    ahead, turn = drive.mean(1), drive[:, 1] - drive[:, 0]
    gap = np.abs(out[:, 0] - out[:, 1])
    result = {"experiment": "expression", "morphology": morphology, "of": what,
              "max_weight": max_weight, "genomes": len(genomes),
              "expressed": float((flat != 0).mean()),
              "nothing_expressed": float((np.abs(flat).sum(1) == 0).mean()),
              # a saturated output is 0 or 1: full reverse or full forward
              "graded_outputs": float(((out > 0.1) & (out < 0.9)).mean()),
              "blind_forward": float((ahead > 0.2).mean()),
              "blind_backward": float((ahead < -0.2).mean()),
              "blind_spinning": float((np.abs(turn) > 1).mean()),
              "blind_still": float((np.abs(drive) < 0.2).all(1).mean()),
              # both wheels forward, one slower: the search circle of the tuned reactive baseline
              "blind_arc": float(((out > 0.55).all(1) & (gap > 0.1) & (gap < 0.45)).mean()),
              "blind_wheels": out.mean(0).round(3).tolist()}
    print(f"{what}, morphology {morphology}, max weight {max_weight}: "
          f"{100 * result['expressed']:.0f} % of substrate weights expressed, "
          f"{100 * result['nothing_expressed']:.0f} % of genomes express none, "
          f"{100 * result['graded_outputs']:.0f} % of wheel outputs graded (0.1-0.9)")
    print("with nothing in sight: " + ", ".join(
        f"{k[6:]} {100 * v:.0f} %" for k, v in result.items()
        if k.startswith("blind_") and k != "blind_wheels"))
    return result


def reactive(args) -> dict:
    import itertools

    import swarmenv
    from swarmenv.controllers import Reactive, run_lifetimes

    class Tuned(Reactive):
        """The reactive baseline, turning while its colour-proximity sensor reads a pushed block."""

        def __init__(self, morphology, gain, wander_turn, push_turn):
            super().__init__(morphology, gain=gain, wander_turn=wander_turn)
            self.push_turn = push_turn
            self.cp = np.flatnonzero(self.types == "colour_proximity")

        def act(self, obs):
            out = super().act(obs)
            if len(self.cp):
                pushing = obs[..., self.cp[0]] > 0.97  # a block at the robot's front
                out[pushing, 0], out[pushing, 1] = 1.0, 1.0 - self.push_turn
            return out

    tuning = generation_seeds(args.seed, NOISE_STREAM + 2, 20)
    test = generation_seeds(args.seed, REEVALUATION_STREAM, 20)
    env = swarmenv.batched_env(f"construction-{args.task}", n_worlds=20,
                               morphology=args.morphology, lifetime=args.steps)
    rows = []
    for gain, wander, push in itertools.product((2.0, 4.0), (0.05, 0.15, 0.3, 0.5, 0.8), (0.0, 0.1)):
        fit = run_lifetimes(env, Tuned(args.morphology, gain, wander, push), seed=tuning).fitness
        rows.append({"gain": gain, "wander_turn": wander, "push_turn": push,
                     "tuning_mean": float(fit.mean())})
    best = max(rows, key=lambda r: r["tuning_mean"])
    on_test = {}
    for name, r in (("stock", {"gain": 2.0, "wander_turn": 0.15, "push_turn": 0.0}), ("best", best)):
        fit = run_lifetimes(env, Tuned(args.morphology, r["gain"], r["wander_turn"], r["push_turn"]),
                            seed=test).fitness
        on_test[name] = {"mean": float(fit.mean()), "sd": float(fit.std(ddof=1))}
    print(f"{args.task}, morphology {args.morphology}: {len(rows)} tuned reactive controllers "
          f"on 20 tuning layouts, the best of them and the stock one on the 20 test layouts")
    print(f"tuning layouts: {min(r['tuning_mean'] for r in rows):.4f} to {best['tuning_mean']:.4f} "
          f"(gain {best['gain']}, wander turn {best['wander_turn']}, push turn {best['push_turn']})")
    print(f"test layouts: stock {on_test['stock']['mean']:.4f} ± {on_test['stock']['sd']:.4f}, "
          f"best {on_test['best']['mean']:.4f} ± {on_test['best']['sd']:.4f}")
    return {"experiment": "reactive", "task": args.task, "morphology": args.morphology,
            "rows": rows, "best": best, "test": on_test}


def heritability(args) -> dict:
    rows = []
    for preset in args.presets.split(","):
        config = load(preset)
        config.pop_size = args.population
        genomes = list(neat.Population(config, seed=args.seed).population.values())
        with Evaluator(args.task, args.morphology, 15, args.steps, args.workers, "processes",
                       0.2, args.max_weight) as ev:
            a, _ = ev.evaluate(genomes, config, generation_seeds(args.seed, NOISE_STREAM, args.lifetimes))
            parents = [genomes[i] for i in np.argsort(-a.mean(axis=1))[:30]]
            seeds_b = generation_seeds(args.seed, NOISE_STREAM + 1, args.lifetimes)
            p, _ = ev.evaluate(parents, config, seeds_b)
            random.seed(args.seed)
            children = []
            for parent in parents:
                for _ in range(4):
                    child = copy.deepcopy(parent)
                    child.mutate(config.genome_config)
                    children.append(child)
            c, _ = ev.evaluate(children, config, seeds_b)
        p, c = p.mean(axis=1), c.mean(axis=1).reshape(30, 4)
        rows.append({"preset": preset, "parents_mean": float(p.mean()),
                     "child_over_parent": float(c.mean() / max(p.mean(), 1e-12)),
                     "children_below_half_parent": float((c < 0.5 * p[:, None]).mean()),
                     "children_zero": float((c == 0).mean())})
    print(f"{args.task}, morphology {args.morphology}: the 30 best of generation 0, 4 children "
          f"each, parents and children on the same {args.lifetimes} new layouts")
    print(f"{'preset':<10} {'parents':>8} {'child/parent':>13} {'< half':>7} {'zero':>6}")
    for r in rows:
        print(f"{r['preset']:<10} {r['parents_mean']:>8.3f} {r['child_over_parent']:>13.2f} "
              f"{r['children_below_half_parent']:>7.2f} {r['children_zero']:>6.2f}")
    return {"experiment": "heritability", "task": args.task, "morphology": args.morphology,
            "lifetimes": args.lifetimes, "rows": rows}


def direct(args) -> dict:
    try:
        import cma
    except ImportError as exc:
        raise SystemExit("the direct experiment needs CMA-ES: pip install cma") from exc
    ev = Evaluator(args.task, args.morphology, 15, args.steps, args.workers, "processes",
                   0.2, args.max_weight)
    n = ev.substrate.n_inputs
    sizes = (n * n, n, 2 * n, 2)
    bound = ev.substrate.max_weight

    def weights(xs) -> SubstrateWeights:
        xs = np.clip(np.asarray(xs, dtype=np.float64), -bound, bound)
        parts = np.split(xs, np.cumsum(sizes)[:-1], axis=1)
        g = len(xs)
        return SubstrateWeights(torch.tensor(parts[0].reshape(g, n, n)), torch.tensor(parts[1]),
                                torch.tensor(parts[2].reshape(g, n, 2)), torch.tensor(parts[3]))

    test = generation_seeds(args.seed, REEVALUATION_STREAM, 20)
    base = baseline_lifetimes(args.task, args.morphology, 15, args.steps, test, args.seed)
    es = cma.CMAEvolutionStrategy(np.zeros(sum(sizes)), 1.5,
                                  {"seed": args.seed + 1, "popsize": 16, "verbose": -9})
    history, t0 = [], time.perf_counter()
    print(f"{args.task}, morphology {args.morphology}: CMA-ES on {sum(sizes)} substrate weights, "
          f"16 a generation, {args.lifetimes} new layouts each; the mean on 20 test layouts")
    print("baselines on the test layouts: " + ", ".join(f"{k} {v[0].mean():.4f}" for k, v in base.items()))
    for gen in range(args.generations):
        xs = es.ask()
        fit, _ = ev.evaluate_weights(weights(xs), None, generation_seeds(args.seed, gen, args.lifetimes))
        es.tell(xs, list(-fit.mean(axis=1)))
        if (gen + 1) % 10 == 0 or gen + 1 == args.generations:
            tf, _ = ev.evaluate_weights(weights([es.mean]), None, test)
            history.append({"generation": gen + 1, "test_mean": float(tf.mean()),
                            "test_std": float(tf.std()), "seconds": time.perf_counter() - t0})
            print(f"generation {gen + 1:>4}: {tf.mean():.4f} ± {tf.std():.4f}", flush=True)
    ev.close()
    p = stats.ttest_ind(tf[0], base["reactive"][0], equal_var=False).pvalue
    print(f"last mean against reactive: Welch p = {p:.3g}")
    return {"experiment": "direct", "task": args.task, "morphology": args.morphology,
            "baselines": {k: float(v[0].mean()) for k, v in base.items()}, "history": history,
            "welch_p_vs_reactive": float(p)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("experiment", choices=["noise", "heritability", "direct", "expression",
                                          "reactive"])
    p.add_argument("--task", default="level3")
    p.add_argument("--morphology", default="3")
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--lifetimes", type=int, default=5)
    p.add_argument("--population", type=int, default=150)
    p.add_argument("--generations", type=int, default=50, help="direct: CMA-ES generations")
    p.add_argument("--preset", default="default",
                   help=f"noise, expression: neat preset ({', '.join(PRESETS)}) or config file")
    p.add_argument("--max-weight", type=float, default=EvolveConfig.max_weight,
                   help="largest substrate weight (direct: the bound of the CMA-ES search)")
    p.add_argument("--presets", default="paper,default", help="heritability: presets to compare")
    p.add_argument("--run", default=None, help="noise: a run directory (its last population); "
                   "expression: its champion")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=0, help="worker processes (0: all cores)")
    args = p.parse_args()
    args.workers = args.workers or os.cpu_count() or 1
    result = {"noise": noise, "heritability": heritability, "direct": direct,
              "expression": expression, "reactive": reactive}[args.experiment](args)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
