"""End-to-end runs of `python -m evolve` on tiny budgets: files, determinism, resume, re-evaluation."""

from __future__ import annotations

import json
import pickle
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
                                   "n_species", "seconds"]
    assert stats.generation.tolist() == [0, 1, 2]
    assert (stats.best_fitness >= stats.mean_fitness).all()
    champion = json.loads((run_m3 / "champion.json").read_text())
    assert champion["nodes"] and champion["connections"]
    assert {n["activation"] for n in champion["nodes"]} <= {"sin", "gauss", "tanh", "clamped"}
    assert "sensor_flags" not in champion
    run = evolve.load_run(run_m3)
    assert run.config.morphology == "3" and run.config.population == 12
    assert run.champion is not None and len(run.stats) == 3
    assert (run_m3 / "fitness.png").read_bytes()[:4] == b"\x89PNG"


def test_same_seed_gives_the_same_run_whatever_the_worker_count(run_m3: Path, tmp_path: Path):
    again = tmp_path / "again"
    cli("--morphology", "3", *TINY, "--run-dir", str(again), "--workers", "1", "--quiet")
    pd.testing.assert_frame_equal(stats_without_seconds(run_m3), stats_without_seconds(again))
    assert (run_m3 / "champion.json").read_text() == (again / "champion.json").read_text()
    other = tmp_path / "other-seed"
    cli("--morphology", "3", *TINY, "--run-dir", str(other), "--workers", "1", "--seed", "1",
        "--quiet")
    assert (run_m3 / "champion.json").read_text() != (other / "champion.json").read_text()


KILL_IN_GENERATION_2 = """
import os, signal, sys
import evolve.evaluation as ev
calls = {"n": 0}
original = ev.Evaluator.evaluate
def evaluate(self, *args, **kwargs):
    calls["n"] += 1
    if calls["n"] == 3:  # generation 2: die mid-generation, as under `kill -9`
        os.kill(os.getpid(), signal.SIGKILL)
    return original(self, *args, **kwargs)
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
    cli("--resume", str(d), "--quiet")
    pd.testing.assert_frame_equal(stats_without_seconds(run_m3), stats_without_seconds(d))
    assert (run_m3 / "champion.json").read_text() == (d / "champion.json").read_text()
    assert (run_m3 / "champion.pkl").read_bytes() == (d / "champion.pkl").read_bytes()
    cli("--resume", str(d), "--generations", "4", "--quiet")  # a finished run can be extended
    assert len(pd.read_csv(d / "stats.csv")) == 4
    assert evolve.load_run(d).config.generations == 4


def test_reevaluate_and_replay(run_m3: Path, tmp_path: Path):
    proc = cli("reevaluate", str(run_m3), "--morphologies", "1,3,4", "--lifetimes", "3",
               "--steps", "60")
    assert "Welch" in proc.stdout and "(evolved on)" in proc.stdout
    table = pd.read_csv(run_m3 / "reevaluation.csv", dtype={"morphology": str})
    assert list(table.columns) == ["morphology", "lifetime", "fitness", "n_A", "n_B", "n_C"]
    assert table.groupby("morphology").size().to_dict() == {"1": 3, "3": 3, "4": 3}
    assert ((table.fitness >= 0) & (table.fitness <= 1)).all()
    info = json.loads((run_m3 / "reevaluation.json").read_text())
    assert info["evolved_on"] == "3" and set(info["welch_own_vs_each"]) == {"1", "4"}
    assert (run_m3 / "reevaluation.png").read_bytes()[:4] == b"\x89PNG"
    gif = tmp_path / "champion.gif"
    cli("replay", str(run_m3), "--morphology", "1", "--out", str(gif), "--steps", "30")
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_the_python_api(tmp_path: Path):
    config = evolve.EvolveConfig(task="level1", morphology="4", generations=2, population=6,
                                 lifetimes=1, steps=40, workers=1)
    run = evolve.run(config, tmp_path / "api", progress=False)
    assert isinstance(run.stats, pd.DataFrame) and len(run.stats) == 2
    table = evolve.reevaluate(run, ["3", "4"], lifetimes=2, steps=30)
    assert len(table) == 4 and set(table.morphology) == {"3", "4"}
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
])
def test_bad_input_exits_2_with_one_line(args, message):
    proc = cli(*args, check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr


def test_a_bad_neat_config_exits_2(tmp_path: Path):
    from hyperneat.neat_config import default_path

    bad = tmp_path / "bad.ini"
    bad.write_text(default_path().read_text().replace("conn_add_prob           = 0.8\n", ""))
    proc = cli("--neat-config", str(bad), "--run-dir", str(tmp_path / "r"), check=False)
    assert proc.returncode == 2 and "missing: conn_add_prob" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not (tmp_path / "r").exists()


def test_bench_prints_both_paths():
    proc = cli("bench", "--population", "4", "--lifetimes", "1", "--steps", "20",
               "--naive-genomes", "1", "--workers", "1")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["fast_robot_steps_per_s"] > 0 and result["naive_robot_steps_per_s"] > 0
    assert result["speedup"] == pytest.approx(result["fast_robot_steps_per_s"]
                                              / result["naive_robot_steps_per_s"])
    assert "fast, 1 process" in proc.stdout and "naive" in proc.stdout


@pytest.mark.slow
def test_evolution_beats_the_random_baseline_on_level1(tmp_path: Path):
    import swarmenv
    from swarmenv.controllers import make_baseline, run_lifetimes

    config = evolve.EvolveConfig(task="level1", morphology="3", generations=10, population=40,
                                 lifetimes=3, steps=500)
    run = evolve.run(config, tmp_path / "learn", progress=False)
    env = swarmenv.batched_env("construction-level1", n_worlds=10, morphology=3, lifetime=500)
    random_fitness = run_lifetimes(env, make_baseline("random", seed=0), seed=0).fitness.mean()
    table = evolve.reevaluate(run, ["3"], lifetimes=10, steps=500)
    assert table.fitness.mean() > random_fitness + 0.05
    assert np.isfinite(run.stats.best_fitness).all()
