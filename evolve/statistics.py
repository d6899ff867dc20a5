"""The tests behind every verdict: Welch's t-test, "did it learn", "is it morphologically robust"."""

from __future__ import annotations

import numpy as np

__all__ = ["ALPHA", "VERDICTS", "finite_or_none", "holm", "learned", "robustness", "welch"]

ALPHA = 0.05
"""Significance level of the verdicts."""

VERDICTS = ("robust", "not robust", "undetermined", "no learning")
"""What :func:`robustness` can say of a controller."""


def welch(a, b) -> dict[str, float]:
    """Two-sided Welch t-test of sample ``a`` against sample ``b``: ``{"t", "p"}``.

    Samples of fewer than two values give NaN (nothing can be said). Where both samples are
    constant, scipy gives NaN too, but the answer is known: equal constants do not differ
    (t = 0, p = 1), unequal ones differ with certainty (t = ±inf, p = 0).
    """
    from scipy import stats

    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if len(a) < 2 or len(b) < 2:
        return {"t": float("nan"), "p": float("nan")}
    if np.ptp(a) == 0 and np.ptp(b) == 0:
        if a[0] == b[0]:
            return {"t": 0.0, "p": 1.0}
        return {"t": float(np.copysign(np.inf, a[0] - b[0])), "p": 0.0}
    # Welch's formula directly: scipy's version warns of precision loss where one sample is
    # constant, a case that is well defined (all the variance is the other sample's)
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    t = (a.mean() - b.mean()) / np.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    return {"t": float(t), "p": float(2 * stats.t.sf(abs(t), df))}


def learned(champion, reactive, alpha: float = ALPHA) -> bool | None:
    """Whether the champion beats the ``reactive`` baseline on the same layouts.

    True: significantly higher mean (Welch, two-sided, p < alpha); False: not; None where the
    test cannot be made (too few lifetimes, or no reactive baseline for the morphology).
    """
    if reactive is None or len(reactive) < 2 or len(champion) < 2:
        return None
    test = welch(champion, reactive)
    return bool(np.mean(champion) > np.mean(reactive) and test["p"] < alpha)


def robustness(own, others, has_learned: bool | None, alpha: float = ALPHA) -> str:
    """The verdict on a controller re-evaluated on other morphologies (one of :data:`VERDICTS`).

    A controller that did not learn is not robust or fragile, it is "no learning"; one that
    did is "not robust" where the others are significantly worse than its own morphology,
    "robust" where they are not, and "undetermined" where no test can be made.
    """
    if has_learned is False:
        return "no learning"
    test = welch(own, others)
    if has_learned is None or np.isnan(test["p"]):
        return "undetermined"
    worse = np.mean(others) < np.mean(own)
    return "not robust" if worse and test["p"] < alpha else "robust"


def holm(p_values) -> np.ndarray:
    """Holm's step-down adjustment of a family of p-values (NaN stays NaN, is not counted)."""
    p = np.asarray(p_values, dtype=np.float64)
    out = np.full_like(p, np.nan)
    ok = np.flatnonzero(~np.isnan(p))
    order = ok[np.argsort(p[ok], kind="stable")]
    m, running = len(order), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out


def finite_or_none(x) -> float | None:
    """A number for JSON: a float, or None where it is NaN."""
    x = float(x)
    return None if np.isnan(x) else x
