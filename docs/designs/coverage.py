"""Coverage of the intervals ``culture-sim analyse`` reports (the tables of docs/designs.md).

``python docs/designs/coverage.py``: for means, the share of 95 % Student-t and BCa bootstrap
intervals that hold the true mean, by number of runs and distribution (1,000 samples each);
for Sobol indices, the share of SALib's 95 % intervals of the Ishigami function's indices that
hold the analytic values, by base samples N (200 repetitions), and how often an interval is
wider than 1. A few minutes of CPU.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import stats

REPS = 1000
ISHIGAMI_S1 = np.array([0.3139, 0.4424, 0.0])  # a = 7, b = 0.1 (Ishigami & Homma 1990)
ISHIGAMI_ST = np.array([0.5576, 0.4424, 0.2437])


def mean_coverage() -> None:
    """Print the coverage of t and BCa intervals of the mean by distribution and runs."""
    rng = np.random.default_rng(1)
    draws = {
        "normal": (lambda n: rng.normal(0, 1, (REPS, n)), 0.0),
        "exponential": (lambda n: rng.exponential(1, (REPS, n)), 1.0),
        "log-normal": (lambda n: rng.lognormal(0, 1, (REPS, n)), math.exp(0.5)),
        "beta(0.5, 0.5)": (lambda n: rng.beta(0.5, 0.5, (REPS, n)), 0.5),
        "binomial share": (lambda n: rng.binomial(10, 0.9, (REPS, n)) / 10, 0.9),
    }
    print("distribution runs t bca")
    for name, (draw, mu) in draws.items():
        for n in (3, 5, 8, 10, 15, 20, 30, 50):
            x = draw(n)
            m, sd = x.mean(axis=1), x.std(axis=1, ddof=1)
            x, m, sd = x[sd > 0], m[sd > 0], sd[sd > 0]
            half = stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n)
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")
                ci = stats.bootstrap(
                    (x,), np.mean, axis=-1, n_resamples=2000, method="BCa", rng=rng
                ).confidence_interval
            ok = ~np.isnan(ci.low)
            bca = np.mean((ci.low[ok] <= mu) & (mu <= ci.high[ok]))
            print(f"{name} {n} {np.mean(np.abs(m - mu) <= half):.3f} {bca:.3f}")


def ishigami(x: np.ndarray) -> np.ndarray:
    """The Ishigami function, a = 7, b = 0.1, of the rows of ``x``."""
    return np.sin(x[:, 0]) + 7 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])


def sobol_coverage(reps: int = 200) -> None:
    """Print the coverage of SALib's Sobol intervals of the Ishigami function by N."""
    from SALib.analyze import sobol
    from SALib.sample import sobol as sample

    problem = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-math.pi, math.pi]] * 3}
    print("N cover_S1 cover_ST wider_than_1")
    for n in (8, 16, 32, 64, 128, 256):
        c1 = ct = wide = 0
        for r in range(reps):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                x = sample.sample(problem, n, calc_second_order=False, seed=r + 1)
                res = sobol.analyze(
                    problem, ishigami(x), calc_second_order=False, seed=np.random.default_rng(r)
                )
            c1 += np.sum(np.abs(res["S1"] - ISHIGAMI_S1) <= res["S1_conf"])
            ct += np.sum(np.abs(res["ST"] - ISHIGAMI_ST) <= res["ST_conf"])
            wide += np.sum((2 * res["S1_conf"] > 1) | (2 * res["ST_conf"] > 1))
        k = 3 * reps
        print(f"{n} {c1 / k:.3f} {ct / k:.3f} {wide / k:.3f}")


if __name__ == "__main__":
    mean_coverage()
    sobol_coverage()
