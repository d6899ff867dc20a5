"""The verdicts' statistics against known data: Welch's test, "learned", the robustness verdict."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from evolve.reevaluate import summary
from evolve.statistics import learned, robustness, welch

OWN = np.array([0.42, 0.51, 0.38, 0.47, 0.55, 0.40, 0.49, 0.44])
OTHER = np.array([0.31, 0.36, 0.29, 0.41, 0.33, 0.27, 0.35, 0.30, 0.38, 0.32])


def test_welch_is_scipys_unequal_variance_t_test():
    t, p = stats.ttest_ind(OWN, OTHER, equal_var=False)
    assert welch(OWN, OTHER) == pytest.approx({"t": t, "p": p})
    # fixed by hand from Welch's formula, so that a change in scipy's defaults shows
    va, vb = OWN.var(ddof=1) / len(OWN), OTHER.var(ddof=1) / len(OTHER)
    assert welch(OWN, OTHER)["t"] == pytest.approx((OWN.mean() - OTHER.mean()) / np.sqrt(va + vb))


def test_constant_samples_are_equal_or_differ_not_undetermined():
    assert welch([0.0] * 5, [0.0] * 7) == {"t": 0.0, "p": 1.0}
    worse = welch([0.3] * 5, [0.0] * 7)
    assert worse["p"] == 0.0 and worse["t"] == np.inf
    assert welch([0.0] * 5, [0.3] * 7)["t"] == -np.inf
    assert np.isnan(welch([0.3], [0.1, 0.2])["p"])  # one value: nothing can be said


def test_a_clearly_worse_constant_re_evaluation_is_not_robust():
    assert robustness([0.3] * 5, [0.0] * 10, has_learned=True) == "not robust"
    assert robustness([0.3] * 5, [0.3] * 10, has_learned=True) == "robust"
    assert robustness(OWN, OTHER, has_learned=True) == "not robust"
    assert robustness(OWN, OWN[::-1], has_learned=True) == "robust"
    assert robustness([0.3], [0.1, 0.2], has_learned=True) == "undetermined"
    assert robustness(OWN, OTHER, has_learned=False) == "no learning"
    assert robustness(OWN, OTHER, has_learned=None) == "undetermined"


def test_learned_means_significantly_above_reactive():
    assert learned(OWN, OTHER) is True
    assert learned(OTHER, OWN) is False  # significantly below is not learning
    assert learned(OWN, OWN + 0.01) is False
    assert learned(OWN, None) is None


def _table(champion: dict, reactive: dict) -> pd.DataFrame:
    rows = [{"controller": c, "morphology": m, "lifetime": i, "fitness": f}
            for c, by in (("champion", champion), ("reactive", reactive))
            for m, values in by.items() for i, f in enumerate(values)]
    return pd.DataFrame(rows)


def test_summary_verdicts_on_known_tables():
    # learned, and no worse elsewhere
    info = summary(_table({"3": OWN, "1": OWN[::-1]}, {"3": OTHER, "1": OTHER}), "3")
    assert info["learned"] is True and info["verdict"] == "robust"
    assert info["morphologically_robust"] is True
    assert info["baselines"]["reactive"]["3"] == pytest.approx(OTHER.mean())
    t, p = stats.ttest_ind(OWN, OTHER, equal_var=False)
    assert info["welch_vs_reactive"] == pytest.approx({"t": t, "p": p})
    # zero-variance collapse on the other morphology: not robust (it used to say robust)
    info = summary(_table({"3": [0.3] * 6, "1": [0.0] * 6}, {"3": [0.1, 0.12] * 3}), "3")
    assert info["verdict"] == "not robust" and info["morphologically_robust"] is False
    # no better than reactive: robustness means nothing
    info = summary(_table({"3": OTHER, "1": OTHER}, {"3": OWN, "1": OWN}), "3")
    assert info["learned"] is False and info["verdict"] == "no learning"
    assert info["morphologically_robust"] is None
