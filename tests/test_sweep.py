"""Sweeps and the re-evaluation matrix: a tiny grid, killed and resumed, bad input, known values."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import evolve
from evolve.matrix import matrix
from evolve.statistics import holm
from evolve.sweep import SweepError, parse_seeds
from tests.test_evolve import cli, stats_without_seconds

GRID = ["--tasks", "level1,level2", "--morphologies", "1,3", "--seeds", "0"]
BUDGET = ["--generations", "2", "--population", "6", "--lifetimes", "1", "--steps", "30",
          "--validation-lifetimes", "2", "--reevaluation-lifetimes", "3"]
CELLS = ["level1-m1-s0", "level1-m3-s0", "level2-m1-s0", "level2-m3-s0"]


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sweeps") / "tiny"
    cli("sweep", *GRID, *BUDGET, "--out", str(out), "--parallel", "2", "--quiet")
    cli("matrix", str(out))
    return out


def test_a_tiny_sweep_end_to_end(tiny_sweep: Path):
    assert sorted(p.name for p in (tiny_sweep / "cells").iterdir()) == CELLS
    for name in CELLS:
        cell = tiny_sweep / "cells" / name
        run = evolve.load_run(cell)
        assert run.config.generations == 2 and run.config.population == 6
        assert run.config.validation_lifetimes == 2 and len(run.stats) == 2
        table = pd.read_csv(cell / "reevaluation.csv", dtype={"morphology": str})
        assert set(table.morphology) == {"1", "3"}
        assert set(table.controller) == {"champion", "forward", "random", "reactive"}
        assert json.loads((cell / "cell.json").read_text())["evaluated_on"] == ["1", "3"]
    long = pd.read_csv(tiny_sweep / "matrix.csv", dtype={"evolved_on": str, "evaluated_on": str})
    assert list(long.columns) == ["task", "evolved_on", "evaluated_on", "seed", "mean", "sd", "n"]
    # 2 tasks x (2 champions + 3 baselines) x 2 morphologies evaluated on x 1 seed
    assert len(long) == 2 * 5 * 2 and (long.n == 3).all()
    # each number is the mean of the cell's own re-evaluation lifetimes
    table = pd.read_csv(tiny_sweep / "cells" / "level2-m3-s0" / "reevaluation.csv",
                        dtype={"morphology": str})
    own = table[(table.controller == "champion") & (table.morphology == "1")].fitness
    row = long[(long.task == "level2") & (long.evolved_on == "3") & (long.evaluated_on == "1")]
    assert row["mean"].item() == pytest.approx(own.mean())
    report = json.loads((tiny_sweep / "matrix.json").read_text())
    for task in ("level1", "level2"):
        assert set(report["tasks"][task]["means"]) == {"1", "3", "forward", "random", "reactive"}
        assert set(report["tasks"][task]["controllers"]) == {"1", "3"}
        for name in (f"matrix-{task}.csv", f"tests-{task}.csv"):
            assert (tiny_sweep / name).is_file()
        for name in (f"heatmap-{task}.png", f"boxplot-{task}.png"):
            assert (tiny_sweep / name).read_bytes()[:4] == b"\x89PNG"
    # the same command again finds every cell finished and changes nothing
    before = {p: p.read_bytes() for p in tiny_sweep.rglob("*") if p.is_file()}
    cli("sweep", *GRID, *BUDGET, "--out", str(tiny_sweep), "--quiet")
    assert {p: p.read_bytes() for p in tiny_sweep.rglob("*") if p.is_file()} == before


KILL_MID_CELL = """
import os, signal, sys
import evolve.evaluation as ev
calls = {"n": 0}
original = ev.Evaluator.evaluate
def evaluate(self, genomes, config, seeds):
    calls["n"] += len(seeds) == 1  # training (1 lifetime): not held-out or re-evaluation
    if calls["n"] == 4:  # the second cell, generation 1: die as under `kill -9`
        os.kill(os.getpid(), signal.SIGKILL)
    return original(self, genomes, config, seeds)
ev.Evaluator.evaluate = evaluate
from evolve.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_a_sweep_killed_mid_cell_resumes_to_the_uninterrupted_result(tiny_sweep: Path,
                                                                     tmp_path: Path):
    out = tmp_path / "killed"
    proc = subprocess.run([sys.executable, "-c", KILL_MID_CELL, "sweep", *GRID, *BUDGET,
                           "--out", str(out), "--parallel", "1", "--quiet"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == -9, proc.stderr
    assert (out / "cells" / CELLS[0] / "cell.json").is_file()  # the first cell had finished
    second = out / "cells" / CELLS[1]
    assert not (second / "cell.json").exists() and len(pd.read_csv(second / "stats.csv")) == 1
    cli("sweep", *GRID, *BUDGET, "--out", str(out), "--quiet")
    cli("matrix", str(out))
    for name in CELLS:
        pd.testing.assert_frame_equal(stats_without_seconds(tiny_sweep / "cells" / name),
                                      stats_without_seconds(out / "cells" / name))
    assert (out / "matrix.csv").read_text() == (tiny_sweep / "matrix.csv").read_text()
    assert (out / "matrix.json").read_text() == (tiny_sweep / "matrix.json").read_text()


@pytest.mark.parametrize("args, message", [
    (["--morphologies", "1,9"], "unknown morphology '9'"),
    (["--morphologies", ","], "morphologies are empty"),
    (["--tasks", "level7"], "unknown task(s) level7"),
    (["--seeds", "a-b"], "bad seeds 'a-b'"),
    (["--generations", "0"], "generations must be a positive integer"),
])
def test_bad_sweeps_exit_2_with_one_line(args, message, tmp_path: Path):
    proc = cli("sweep", *GRID, *BUDGET, *args, "--out", str(tmp_path / "s"), check=False)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and message in proc.stderr
    assert not (tmp_path / "s").exists()


def test_an_out_holding_another_sweep_is_refused_and_left_alone(tiny_sweep: Path,
                                                                tmp_path: Path):
    before = {p: p.read_bytes() for p in tiny_sweep.rglob("*") if p.is_file()}
    other = [*GRID[:-1], "1"]  # seed 1 instead of 0
    proc = cli("sweep", *other, *BUDGET, "--out", str(tiny_sweep), check=False)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "holds a different sweep" in proc.stderr and "seeds 0" in proc.stderr
    assert {p: p.read_bytes() for p in tiny_sweep.rglob("*") if p.is_file()} == before
    stray = tmp_path / "stray"
    stray.mkdir()
    (stray / "notes.txt").write_text("mine")
    proc = cli("sweep", *GRID, *BUDGET, "--out", str(stray), check=False)
    assert proc.returncode == 2 and "not empty and holds no sweep" in proc.stderr
    assert sorted(p.name for p in stray.iterdir()) == ["notes.txt"]
    proc = cli("matrix", str(stray), check=False)
    assert proc.returncode == 2 and "not a sweep directory" in proc.stderr


def test_seeds_are_parsed_as_ranges_and_lists():
    assert parse_seeds("0-4") == (0, 1, 2, 3, 4)
    assert parse_seeds("0,2,5") == (0, 2, 5)
    assert parse_seeds("0-2,7,1") == (0, 1, 2, 7)
    with pytest.raises(SweepError, match="bad seeds"):
        parse_seeds("x")


def test_holm_matches_the_step_down_by_hand():
    p = np.array([0.01, 0.04, 0.03, np.nan, 0.5])
    # sorted 0.01, 0.03, 0.04, 0.5 over m = 4: 0.04, 0.09, max(0.09, 0.08), max(.., 0.5)
    np.testing.assert_allclose(holm(p), [0.04, 0.09, 0.09, np.nan, 0.5])
    assert holm([0.9, 0.8])[0] == 1.0


def _hand_made_sweep(root: Path, values: dict) -> Path:
    """A sweep directory with cells whose re-evaluation tables are written by hand."""
    root.mkdir()
    (root / "sweep.toml").write_text('tasks = ["level1"]\nmorphologies = ["1", "3"]\n'
                                     'seeds = [0]\nreevaluation_lifetimes = 4\n\n[run]\n')
    for own in ("1", "3"):
        cell = root / "cells" / f"level1-m{own}-s0"
        cell.mkdir(parents=True)
        rows = []
        for controller in ("champion", "reactive"):
            for morph in ("1", "3"):
                key = (own if controller == "champion" else "reactive", morph)
                for i, f in enumerate(values[key]):
                    rows.append({"controller": controller, "morphology": morph, "lifetime": i,
                                 "fitness": f, "n_A": 0, "n_B": 0, "n_C": 0})
        pd.DataFrame(rows).to_csv(cell / "reevaluation.csv", index=False)
        (cell / "cell.json").write_text("{}")
    return root


def test_the_matrix_of_hand_made_cells_gives_known_means_p_values_and_verdicts(tmp_path: Path):
    values = {("1", "1"): [0.5, 0.6, 0.55, 0.65], ("1", "3"): [0.1, 0.2, 0.15, 0.05],
              ("3", "3"): [0.4, 0.45, 0.5, 0.42], ("3", "1"): [0.41, 0.47, 0.44, 0.5],
              ("reactive", "1"): [0.2, 0.25, 0.3, 0.22], ("reactive", "3"): [0.5, 0.55, 0.6, 0.4]}
    report = matrix(_hand_made_sweep(tmp_path / "hand", values))
    info = report["tasks"]["level1"]
    for (row, col), v in values.items():
        assert info["means"][row][col] == pytest.approx(np.mean(v))
    tests = pd.read_csv(tmp_path / "hand" / "tests-level1.csv", dtype={"evolved_on": str,
                                                                     "evaluated_on": str})
    p1 = stats.ttest_ind(values[("1", "1")], values[("1", "3")], equal_var=False).pvalue
    p3 = stats.ttest_ind(values[("3", "3")], values[("3", "1")], equal_var=False).pvalue
    got = tests.set_index("evolved_on")
    assert got.loc["1", "p"] == pytest.approx(p1) and got.loc["3", "p"] == pytest.approx(p3)
    np.testing.assert_allclose(got.loc[["1", "3"], "p_holm"], holm([p1, p3]))
    # evolved on 1: beats reactive on 1, much worse on 3 -> not robust
    assert info["controllers"]["1"]["verdict"] == "not robust"
    assert info["controllers"]["1"]["worse_on"] == ["3"]
    # evolved on 3: does not beat reactive on 3 (0.44 vs 0.51) -> no learning, whatever else
    assert info["controllers"]["3"]["verdict"] == "no learning"
    assert info["controllers"]["3"]["learned"] is False
    long = pd.read_csv(tmp_path / "hand" / "matrix.csv", dtype={"evolved_on": str,
                                                              "evaluated_on": str})
    sd = long[(long.evolved_on == "1") & (long.evaluated_on == "3")].sd.item()
    assert sd == pytest.approx(np.std(values[("1", "3")], ddof=1))


def test_damage_disables_sensors_as_the_env_does_and_draws_distinct_sets(tiny_sweep: Path):
    from evolve.backends import Job, run_job
    from evolve.damage import DAMAGE_STREAM, damage, damage_draws
    from evolve.evaluation import Evaluator, env_morphology, generation_seeds

    cell = tiny_sweep / "cells" / "level1-m3-s0"
    run = evolve.load_run(cell)
    table = damage(run, counts=(1, 2), draws=2, lifetimes=3, write=False)
    assert sorted(table.groupby("disabled").draw.nunique().items()) == [(0, 1), (1, 2), (2, 2)]
    m = env_morphology("3")
    seeds = generation_seeds(run.config.seed, DAMAGE_STREAM, 3)
    with Evaluator("level1", "3", run.config.robots, run.config.steps) as ev:
        w = ev.weights([run.champion], run.neat_config)
    arrays = tuple(t.numpy() for t in (w.w_ih, w.b_h, w.w_ho, w.b_o))
    for _, sub in table[table.disabled > 0].groupby(["disabled", "draw"]):
        broken = m.disabled(*sub.sensors.iloc[0].split(","))  # the env reads these as 0
        fit, _ = run_job(Job("construction-level1", broken,
                             {"n_robots": run.config.robots, "lifetime": run.config.steps},
                             arrays, None, np.zeros(3, dtype=int), seeds, run.config.steps))
        np.testing.assert_array_equal(sub.fitness.to_numpy(), fit)
    sets = damage_draws(11, range(11), (1, 2, 3), 5, seed=0)
    assert [len(s) for s in sets] == [1] * 5 + [2] * 5 + [3] * 5 and len(set(sets)) == 15
    assert damage_draws(3, [0, 2], (1, 2), 5, seed=0) == [(0,), (2,), (0, 2)]  # all there are
    with pytest.raises(ValueError, match="cannot disable 4 of 3 working sensors"):
        damage_draws(5, [0, 1, 2], (4,), 5, seed=0)


def test_damage_of_a_sweep_writes_its_tables_and_reads_finished_cells_back(tiny_sweep: Path,
                                                                          tmp_path: Path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(tiny_sweep, out)
    cli("damage", str(out), "--counts", "1", "--draws", "2", "--lifetimes", "3")
    long = pd.read_csv(out / "damage.csv", dtype={"evolved_on": str}, keep_default_na=False)
    assert len(long) == len(CELLS) * (1 + 2) * 3
    assert set(long.task) == {"level1", "level2"} and set(long.disabled) == {0, 1}
    means = pd.read_csv(out / "damage-level2.csv", index_col=0)
    assert means.shape == (2, 2)
    cell = out / "cells" / CELLS[0]
    info = json.loads((cell / "damage.json").read_text())
    assert set(info["counts"]) == {"0", "1"} and "p_holm" in info["counts"]["1"]
    assert (cell / "damage.png").read_bytes()[:4] == b"\x89PNG"
    stamp = (cell / "damage.csv").stat().st_mtime_ns
    cli("damage", str(out), "--counts", "1", "--draws", "2", "--lifetimes", "3")
    assert (cell / "damage.csv").stat().st_mtime_ns == stamp  # read back, not run again
    proc = cli("damage", str(out), "--counts", "12", check=False)
    assert proc.returncode == 2 and "cannot disable 12" in proc.stderr


def _hand_made_minimal_sweep(root: Path, fitness: dict) -> Path:
    root.mkdir()
    names = sorted({m for m, _ in fitness})
    seeds = sorted({s for _, s in fitness})
    (root / "sweep.toml").write_text(
        f'tasks = ["watson"]\nmorphologies = {json.dumps(names)}\nseeds = {seeds}\n'
        'reevaluation_lifetimes = 2\n\n[run]\n')
    for (m, s), value in fitness.items():
        cell = root / "cells" / f"watson-m{m}-s{s}"
        cell.mkdir(parents=True)
        pd.DataFrame({"controller": "champion", "morphology": m, "lifetime": [0, 1],
                      "fitness": [value - 0.01, value + 0.01], "n_A": 0, "n_B": 0,
                      "n_C": 0}).to_csv(cell / "reevaluation.csv", index=False)
        pd.DataFrame({"generation": [0], "best_fitness": [value + 0.2], "mean_fitness": [0.0],
                      "std_fitness": [0.0], "validation_best": [0.0],
                      "champion_validation": [0.0], "n_species": [1],
                      "seconds": [1.0]}).to_csv(cell / "stats.csv", index=False)
        (cell / "cell.json").write_text("{}")
    return root


def test_the_minimal_sensor_anova_matches_the_sums_of_squares_by_hand(tmp_path: Path):
    from evolve.minimal import anova

    rng = np.random.default_rng(3)
    counts, ranges, seeds = (3, 6, 10), (20, 50), range(3)
    effect = {3: 0.6, 6: 0.45, 10: 0.4}
    fitness = {(f"sectors-{n}-r{r}", s): effect[n] + 0.02 * (r == 50) + rng.normal(0, 0.05)
               for n in counts for r in ranges for s in seeds}
    report = anova(_hand_made_minimal_sweep(tmp_path / "watson", fitness))
    info = report["tasks"]["watson"]
    assert info["runs"] == 18 and info["best_sensor_count"] == 3
    # balanced two-way ANOVA by hand
    y = {(n, r): np.array([fitness[(f"sectors-{n}-r{r}", s)] for s in seeds])
         for n in counts for r in ranges}
    grand = np.mean(list(y.values()))
    a = {n: np.mean([y[(n, r)] for r in ranges]) for n in counts}
    b = {r: np.mean([y[(n, r)] for n in counts]) for r in ranges}
    ss_a = 6 * sum((a[n] - grand) ** 2 for n in counts)
    ss_b = 9 * sum((b[r] - grand) ** 2 for r in ranges)
    ss_ab = 3 * sum((y[(n, r)].mean() - a[n] - b[r] + grand) ** 2 for n in counts for r in ranges)
    ss_e = sum(((v - v.mean()) ** 2).sum() for v in y.values())
    ms_e = ss_e / (18 - 6)
    assert info["anova"]["sensors"]["F"] == pytest.approx(ss_a / 2 / ms_e)
    assert info["anova"]["range"]["F"] == pytest.approx(ss_b / 1 / ms_e)
    assert info["anova"]["sensors:range"]["F"] == pytest.approx(ss_ab / 2 / ms_e)
    assert info["anova"]["sensors"]["p"] == pytest.approx(
        stats.f.sf(ss_a / 2 / ms_e, 2, 12))
    assert info["anova"]["sensors"]["p"] < 0.001
    table = pd.read_csv(tmp_path / "watson" / "minimal.csv")
    assert table.best_fitness.to_numpy() == pytest.approx(table.fitness.to_numpy() + 0.2)
    assert (tmp_path / "watson" / "minimal-watson.png").read_bytes()[:4] == b"\x89PNG"
