"""End-to-end runs of `python -m evolve` on tiny budgets: files, determinism, resume, re-evaluation."""

from __future__ import annotations

import json
import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import evolve
from evolve.cli import main

TINY = ["--task", "level3", "--generations", "3", "--population", "12", "--lifetimes", "2",
        "--steps", "100"]


def cli(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "evolve", *args], capture_output=True, text=True,
                          timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(proc.stderr)
    return proc


def stats_without_seconds(run_dir: Path) -> pd.DataFrame:
    return pd.read_csv(run_dir / "stats.csv").drop(columns="seconds")


@pytest.fixture(scope="module")
def run_m3(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("runs") / "m3"
    cli("--morphology", "3", *TINY, "--run-dir", str(d), "--quiet")  # all cores: processes
    return d


def test_a_run_writes_every_file(run_m3: Path):
    for name in ("config.toml", "neat.ini", "stats.csv", "champion.pkl", "champion.json",
                 "fitness.png"):
        assert (run_m3 / name).is_file(), name
    assert list((run_m3 / "checkpoints").glob("generation-*.pkl"))
    stats = pd.read_csv(run_m3 / "stats.csv")
    assert list(stats.columns) == ["generation", "best_fitness", "mean_fitness", "std_fitness",
                                   "validation_best", "champion_validation", "n_species",
                                   "seconds"]
    assert stats.generation.tolist() == [0, 1, 2]
    champion = json.loads((run_m3 / "champion.json").read_text())
    assert champion["nodes"] and champion["connections"]
    assert {n["activation"] for n in champion["nodes"]} <= {"sin", "gauss", "tanh", "clamped"}
    assert "sensor_flags" not in champion
    run = evolve.load_run(run_m3)
    assert run.config.morphology == "3" and run.config.population == 12
    assert run.champion is not None and len(run.stats) == 3
    assert (run_m3 / "fitness.png").read_bytes()[:4] == b"\x89PNG"


def test_the_champion_and_its_scores_are_what_an_independent_evaluation_gives(run_m3: Path):
    from evolve import checkpoint
    from evolve.evaluation import Evaluator
    from evolve.loop import training_seeds

    run = evolve.load_run(run_m3)
    cfg, info = run.config, json.loads((run_m3 / "champion.json").read_text())
    stats = pd.read_csv(run_m3 / "stats.csv")
    _, extra = checkpoint.restore(checkpoint.latest(run_m3 / "checkpoints"), run.neat_config)
    selector = extra["selector"]
    scored_in = selector.scored_in[run.champion.key]
    assert info["found"] in scored_in and scored_in[0] <= info["generation"]
    assert len(set(scored_in)) == len(scored_in) >= min(cfg.validation_confirm, len(stats))
    held_out = [s for gen in scored_in for s in selector.held_out_seeds(gen)]
    with Evaluator(cfg.task, cfg.morphology, cfg.robots, cfg.steps, 1) as ev:
        train, _ = ev.evaluate([run.champion], run.neat_config,
                               training_seeds(cfg, info["found"]))
        valid, _ = ev.evaluate([run.champion], run.neat_config, held_out)
    # its training fitness in the generation it was found, its held-out running mean
    assert info["fitness"] == pytest.approx(train.mean())
    assert info["validation_fitness"] == pytest.approx(valid.mean())
    assert stats.champion_validation.iloc[-1] == pytest.approx(valid.mean())
    assert len(held_out) == cfg.validation_lifetimes * len(scored_in)


def test_another_seed_gives_another_run(run_m3: Path, tmp_path: Path):
    other = tmp_path / "other-seed"
    cli("--morphology", "3", *TINY, "--run-dir", str(other), "--workers", "1", "--seed", "1",
        "--quiet")
    assert (run_m3 / "champion.json").read_text() != (other / "champion.json").read_text()


KILL_IN_GENERATION_2 = """
import os, signal, sys
import evolve.evaluation as ev
calls = {"n": 0}
original = ev.Evaluator.evaluate
def evaluate(self, genomes, config, seeds):
    calls["n"] += len(seeds) == 2  # training (2 lifetimes), not the 10 held-out layouts
    if calls["n"] == 3:  # generation 2: die mid-generation, as under `kill -9`
        os.kill(os.getpid(), signal.SIGKILL)
    return original(self, genomes, config, seeds)
ev.Evaluator.evaluate = evaluate
from evolve.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_a_run_killed_in_generation_2_resumes_to_the_same_result(run_m3: Path, tmp_path: Path):
    d = tmp_path / "killed"
    proc = subprocess.run([sys.executable, "-c", KILL_IN_GENERATION_2, "--morphology", "3", *TINY,
                           "--run-dir", str(d), "--workers", "1", "--quiet"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == -9
    assert len(pd.read_csv(d / "stats.csv")) == 2  # generations 0 and 1 were done
    cli("--resume", str(d), "--workers", "2", "--quiet")  # carried on elsewhere, as on a cluster
    assert evolve.load_run(d).config.workers == 2
    pd.testing.assert_frame_equal(stats_without_seconds(run_m3), stats_without_seconds(d))
    assert (run_m3 / "champion.json").read_text() == (d / "champion.json").read_text()
    assert (run_m3 / "champion.pkl").read_bytes() == (d / "champion.pkl").read_bytes()
    cli("--resume", str(d), "--generations", "4", "--quiet")  # a finished run can be extended
    assert len(pd.read_csv(d / "stats.csv")) == 4
    assert evolve.load_run(d).config.generations == 4


def test_reevaluate_and_replay(run_m3: Path, tmp_path: Path):
    import swarmenv
    from evolve.evaluation import env_morphology, generation_seeds
    from evolve.reevaluate import REEVALUATION_STREAM
    from hyperneat.cppn import TorchCPPN
    from hyperneat.network import SubstrateController
    from hyperneat.substrate import Substrate
    from swarmenv.controllers import make_baseline, run_lifetimes

    proc = cli("reevaluate", str(run_m3), "--morphologies", "1,3,4", "--lifetimes", "3",
               "--steps", "60")
    assert "Welch" in proc.stdout and "(evolved on)" in proc.stdout and "verdict:" in proc.stdout
    table = pd.read_csv(run_m3 / "reevaluation.csv", dtype={"morphology": str})
    assert list(table.columns) == ["controller", "morphology", "lifetime", "fitness", "n_A",
                                   "n_B", "n_C"]
    assert table.groupby(["controller", "morphology"]).size().to_dict() == {
        (c, m): 3 for c in ("champion", "forward", "random", "reactive") for m in ("1", "3", "4")}
    # the values are those of independent runs on the same new layouts
    run = evolve.load_run(run_m3)
    seeds = generation_seeds(run.config.seed, REEVALUATION_STREAM, 3)
    for m in ("1", "3"):
        env = swarmenv.batched_env("construction-level3", n_worlds=3, morphology=env_morphology(m),
                                   lifetime=60)
        w = Substrate(m, run.config.threshold, run.config.max_weight).weights(
            [TorchCPPN(run.champion, run.neat_config)])
        own = run_lifetimes(env, SubstrateController(w, [0, 0, 0]), seed=seeds).fitness
        got = table[(table.controller == "champion") & (table.morphology == m)].fitness
        np.testing.assert_allclose(got, own)
        reactive = run_lifetimes(env, make_baseline("reactive", m), seed=seeds).fitness
        got = table[(table.controller == "reactive") & (table.morphology == m)].fitness
        np.testing.assert_allclose(got, reactive)
    info = json.loads((run_m3 / "reevaluation.json").read_text())
    assert info["evolved_on"] == "3" and set(info["welch_own_vs_each"]) == {"1", "4"}
    assert set(info["baselines"]) == {"forward", "random", "reactive"}
    assert info["verdict"] in ("robust", "not robust", "undetermined", "no learning")
    if info["learned"] is False:  # 3 generations of 12 genomes rarely beat reactive
        assert info["verdict"] == "no learning" and info["morphologically_robust"] is None
    assert (run_m3 / "reevaluation.png").read_bytes()[:4] == b"\x89PNG"
    gif = tmp_path / "champion.gif"
    cli("replay", str(run_m3), "--morphology", "1", "--out", str(gif), "--steps", "30")
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_same_seed_gives_the_same_run_in_one_process_whatever_evaluation_does_to_random(
        run_m3: Path, tmp_path: Path, monkeypatch):
    """The same run in this process (``run_m3`` ran on worker processes) while evaluation
    draws from and reseeds Python's global ``random``, which neat-python breeds from (as
    ``ray.init`` does): nothing changes."""
    import random

    from evolve.evaluation import Evaluator

    original = Evaluator.evaluate

    def evaluate(self, genomes, config, seeds):
        random.seed(12345)
        random.random()
        return original(self, genomes, config, seeds)

    monkeypatch.setattr(Evaluator, "evaluate", evaluate)
    values = dict(zip(["task", "generations", "population", "lifetimes", "steps"],
                      [TINY[1], *map(int, TINY[3::2])], strict=True))
    run = evolve.run(evolve.EvolveConfig(morphology="3", workers=1, **values), tmp_path / "r",
                     progress=False)
    pd.testing.assert_frame_equal(stats_without_seconds(run_m3), stats_without_seconds(run.path))
    assert (run_m3 / "champion.json").read_text() == (run.path / "champion.json").read_text()


def test_the_python_api(tmp_path: Path):
    config = evolve.EvolveConfig(task="level1", morphology="4", generations=2, population=6,
                                 lifetimes=1, steps=40, workers=1)
    run = evolve.run(config, tmp_path / "api", progress=False)
    assert isinstance(run.stats, pd.DataFrame) and len(run.stats) == 2
    table = evolve.reevaluate(run, ["3", "4"], lifetimes=2, steps=30)
    assert len(table) == 16 and set(table.morphology) == {"3", "4"}  # champion + 3 baselines
    assert len(evolve.reevaluate(run, ["3"], lifetimes=2, steps=30, baselines=())) == 2
    with pytest.raises(evolve.ConfigError, match="unknown setting"):
        evolve.EvolveConfig.from_dict({"generation": 3})


def test_morphology_5_records_the_sensor_flags(tmp_path: Path):
    d = tmp_path / "m5"
    assert main(["--morphology", "5", "--task", "level2", "--generations", "2", "--population",
                 "8", "--lifetimes", "1", "--steps", "40", "--run-dir", str(d), "--workers", "1",
                 "--quiet"]) == 0
    flags = json.loads((d / "champion.json").read_text())["sensor_flags"]
    assert len(flags) == 11 and flags[10] is True
    assert flags == evolve.load_run(d).champion.sensor_flags
    # the next generation's offspring each flipped one flag
    state = pickle.loads(sorted((d / "checkpoints").glob("*.pkl"))[-1].read_bytes())
    population = list(state["population"].values())
    assert len({tuple(g.sensor_flags) for g in population}) > 1
    assert all(g.sensor_flags[10] for g in population)
    assert "CoAdaptiveGenome" in (d / "neat.ini").read_text()


@pytest.mark.parametrize(("args", "message"), [
    (["--task", "level7"], "unknown task 'level7'; valid: level1, level2, level3, watson"),
    (["--morphology", "9"], "unknown morphology '9'"),
    (["--neat-config", "/nonexistent.ini"], "neat config /nonexistent.ini does not exist"),
    (["reevaluate", "/tmp"], "is not a run directory"),
    (["--generations", "0"], "generations must be a positive integer"),
    (["--max-weight", "0"], "max_weight must be positive, got 0.0"),
    (["--threshold", "1.5"], "threshold must be in [0, 1)"),
    (["--resume", "/tmp", "--population", "50"], "--population cannot change a run being resumed"),
    (["--race-top", "200"], "race_top (200) cannot exceed the population (150)"),
    (["--race-top", "5", "--race-lifetimes", "0"], "race_lifetimes must be at least 1"),
    (["--validation-pool", "0"], "validation_pool must be a positive integer, got 0"),
    (["--validation-confirm", "-1"], "validation_confirm must be a positive integer, got -1"),
])
def test_bad_input_exits_2_with_one_line(args, message):
    proc = cli(*args, check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr


def test_an_unknown_champion_rank_exits_2_naming_the_valid_ones():
    proc = cli("--validation-rank", "max", check=False)
    assert proc.returncode == 2
    assert "invalid choice: 'max' (choose from 'lcb', 'mean')" in proc.stderr.splitlines()[-1]


def test_a_bad_neat_config_exits_2(tmp_path: Path):
    from hyperneat.neat_config import default_path

    bad = tmp_path / "bad.ini"
    text = default_path().read_text()
    bad.write_text(re.sub(r"(?m)^conn_add_prob\s*=.*\n", "", text))
    assert bad.read_text() != text
    proc = cli("--neat-config", str(bad), "--run-dir", str(tmp_path / "r"), check=False)
    assert proc.returncode == 2 and "missing: conn_add_prob" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not (tmp_path / "r").exists()


def test_bench_prints_both_paths():
    proc = cli("bench", "--population", "4", "--lifetimes", "1", "--steps", "20",
               "--naive-genomes", "1", "--workers", "1")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    # the naive path ran every step of its one lifetime, with all 15 robots
    assert result["naive_robot_steps"] == 1 * 20 * 15
    assert result["backend"] == "processes" and result["startup_seconds"] > 0
    assert f"{result['startup_seconds']:.2f} s" in proc.stdout  # reported apart
    rows = {line[:24].strip(): line[24:].split() for line in proc.stdout.splitlines()
            if line.startswith(("fast", "naive"))}
    assert float(rows["fast, 1 process"][0]) == pytest.approx(result["fast_seconds"], abs=0.006)
    assert float(rows["naive (estimated)"][1]) == pytest.approx(
        result["naive_robot_steps_per_s"], rel=1e-3, abs=1)


@pytest.mark.slow
def test_evolution_beats_the_reactive_baseline_on_new_level1_layouts(tmp_path: Path):
    """A small budget learns at level 1: the champion, on 20 layouts it never saw, beats the
    hand-written reactive controller on the same layouts (Welch p < 0.05), and the
    population's mean fitness rises."""
    from evolve.reevaluate import summary

    config = evolve.EvolveConfig(task="level1", morphology="3", generations=6)  # else defaults
    run = evolve.run(config, tmp_path / "learn", progress=False)
    table = evolve.reevaluate(run, ["3"], lifetimes=20, baselines=("forward", "reactive"))
    info = summary(table, "3")
    assert info["learned"] is True, info
    assert info["mean"]["3"] > info["baselines"]["reactive"]["3"] > info["baselines"]["forward"]["3"]
    assert info["welch_vs_reactive"]["p"] < 0.05
    mean = run.stats.mean_fitness.to_numpy()
    assert mean[-1] > mean[0]


KILL_MID_EVALUATION = """
import os, signal, sys, threading
import numpy as np
from evolve.evaluation import Evaluator, generation_seeds
from hyperneat.neat_config import load
import neat

if __name__ == "__main__":
    config = load(None)
    genomes = list(neat.Population(config, seed=0).population.values())[:4]
    ev = Evaluator("level1", "3", 15, 100_000, workers=2)
    threading.Thread(target=ev.evaluate, args=(genomes, config, generation_seeds(0, 0, 1)),
                     daemon=True).start()
    while ev._backend is None or ev._backend._pool is None or len(ev._backend._pool._processes) < 2:
        threading.Event().wait(0.05)
    print(" ".join(str(p) for p in ev._backend._pool._processes), flush=True)
    sys.stdin.readline()  # the test has the pids: die as under kill -9, mid-generation
    os.kill(os.getpid(), signal.SIGKILL)
"""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")  # a zombie has exited


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads process states from /proc")
def test_worker_processes_exit_when_the_run_is_killed(tmp_path: Path):
    script = tmp_path / "killed_parent.py"
    script.write_text(KILL_MID_EVALUATION)
    root = str(Path(__file__).resolve().parent.parent)  # the script lives outside the repo
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [root, *filter(None, [os.environ.get("PYTHONPATH")])])}
    proc = subprocess.Popen([sys.executable, str(script)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env=env)
    pids = [int(p) for p in proc.stdout.readline().split()]
    assert len(pids) == 2 and all(_alive(p) for p in pids)
    proc.stdin.write("\n")
    proc.stdin.flush()
    assert proc.wait(timeout=60) == -9
    import time

    deadline = time.monotonic() + 20
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(p) for p in pids), "workers outlived the killed run"


def test_evolution_runs_its_tasks_preset_unless_told_otherwise(tmp_path: Path):
    import swarmenv
    from evolve.loop import training_seeds
    from hyperneat.cppn import TorchCPPN
    from hyperneat.network import SubstrateController
    from hyperneat.substrate import Substrate
    from swarmenv.controllers import run_lifetimes

    assert (evolve.EvolveConfig(task="watson").steps, evolve.EvolveConfig(task="watson").robots) \
        == (120, 30)
    assert (evolve.EvolveConfig(task="level2").steps, evolve.EvolveConfig().robots) == (1000, 15)
    assert evolve.EvolveConfig(task="watson", steps=50, robots=8).robots == 8
    config = evolve.EvolveConfig(task="watson", morphology="sectors-3-r20", generations=1,
                                 population=4, lifetimes=2, workers=1, validation_lifetimes=0)
    run = evolve.run(config, tmp_path / "watson", progress=False)
    recorded = (tmp_path / "watson" / "config.toml").read_text()
    assert "steps = 120" in recorded and "robots = 30" in recorded
    assert "max_weight = 1.5" in recorded  # the trainer's scale, not the spec's 5.0
    # the champion's fitness is what the watson preset itself gives, untouched
    env = swarmenv.batched_env("construction-watson", n_worlds=2, morphology="sectors-3-r20")
    w = Substrate("sectors-3-r20", config.threshold, config.max_weight).weights(
        [TorchCPPN(run.champion, run.neat_config)])
    fit = run_lifetimes(env, SubstrateController(w, [0, 0]), seed=training_seeds(config, 0))
    assert run.champion.fitness == pytest.approx(fit.fitness.mean())


def test_a_moved_run_resumes_without_the_neat_file_it_was_started_with(tmp_path: Path):
    """A run directory copied to another machine reads its own neat.ini, not the file its
    config.toml names (which the copy may not have)."""
    import shutil

    from hyperneat.neat_config import default_path

    own = tmp_path / "mine.ini"
    own.write_text(default_path(False).read_text())
    config = evolve.EvolveConfig(task="level1", morphology="3", generations=1, population=4,
                                 lifetimes=1, steps=20, workers=1, validation_lifetimes=0,
                                 neat_config=str(own))
    evolve.run(config, tmp_path / "laptop", progress=False)
    shutil.move(tmp_path / "laptop", tmp_path / "cluster")
    own.unlink()
    moved = evolve.load_run(tmp_path / "cluster")
    assert moved.config.neat_config == str(own)  # kept as recorded
    run = evolve.run(None, tmp_path / "cluster", resume=True, generations=2, progress=False)
    assert list(run.stats.generation) == [0, 1]
    assert "generations = 2" in (tmp_path / "cluster" / "config.toml").read_text()
    with pytest.raises(evolve.ConfigError, match="does not exist"):  # a new run still checks
        evolve.EvolveConfig(neat_config=str(own))


def test_carried_fitness_is_each_genomes_mean_over_all_its_lifetimes():
    from types import SimpleNamespace

    from evolve.loop import _carry

    carried: dict = {}
    a, b = SimpleNamespace(fitness=None), SimpleNamespace(fitness=None)
    _carry(carried, [(1, a), (2, b)], np.array([[0.2, 0.4], [0.0, 0.0]]))
    assert a.fitness == pytest.approx(0.3) and b.fitness == 0.0
    c = SimpleNamespace(fitness=None)  # 1 survived as an elite, 2 left, 3 is new
    _carry(carried, [(1, a), (3, c)], np.array([[0.0, 0.2], [0.5, 0.5]]))
    assert a.fitness == pytest.approx(0.2) and c.fitness == pytest.approx(0.5)
    assert set(carried) == {1, 3} and carried[1][1] == 4


def test_carry_fitness_reaches_the_elites_and_resumes_to_the_same_result(tmp_path: Path,
                                                                         monkeypatch):
    import evolve.loop as loop

    seen = []
    original = loop._carry

    def spy(carried, genomes, fit):
        original(carried, genomes, fit)
        seen.append({k: (n, g.fitness) for (k, g), (_, n) in
                     zip(genomes, (carried[k] for k, _ in genomes), strict=True)})

    monkeypatch.setattr(loop, "_carry", spy)
    values = dict(task="level1", morphology="3", population=12, lifetimes=2, steps=60, workers=1,
                  validation_lifetimes=2, validation_top=2)
    whole = evolve.run(evolve.EvolveConfig(generations=3, carry_fitness=True, **values),
                       tmp_path / "whole", progress=False)
    assert len(seen) == 3 and all(n == 2 for n, _ in seen[0].values())
    for gen in (1, 2):  # elites: run before, scored on the mean of all their lifetimes
        elites = [k for k, (n, _) in seen[gen].items() if n > 2]
        assert elites and all(k in seen[gen - 1] for k in elites)
    split = evolve.run(evolve.EvolveConfig(generations=2, carry_fitness=True, **values),
                       tmp_path / "split", progress=False)
    split = evolve.run(None, split.path, resume=True, generations=3, progress=False)
    pd.testing.assert_frame_equal(stats_without_seconds(whole.path), stats_without_seconds(split.path))
    assert (whole.path / "champion.json").read_text() == (split.path / "champion.json").read_text()
    assert len(seen) == 6 and seen[5] == seen[2]  # the resumed generation carried the same


def test_racing_scores_the_best_genomes_on_more_layouts_and_resumes_to_the_same_result(
        tmp_path: Path, monkeypatch):
    import copy

    import evolve.loop as loop
    from evolve.evaluation import Evaluator

    calls = []
    original = loop._race

    def spy(rows, genomes, config, generation, evaluate):
        out = original(rows, genomes, config, generation, evaluate)
        calls.append((generation, [len(r) for r in out], [r.mean() for r in out],
                      [copy.deepcopy(g) for _, g in genomes]))
        return out

    monkeypatch.setattr(loop, "_race", spy)
    values = dict(task="level1", morphology="3", population=12, lifetimes=2, steps=60, workers=1,
                  validation_lifetimes=2, validation_top=2, race_top=4, race_lifetimes=3)
    whole = evolve.run(evolve.EvolveConfig(generations=3, **values), tmp_path / "whole",
                       progress=False)
    gen, lengths, means, genomes = calls[0]
    assert gen == 0 and sorted(lengths) == [2] * 8 + [5] * 4
    row = whole.stats.iloc[0]  # the generation's fitness is the raced means
    assert row.best_fitness == pytest.approx(max(means))
    assert row.mean_fitness == pytest.approx(np.mean(means))
    # the raced four are the best four by their first two layouts, each now run on five
    cfg = whole.config
    with Evaluator("level1", "3", cfg.robots, 60, 1, "processes", cfg.threshold,
                   cfg.max_weight) as ev:
        first, _ = ev.evaluate(genomes, whole.neat_config, loop.training_seeds(cfg, 0))
        more, _ = ev.evaluate(genomes, whole.neat_config, loop.race_seeds(cfg, 0))
    raced = [i for i, n in enumerate(lengths) if n == 5]
    assert set(raced) == set(np.lexsort(([g.key for g in genomes], -first.mean(1)))[:4])
    for i in raced:
        assert means[i] == pytest.approx(np.concatenate([first[i], more[i]]).mean())
    split = evolve.run(evolve.EvolveConfig(generations=2, **values), tmp_path / "split",
                       progress=False)
    split = evolve.run(None, split.path, resume=True, generations=3, progress=False)
    pd.testing.assert_frame_equal(stats_without_seconds(whole.path), stats_without_seconds(split.path))
    assert (whole.path / "champion.json").read_text() == (split.path / "champion.json").read_text()
