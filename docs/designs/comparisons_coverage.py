"""Coverage of the intervals of ``comparisons.csv`` (the numbers of docs/designs.md).

``python docs/designs/comparisons_coverage.py``: for two independent normal points (means 1
and 0, sd 1) the share of 95 % intervals of the difference that hold the true difference 1,
the bootstrap (BCa, else percentiles, as the table's intervals were made for every run count)
against Welch's t; for two points with common random numbers (a seed effect of sd 3 shared by
both, noise sd 0.5), the coverage and mean width of the paired t interval against Welch's.
Below 20 runs ``culture_sim.analysis.summary.compare`` gives these t intervals, which are
scipy's (``ttest_ind(equal_var=False)``, ``ttest_rel``; ``tests/test_analysis.py``). 400
samples each (a share's standard error is about 1.1 points at 95 %). Under a minute of CPU.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import stats

REPS = 400


def _difference(u, v, axis=-1):
    return u.mean(axis) - v.mean(axis)


def _bootstrap(x, y, rng):
    for method in ("BCa", "percentile"):
        r = stats.bootstrap(
            (x, y), _difference, n_resamples=1000, method=method, vectorized=True, rng=rng
        )
        lo, hi = r.confidence_interval
        if not (np.isnan(lo) or np.isnan(hi)):
            break
    return lo, hi


def main() -> None:
    """Print the coverage of each interval by run count."""
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(1)
    for n in (2, 5, 10):
        boot = welch = 0
        for _ in range(REPS):
            x, y = rng.normal(1, 1, n), rng.normal(0, 1, n)
            lo, hi = _bootstrap(x, y, rng)
            boot += lo <= 1 <= hi
            c = stats.ttest_ind(x, y, equal_var=False).confidence_interval()
            welch += c.low <= 1 <= c.high
        print(f"independent, {n} runs: bootstrap {boot / REPS:.3f}, Welch {welch / REPS:.3f}")
    for n in (2, 5, 10):
        hp = hw = 0
        wp = ww = 0.0
        for _ in range(REPS):
            s = rng.normal(0, 3, n)  # the seed's effect, common to both points
            x, y = 1 + s + rng.normal(0, 0.5, n), s + rng.normal(0, 0.5, n)
            c = stats.ttest_rel(x, y).confidence_interval()
            u = stats.ttest_ind(x, y, equal_var=False).confidence_interval()
            hp += c.low <= 1 <= c.high
            hw += u.low <= 1 <= u.high
            wp += c.high - c.low
            ww += u.high - u.low
        print(
            f"common seeds, {n} runs: paired {hp / REPS:.3f} (width {wp / REPS:.2f}), "
            f"Welch {hw / REPS:.3f} (width {ww / REPS:.2f})"
        )


if __name__ == "__main__":
    main()
