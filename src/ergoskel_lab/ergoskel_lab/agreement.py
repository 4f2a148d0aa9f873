"""Bland–Altman agreement of an estimate with its truth: bias, 95 % limits, t-test of the
bias, Spearman's rho and RMSE (the seed's statistics, Figures 22-26)."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
from scipy import stats


@dataclasses.dataclass(frozen=True)
class Agreement:
    """How well an estimate agrees with the truth; differences are estimate - truth."""

    name: str
    unit: str
    n: int                  # paired samples, both finite
    mean_diff: float        # bias
    sd_diff: float          # sample SD (ddof 1) of the differences
    loa_low: float          # mean - 1.96 SD: 95 % limits of agreement
    loa_high: float         # mean + 1.96 SD
    p_value: float          # one-sample t-test of the differences against 0
    spearman_rho: float
    spearman_p: float
    rmse: float
    percent_error: float    # RMSE / (max - min of the truth) * 100
    saturated_share: float  # fraction of the n samples where any insole sensor is saturated


def agreement(estimate, truth, name: str, unit: str, saturated=None) -> Agreement:
    """Bland-Altman, t-test, Spearman and RMSE of ``estimate`` against ``truth``.

    Samples where either is NaN are dropped pairwise. ``saturated`` is one
    flag per sample, or per sample and sensor (any sensor counts). Raises
    ValueError with fewer than 3 pairs, too few for an SD and a test.
    """
    e = np.ravel(np.asarray(estimate, dtype=float))
    t = np.ravel(np.asarray(truth, dtype=float))
    if e.shape != t.shape:
        raise ValueError(f'{name}: {e.size} estimates against {t.size} truth samples')
    if saturated is None:
        sat = np.zeros(e.size, dtype=bool)
    else:
        sat = np.asarray(saturated, dtype=bool)
        sat = np.any(sat, axis=-1) if sat.ndim > 1 else np.ravel(sat)
        if sat.shape != e.shape:
            raise ValueError(f'{name}: {sat.size} saturation flags for {e.size} samples')
    ok = np.isfinite(e) & np.isfinite(t)
    n = int(np.count_nonzero(ok))
    if n < 3:
        raise ValueError(f'{name}: only {n} samples where both the estimate and the truth are '
                         'finite; at least 3 are needed')
    e, t, sat = e[ok], t[ok], sat[ok]
    d = e - t
    mean, sd = float(np.mean(d)), float(np.std(d, ddof=1))
    if sd > 0.0:
        p = float(stats.ttest_1samp(d, 0.0).pvalue)
    else:  # all differences equal: t is 0/0 or infinite, so take its limit
        p = 1.0 if mean == 0.0 else 0.0
    with warnings.catch_warnings():  # a constant input has no ranks: rho is NaN, not a warning
        warnings.simplefilter('ignore')
        sp = stats.spearmanr(e, t)
    rmse = float(np.sqrt(np.mean(d ** 2)))
    span = float(np.ptp(t))
    return Agreement(name=name, unit=unit, n=n, mean_diff=mean, sd_diff=sd,
                     loa_low=mean - 1.96 * sd, loa_high=mean + 1.96 * sd, p_value=p,
                     spearman_rho=float(sp.statistic), spearman_p=float(sp.pvalue), rmse=rmse,
                     percent_error=100.0 * rmse / span if span > 0.0 else math.nan,
                     saturated_share=float(np.mean(sat)))
