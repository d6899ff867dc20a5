"""The terrain experiments end to end on real physics, tiny time limits: files, workers, resume, bad input."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from experiments.terrain import basic, common, interference, scalability
from experiments.terrain.common import COLUMNS, Job, Run, mean_sd
from experiments.terrain.scalability import line_fit

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "experiments" / "terrain"
PNG = b"\x89PNG\r\n\x1a\n"
QUIET = ["--no-progress"]


def rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == COLUMNS
        return list(reader)


def rows_of_csv(path: Path) -> list[list[str]]:
    with path.open(newline="") as f:
        return list(csv.reader(f))


def assert_pngs(out: Path, *names: str) -> None:
    for name in names:
        assert (out / name).read_bytes()[:8] == PNG, name


def cli(script: str, *args: str, **kw) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, str(SCRIPTS / f"{script}.py"), *args], capture_output=True,
                          text=True, env=env, timeout=600, **kw)


def test_basic_writes_runs_summary_and_plots(tmp_path, capsys):
    out = tmp_path / "basic"
    assert basic.main(basic.EXPERIMENT, ["--quick", "--time", "5", "--out", str(out), *QUIET]) == 0
    got = rows(out / "runs.csv")
    assert [(r["arena"], r["robots"], r["seed"], r["time_limit"]) for r in got] == [
        ("basic", "4", "0", "5.0"), ("basic", "4", "1", "5.0")]
    assert all(r["objects"] == "2" and int(r["pushed"]) <= 2 and float(r["seconds"]) <= 5 for r in got)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["measures"]["runs"] == 2 and summary["paper"]["both"] == 94
    assert summary["measures"]["both"] + summary["measures"]["one"] + summary["measures"]["none"] == 2
    assert rows_of_csv(out / "summary.csv")[0] == ["measure", "ours", "paper"]
    assert_pngs(out, "completion.png", "outcomes.png")
    printed = capsys.readouterr().out
    assert "first_mean" in printed and "1150" in printed


def test_interference_gives_a_row_per_robot_count(tmp_path, capsys):
    out = tmp_path / "interference"
    args = ["--quick", "--robots", "4,6", "--runs", "1", "--time", "5", "--out", str(out), *QUIET]
    assert interference.main(interference.EXPERIMENT, args) == 0
    assert [r["robots"] for r in rows(out / "runs.csv")] == ["4", "6"]
    summary = json.loads((out / "summary.json").read_text())
    assert [r["robots"] for r in summary["rows"]] == [4, 6]
    for r in summary["rows"]:
        # nothing is pushed in 5 s: completion is censored at the limit
        assert r["completion_mean"] == 5.0 and r["complete"] == 0 and r["completion_sd"] is None
    assert summary["rows"][0]["paper_casualty_rate_pct"] == 0.25 and summary["best_robots"] is None
    assert len(rows_of_csv(out / "summary.csv")) == 3
    assert_pngs(out, "interference.png")
    assert "casualties %" in capsys.readouterr().out


def test_scalability_fits_a_line_over_robot_counts(tmp_path, capsys):
    out = tmp_path / "scalability"
    args = ["--quick", "--runs", "1", "--time", "2", "--out", str(out), *QUIET]
    assert scalability.main(scalability.EXPERIMENT, args) == 0
    got = rows(out / "runs.csv")
    assert [(r["arena"], r["robots"], r["objects"]) for r in got] == [("scalable", "10", "2"),
                                                                      ("scalable", "20", "4")]
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["fit"]) == {"slope", "intercept", "r2"} and summary["paper"]["slope"] == 0.117
    assert_pngs(out, "scalability.png")
    assert "least squares" in capsys.readouterr().out


def test_results_do_not_depend_on_the_worker_count(tmp_path):
    args = ["--robots", "4,6", "--runs", "2", "--time", "5", *QUIET]
    for w in ("1", "2"):
        assert interference.main(interference.EXPERIMENT, [*args, "--workers", w,
                                                           "--out", str(tmp_path / w)]) == 0
    one, two = ((tmp_path / w / "runs.csv").read_bytes() for w in ("1", "2"))
    assert one == two and len(one.splitlines()) == 5
    assert (tmp_path / "1" / "summary.csv").read_bytes() == (tmp_path / "2" / "summary.csv").read_bytes()


def test_a_partial_runs_file_resumes_to_the_uninterrupted_one(tmp_path, monkeypatch):
    args = ["--runs", "3", "--time", "5", *QUIET]
    whole = tmp_path / "whole"
    assert basic.main(basic.EXPERIMENT, [*args, "--out", str(whole)]) == 0
    partial = tmp_path / "partial"
    partial.mkdir()
    lines = (whole / "runs.csv").read_text().splitlines(keepends=True)
    (partial / "runs.csv").write_text("".join(lines[:2]))
    ran = []
    real = common.execute_job
    monkeypatch.setattr(common, "execute_job", lambda job: ran.append(job.seed) or real(job))
    assert basic.main(basic.EXPERIMENT, [*args, "--out", str(partial)]) == 0
    assert ran == [1, 2]
    assert (partial / "runs.csv").read_bytes() == (whole / "runs.csv").read_bytes()
    assert (partial / "summary.json").read_bytes() == (whole / "summary.json").read_bytes()
    ran.clear()
    assert basic.main(basic.EXPERIMENT, [*args, "--out", str(partial)]) == 0
    assert ran == []


def test_a_killed_experiment_continues_where_it_stopped(tmp_path):
    args = ["--robots", "4", "--runs", "4", "--time", "10", *QUIET]
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, str(SCRIPTS / "interference.py"), *args, "--out", str(killed)],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 600
        while proc.poll() is None and time.monotonic() < deadline:
            if (killed / "runs.csv").exists() and len(rows(killed / "runs.csv")) >= 1:
                proc.send_signal(signal.SIGKILL)
                break
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait()
    done = rows(killed / "runs.csv")
    assert 1 <= len(done) <= 4
    assert interference.main(interference.EXPERIMENT, [*args, "--out", str(killed)]) == 0
    assert interference.main(interference.EXPERIMENT, [*args, "--out", str(whole)]) == 0
    assert (killed / "runs.csv").read_bytes() == (whole / "runs.csv").read_bytes()
    assert [r["seed"] for r in rows(killed / "runs.csv")] == ["0", "1", "2", "3"]


@pytest.mark.parametrize(("script", "args"), [
    ("basic", ["--runs", "-1"]),
    ("basic", ["--runs", "0"]),
    ("basic", ["--robots", "4"]),
    ("basic", ["--bogus"]),
    ("basic", ["--time", "0"]),
    ("basic", ["--workers", "-2"]),
    ("interference", ["--robots", "0,4"]),
    ("interference", ["--robots", "4,x"]),
    ("scalability", ["--robots", "15"]),
    ("scalability", ["--time", "nan"]),
])
def test_bad_input_exits_2_with_one_line(script, args, capsys):
    exp = {"basic": basic, "interference": interference, "scalability": scalability}[script].EXPERIMENT
    with pytest.raises(SystemExit) as exc:
        common.main(exp, args)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: ")


def test_the_command_line_refuses_bad_input_before_simulating(tmp_path):
    for script, args in (("basic", ["--runs", "-3"]), ("interference", ["--robots", "0"]),
                         ("scalability", ["--unknown"])):
        res = cli(script, *args, "--out", str(tmp_path / script))
        assert res.returncode == 2 and res.stdout == ""
        assert len(res.stderr.strip().splitlines()) == 1, res.stderr
        assert not (tmp_path / script).exists()


def test_an_output_directory_of_another_time_limit_is_refused(tmp_path, capsys):
    out = tmp_path / "b"
    assert basic.main(basic.EXPERIMENT, ["--runs", "1", "--time", "2", "--out", str(out), *QUIET]) == 0
    before = (out / "runs.csv").read_bytes()
    assert basic.main(basic.EXPERIMENT, ["--runs", "1", "--time", "3", "--out", str(out), *QUIET]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--time" in err
    assert (out / "runs.csv").read_bytes() == before
    (out / "runs.csv").write_text("seed,pushed\n0,1\n")
    assert basic.main(basic.EXPERIMENT, ["--runs", "1", "--time", "2", "--out", str(out), *QUIET]) == 2


def test_a_run_row_reads_back_to_itself():
    run = Run(Job("basic", 4, 7, 6000.0), 2, 2, (793.1, 2302.0), 1, 2302.1)
    assert Run.from_row(run.row()) == run
    assert run.complete and run.completion == 2302.0
    short = Run(Job("basic", 4, 7, 6000.0), 1, 2, (793.1,), 0, 6000.0)
    assert not short.complete and short.completion == 6000.0


def test_the_statistics_on_known_values():
    assert mean_sd([1.0, 2.0, 3.0]) == (2.0, 1.0)
    assert math.isnan(mean_sd([4.0])[1]) and math.isnan(mean_sd([])[0])
    xs, ys = [100, 200, 300, 100], [12, 23, 36, 11]
    fit = line_fit(xs, ys)
    slope, intercept = np.polyfit(xs, ys, 1)
    r = np.corrcoef(xs, ys)[0, 1]
    assert fit == pytest.approx({"slope": slope, "intercept": intercept, "r2": r * r}, rel=1e-9)
    assert math.isnan(line_fit([100, 100], [3, 4])["slope"])
    assert math.isnan(line_fit([100, 200], [0, 0])["r2"])
