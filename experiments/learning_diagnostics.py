"""Why evolution did (not) learn: layout noise, heritability of CPPN mutations, and the substrate's reach.

Usage:
  python experiments/learning_diagnostics.py noise --task level3 --morphology 3 [--run RUN]
  python experiments/learning_diagnostics.py heritability --task level1 --presets default,paper
  python experiments/learning_diagnostics.py direct --task level3 --generations 50  # .[experiments]

`noise` scores the same genomes (generation 0, or a run's last checkpointed population) on
two independent sets of layouts and prints their rank correlation; `heritability` mutates the
30 best genomes of generation 0 four times each under each neat preset and compares children
with parents on the same layouts; `direct` optimises the substrate weights themselves with
CMA-ES on the same batched evaluation, to see whether the network can express a controller
that beats the baselines (if it can, the search is at fault, not the representation). Each
prints a table and one JSON line; figures are on layouts no run trains on.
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

from evolve.evaluation import Evaluator, generation_seeds
from evolve.reevaluate import REEVALUATION_STREAM, baseline_lifetimes
from hyperneat.neat_config import PRESETS, load
from hyperneat.substrate import SubstrateWeights

NOISE_STREAM = 500_000
"""Layout streams of these diagnostics: apart from training, held-out and re-evaluation ones."""


def _population(args) -> tuple[list[neat.DefaultGenome], neat.Config, str]:
    if args.run:
        from evolve import checkpoint
        from evolve.loop import load_run

        run = load_run(args.run)
        last = checkpoint.latest(run.path / "checkpoints")
        pop, _ = checkpoint.restore(last, run.neat_config)
        return list(pop.population.values()), run.neat_config, f"{last.name} of {run.path}"
    config = load(args.preset)
    config.pop_size = args.population
    return list(neat.Population(config, seed=args.seed).population.values()), config, "generation 0"


def noise(args) -> dict:
    genomes, config, what = _population(args)
    with Evaluator(args.task, args.morphology, 15, args.steps, args.workers) as ev:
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
    return result


def heritability(args) -> dict:
    rows = []
    for preset in args.presets.split(","):
        config = load(preset)
        config.pop_size = args.population
        genomes = list(neat.Population(config, seed=args.seed).population.values())
        with Evaluator(args.task, args.morphology, 15, args.steps, args.workers) as ev:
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
    ev = Evaluator(args.task, args.morphology, 15, args.steps, args.workers)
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
    p.add_argument("experiment", choices=["noise", "heritability", "direct"])
    p.add_argument("--task", default="level3")
    p.add_argument("--morphology", default="3")
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--lifetimes", type=int, default=5)
    p.add_argument("--population", type=int, default=150)
    p.add_argument("--generations", type=int, default=50, help="direct: CMA-ES generations")
    p.add_argument("--preset", default="default", choices=PRESETS, help="noise: neat preset")
    p.add_argument("--presets", default="paper,default", help="heritability: presets to compare")
    p.add_argument("--run", default=None, help="noise: a run directory (its last population)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=0, help="worker processes (0: all cores)")
    args = p.parse_args()
    args.workers = args.workers or os.cpu_count() or 1
    result = {"noise": noise, "heritability": heritability, "direct": direct}[args.experiment](args)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
