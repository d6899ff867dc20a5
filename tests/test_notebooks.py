"""The experiment notebooks really execute (nbclient, a real kernel), on their quick settings."""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
import pytest

nbclient = pytest.importorskip("nbclient")

ROOT = Path(__file__).resolve().parent.parent


def test_formations_notebook_runs_and_compares_every_controller(monkeypatch):
    monkeypatch.setenv("FORMATION_NOTEBOOK_QUICK", "1")
    nb = nbformat.read(ROOT / "experiments" / "formations.ipynb", as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(ROOT)}}).execute()
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    table = next(o for o in outputs if o.output_type == "execute_result"
                 and "text/html" in o.get("data", {}))["data"]["text/plain"]
    from swarmenv.envs.formation.controllers import CONTROLLERS

    for name in CONTROLLERS:
        assert table.count(name) == 2  # one row for 7 robots, one for 20
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) == 2  # the error curves and the distance bars
    assert os.environ.get("FORMATION_NOTEBOOK_QUICK") == "1"


def _execute_with(name: str, **parameters) -> nbformat.NotebookNode:
    """Execute a notebook with its parameters overridden, as papermill does: a cell injected
    right after the one tagged ``parameters``."""
    nb = nbformat.read(ROOT / "experiments" / name, as_version=4)
    at = next(i for i, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", []))
    source = "\n".join(f"{k} = {v!r}" for k, v in parameters.items())
    nb.cells.insert(at + 1, nbformat.v4.new_code_cell(source))
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(ROOT)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    return nb


def _outputs(nb, kind: str) -> list:
    return [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
            if kind in o.get("data", {})]


def test_robustness_notebook_sweeps_and_draws_the_matrix(tmp_path: Path):
    out = tmp_path / "robustness"
    nb = _execute_with("robustness.ipynb", PRESET="ci", OUT=str(out), PARALLEL=1)
    assert sorted(p.name for p in (out / "cells").iterdir()) == ["level1-m1-s0", "level1-m3-s0"]
    for name in ("matrix.csv", "matrix.json", "heatmap-level1.png", "boxplot-level1.png",
                 "damage.csv"):
        assert (out / name).is_file(), name
    html = "".join(o["data"]["text/html"] for o in _outputs(nb, "text/html"))
    for row in ("forward", "random", "reactive"):  # the baselines are rows of the matrix
        assert row in html
    assert "verdict" in html and ("no learning" in html or "robust" in html)
    assert len(_outputs(nb, "image/png")) == 2  # the heat map and the box plots


def test_minimal_sensors_notebook_runs_the_anova(tmp_path: Path):
    out = tmp_path / "minimal"
    nb = _execute_with("minimal_sensors.ipynb", PRESET="ci", OUT=str(out), PARALLEL=1)
    assert len(list((out / "cells").iterdir())) == 8
    html = "".join(o["data"]["text/html"] for o in _outputs(nb, "text/html"))
    for term in ("C(sensors)", "C(range)", "C(sensors):C(range)", "PR(&gt;F)"):
        assert term in html, term
    assert (out / "anova-watson.csv").is_file() and len(_outputs(nb, "image/png")) == 1
