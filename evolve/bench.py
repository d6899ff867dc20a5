"""``python -m evolve bench``: one generation's evaluation, fast path against the straightforward path."""

from __future__ import annotations

import json
import time

import neat
import numpy as np

import swarmenv
from evolve.evaluation import Evaluator, generation_seeds
from hyperneat.neat_config import load
from hyperneat.reference import reference_network
from swarmenv.morphologies import get

__all__ = ["bench"]


def _population(config: neat.Config, n: int, seed: int) -> list[neat.DefaultGenome]:
    config.pop_size = n
    pop = neat.Population(config, seed=seed)
    genomes = list(pop.population.values())
    for g in genomes:  # some structure, as after a few generations
        for _ in range(10):
            g.mutate(config.genome_config)
    return genomes


def _naive(task: str, morphology: str, robots: int, steps: int, genomes, config, evaluator,
           seed: int) -> tuple[float, int]:
    """The PettingZoo face one world at a time, a per-link-queried network per robot."""
    n_steps = 0
    t0 = time.perf_counter()
    for i, genome in enumerate(genomes):
        flags = evaluator.flags([genome])
        net = reference_network(genome, config, evaluator.substrate,
                                None if flags is None else flags[0])
        env = swarmenv.parallel_env(f"construction-{task}", morphology=evaluator.morphology,
                                    n_robots=robots, lifetime=steps)
        obs, _ = env.reset(seed=seed + i)
        while env.agents:
            actions = {a: np.array(net.activate(obs[a].tolist())) for a in env.agents}
            obs, *_ = env.step(actions)
            n_steps += 1
    return time.perf_counter() - t0, n_steps * robots


def _fast(task, morphology, robots, steps, workers, genomes, config, lifetimes, seed,
          backend: str = "processes") -> tuple[float, float]:
    """Seconds of the start-up (workers, JIT caches: paid once a run) and of one generation."""
    t0 = time.perf_counter()
    with Evaluator(task, morphology, robots, steps, workers, backend) as ev:
        ev.evaluate(genomes[:max(1, ev.workers)], config, generation_seeds(seed, 0, 1))
        t1 = time.perf_counter()
        ev.evaluate(genomes, config, generation_seeds(seed, 1, lifetimes))
        return t1 - t0, time.perf_counter() - t1


def bench(task: str = "level3", morphology: str = "1", population: int = 150, lifetimes: int = 5,
          steps: int = 100, robots: int = 15, workers: int = 0, naive_genomes: int = 3,
          seed: int = 0, backend: str = "processes") -> dict:
    """Time both paths and return the figures (also printed as a table and a JSON line).

    The fast path runs as evolution runs it, on ``workers`` processes or Ray actors (0: every
    core, the default of ``python -m evolve``), and also in one process; its start-up (worker
    processes or Ray, JIT caches) is timed apart. The straightforward path is one process by
    nature and is timed on ``naive_genomes`` lifetimes (at least 1).
    """
    import os

    if backend == "processes":
        workers = workers or os.cpu_count() or 1
    coadaptive = get(morphology).enabled is not None
    config = load(coadaptive=coadaptive)
    genomes = _population(config, population, seed)
    startup_s, fast_s = _fast(task, morphology, robots, steps, workers, genomes, config,
                              lifetimes, seed, backend)
    one_s = fast_s if workers == 1 else _fast(task, morphology, robots, steps, 1, genomes, config,
                                                lifetimes, seed)[1]
    with Evaluator(task, morphology, robots, steps, 1) as ev:
        naive_s, naive_robot_steps = _naive(task, morphology, robots, steps,
                                            genomes[:max(1, naive_genomes)], config, ev, seed)
    fast_robot_steps = population * lifetimes * steps * robots
    naive_rate = naive_robot_steps / naive_s
    result = {
        "task": task, "morphology": morphology, "population": population, "lifetimes": lifetimes,
        "steps": steps, "robots": robots, "backend": backend, "workers": workers,
        "startup_seconds": startup_s,
        "fast_seconds": fast_s,
        "fast_robot_steps_per_s": fast_robot_steps / fast_s,
        "fast_one_process_seconds": one_s,
        "fast_one_process_robot_steps_per_s": fast_robot_steps / one_s,
        "naive_lifetimes_timed": naive_genomes,
        "naive_robot_steps": naive_robot_steps,
        "naive_robot_steps_per_s": naive_rate,
        "naive_generation_seconds_estimate": fast_robot_steps / naive_rate,
    }
    result["speedup"] = result["fast_robot_steps_per_s"] / naive_rate
    result["speedup_one_process"] = result["fast_one_process_robot_steps_per_s"] / naive_rate
    print(f"one generation: {population} genomes × {lifetimes} lifetimes × {steps} steps, "
          f"{robots} robots, {task}, morphology {morphology}")
    print(f"{'path':<24} {'seconds':>10} {'robot-steps/s':>15} {'speed-up':>9}")
    print(f"{f'fast, {workers} processes':<24} {fast_s:>10.2f} "
          f"{result['fast_robot_steps_per_s']:>15.0f} {result['speedup']:>8.1f}x")
    print(f"{'fast, 1 process':<24} {one_s:>10.2f} "
          f"{result['fast_one_process_robot_steps_per_s']:>15.0f} "
          f"{result['speedup_one_process']:>8.1f}x")
    print(f"{'naive (estimated)':<24} {result['naive_generation_seconds_estimate']:>10.2f} "
          f"{naive_rate:>15.0f} {1.0:>8.1f}x   (timed on {naive_genomes} lifetimes)")
    print(f"start-up of the fast path (workers, JIT caches; once a run): {startup_s:.2f} s")
    print(json.dumps(result))
    return result
