"""``culture-sim analyse``: summaries with bounded intervals, comparisons, sensitivity indices."""

from __future__ import annotations

import copy
import csv
import json
import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from culture_sim.analysis import analyse
from culture_sim.analysis import summary as analysis
from culture_sim.cli import main
from culture_sim.scenario.design import Parameter, sample_design

INF = math.inf

BASE = {
    "name": "a",
    "seed": 3,
    "exposures": 3,
    "agents": [
        {"id": "m", "lengths": [20, 20, 20], "behaviour": "([10,10,0]^3 [0,10,0]^3)^2"},
        {"id": "i", "lengths": [20, 20, 20]},
    ],
    "output": {"figures": False},
}


def write(tmp_path: Path, **changes) -> Path:
    d = copy.deepcopy(BASE)
    d.update(changes)
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


def read(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def run_and_analyse(tmp_path: Path, p: Path, *measures: str) -> Path:
    out = tmp_path / "out"
    assert main(["run", str(p), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    args = [a for m in measures for a in ("--measure", m)]
    assert main(["analyse", str(out), *args]) == 0
    return out


# --- intervals --------------------------------------------------------------------------------
def test_interval_of_a_bounded_measure_stays_inside_its_bounds():
    x = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.2]  # a share near its upper bound
    m = np.mean(x)
    half = 2.447 * np.std(x, ddof=1) / math.sqrt(len(x))  # Student t, 6 df
    assert m + half > 1.0  # the symmetric interval leaves [0, 1]
    est = analysis.mean_interval(x, bounds=(0.0, 1.0))
    assert est.low <= m <= est.high <= 1.0
    assert est.low >= 0.0 and est.high - est.low > 0.05


def test_bootstrap_interval_has_about_the_normal_width():
    rng = np.random.default_rng(1)
    x = rng.normal(5.0, 2.0, size=200)
    est = analysis.mean_interval(x)
    width = 2 * 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert est.low < x.mean() < est.high
    assert abs((est.high - est.low) - width) < 0.15 * width


def test_constant_values_give_a_point_interval():
    est = analysis.mean_interval([0.5, 0.5, 0.5], bounds=(0.0, 1.0))
    assert (est.low, est.mean, est.high) == (0.5, 0.5, 0.5)
    one = analysis.mean_interval([0.3])
    assert one.n == 1 and one.mean == 0.3 and math.isnan(one.low)


def test_holm_correction():
    # sorted p: 0.01 x 3 = 0.03; 0.03 x 2 = 0.06; 0.04 x 1 = 0.04 -> kept monotone: 0.06
    assert np.allclose(analysis.holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    assert np.allclose(analysis.holm([0.5, 0.9]), [1.0, 1.0])


def test_comparison_of_separated_groups():
    c = analysis.compare([4.0, 5.0, 6.0, 7.0], [1.0, 2.0, 3.0, 3.5])
    assert c.cliffs_delta == 1.0  # every a above every b
    assert c.difference == pytest.approx(3.125)
    assert c.low < 3.125 < c.high
    assert c.p_value == pytest.approx(2 / 70)  # exact two-sided: 2 of C(8, 4) orderings


def test_difference_of_few_runs_has_welchs_interval_as_scipy():
    from scipy import stats

    a, b = [4.0, 5.0, 6.0, 7.5], [1.0, 2.0, 3.0, 3.5, 9.0]
    c = analysis.compare(a, b)
    ref = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert c.method == "welch" and not c.paired and c.test == "mann-whitney"
    assert (c.low, c.high) == (pytest.approx(ref.low, rel=1e-12), pytest.approx(ref.high))
    # two runs each: not the range of the resampled differences (a bootstrap's [1, 3] here)
    two = analysis.compare([3.0, 4.0], [1.0, 2.0])
    ref = stats.ttest_ind([3.0, 4.0], [1.0, 2.0], equal_var=False).confidence_interval()
    assert two.method == "welch" and two.low == pytest.approx(ref.low) and two.low < -1.0
    assert two.high == pytest.approx(ref.high) and two.high > 5.0


def test_difference_from_the_trustworthy_run_count_on_is_bca_as_scipy():
    from scipy import stats

    rng = np.random.default_rng(3)
    n = analysis.MIN_BOOTSTRAP_RUNS
    x, y = rng.exponential(2.0, n), rng.exponential(1.0, n + 3)
    c = analysis.compare(x, y, seed=11)
    ref = stats.bootstrap(
        (x, y),
        lambda u, v, axis=-1: np.mean(u, axis=axis) - np.mean(v, axis=axis),
        n_resamples=analysis.N_RESAMPLES,
        method="BCa",
        rng=np.random.default_rng(11),
    )
    assert c.method == "bca"
    assert c.low == pytest.approx(ref.confidence_interval.low, rel=1e-9)
    assert c.high == pytest.approx(ref.confidence_interval.high, rel=1e-9)
    assert analysis.compare(x[:-1], y).method == "welch"  # one run short in the smaller


def test_paired_difference_is_the_paired_t_interval_and_wilcoxon_test_as_scipy():
    from scipy import stats

    # a common seed moves both points alike: the differences are nearly constant
    base = np.array([1.0, 5.0, 2.0, 8.0, 3.0, 6.0])
    a, b = base + np.array([1.1, 0.9, 1.0, 1.2, 0.8, 1.05]), base
    c = analysis.compare(a, b, paired=True)
    ref = stats.ttest_rel(a, b).confidence_interval(0.95)
    assert c.paired and c.method == "paired_t" and c.test == "wilcoxon"
    assert c.low == pytest.approx(ref.low, rel=1e-12) and c.high == pytest.approx(ref.high)
    assert 0.75 < c.low < c.high < 1.25  # the unpaired interval holds 0: the seeds' spread
    unpaired = analysis.compare(a, b)
    assert unpaired.low < 0 < unpaired.high
    assert c.p_value == pytest.approx(stats.wilcoxon(a - b).pvalue)  # 2 / 2^6
    assert c.p_value == pytest.approx(2 / 64)
    # from the trustworthy count on: BCa of the mean difference (pairs resampled)
    rng = np.random.default_rng(8)
    n = analysis.MIN_BOOTSTRAP_RUNS
    y = rng.normal(0, 3, n)
    x = y + rng.exponential(1.0, n)
    c = analysis.compare(x, y, paired=True, seed=5)
    ref = stats.bootstrap(
        (x - y,), np.mean, n_resamples=analysis.N_RESAMPLES, method="BCa",
        rng=np.random.default_rng(5),
    )  # fmt: skip
    assert c.method == "bca" and c.low == pytest.approx(ref.confidence_interval.low, rel=1e-9)
    assert c.high == pytest.approx(ref.confidence_interval.high, rel=1e-9)


def test_comparisons_pair_the_points_whose_runs_share_seeds(tmp_path):
    from scipy import stats

    def columns(p, r):  # the replicate's seed moves every point alike
        return {"n_agents": 2, "traditions": 10.0 * r}

    # one point of 3 runs; then a second point sharing its seeds and a third with its own
    out = fake_folder(tmp_path, None, columns, replicates=3)
    runs = read(out / "runs.csv")
    rows = []
    for k, (shift, seed0) in enumerate([(0.0, 100), (1.0, 100), (2.0, 500)]):
        for r in range(3):
            row = dict(runs[r], run_id=len(rows), point_id=k, seed=seed0 + r)
            row["traditions"] = 10.0 * r + 3.0 * shift + 0.1 * r * r * (k + 1)
            rows.append(row)
    with open(out / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    (out / "points.csv").write_text("point_id,label\n0,p0\n1,p1\n2,p2\n")
    meta = json.loads((out / "manifest.json").read_text())
    meta["runs"] = {"total": 9, "ok": 9, "failed": 0}
    (out / "manifest.json").write_text(json.dumps(meta))
    assert main(["analyse", str(out), "--measure", "traditions"]) == 0
    comps = {(c["point_a"], c["point_b"]): c for c in read(out / "comparisons.csv")}
    assert list(read(out / "comparisons.csv")[0])[-3:] == ["ci_method", "paired", "test"]
    same = comps["0", "1"]
    assert same["paired"] == "True" and same["ci_method"] == "paired_t"
    assert same["test"] == "wilcoxon"
    v = {k: [float(x["traditions"]) for x in rows if x["point_id"] == k] for k in range(3)}
    ref = stats.ttest_rel(v[0], v[1]).confidence_interval()
    assert float(same["ci_low"]) == pytest.approx(ref.low)
    assert float(same["ci_high"]) == pytest.approx(ref.high)
    other = comps["0", "2"]
    assert other["paired"] == "False" and other["ci_method"] == "welch"
    assert other["test"] == "mann-whitney"
    ref = stats.ttest_ind(v[0], v[2], equal_var=False).confidence_interval()
    assert float(other["ci_low"]) == pytest.approx(ref.low)
    report = (out / "report.md").read_text()
    assert "share seeds" in report and "per-replicate differences" in report


# --- sensitivity ------------------------------------------------------------------------------
def ishigami(x: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def test_ishigami_indices_match_their_published_values():
    pytest.importorskip("SALib")
    space = [Parameter(f"x{k}", low=-math.pi, high=math.pi) for k in (1, 2, 3)]
    design = sample_design("sobol", space, 1024, seed=0)
    x = np.array([[p[f"x{k}"] for k in (1, 2, 3)] for p in design.points])
    table = analysis.sensitivity(design, {"y": ishigami(x)})
    got = table.set_index("parameter")
    # Ishigami & Homma (1990), a = 7, b = 0.1: analytic first-order and total indices
    s1 = {"x1": 0.3139, "x2": 0.4424, "x3": 0.0}
    st = {"x1": 0.5576, "x2": 0.4424, "x3": 0.2437}
    for name in s1:
        assert got.loc[name, "S1"] == pytest.approx(s1[name], abs=0.04), name
        assert got.loc[name, "ST"] == pytest.approx(st[name], abs=0.04), name
        assert got.loc[name, "ST_low"] <= got.loc[name, "ST"] <= got.loc[name, "ST_high"]


def test_sobol_total_index_of_a_parameter_the_model_ignores_is_near_zero(tmp_path):
    pytest.importorskip("SALib")
    design = {
        "kind": "sobol",
        "samples": 16,
        "parameters": {
            "alice.looseness": {"low": 0.0, "high": 0.5},
            # a demonstrator fixes the exposure's length: the model ignores this key
            "ticks_per_exposure": {"low": 10, "high": 100},
        },
    }
    p = write(tmp_path, design=design, alice={"proprioception": True})
    out = run_and_analyse(tmp_path, p, "final_error")
    rows = read(out / "sensitivity.csv")
    st = {r["parameter"]: float(r["ST"]) for r in rows if r["measure"] == "final_error"}
    assert set(st) == {"alice.looseness", "ticks_per_exposure"}
    assert abs(st["ticks_per_exposure"]) < 0.05
    assert st["alice.looseness"] > 0.5  # the only parameter that matters gets the variance


def test_morris_writes_elementary_effects(tmp_path):
    pytest.importorskip("SALib")
    design = {
        "kind": "morris",
        "samples": 4,
        "parameters": {
            "alice.looseness": {"low": 0.0, "high": 0.5},
            "ticks_per_exposure": {"low": 10, "high": 100},
        },
    }
    p = write(tmp_path, design=design, alice={"proprioception": True})
    out = run_and_analyse(tmp_path, p, "final_error")
    rows = {r["parameter"]: r for r in read(out / "sensitivity.csv")}
    assert float(rows["ticks_per_exposure"]["mu_star"]) == 0.0
    assert rows["alice.looseness"]["method"] == "morris"


# --- the command ------------------------------------------------------------------------------
def test_analyse_writes_summary_comparisons_and_report(tmp_path):
    p = write(tmp_path, replicates=4, sweep={"alice.looseness": [0.0, 0.3], "exposures": [2, 3]})
    out = run_and_analyse(tmp_path, p)
    summary = read(out / "summary.csv")
    assert list(summary[0])[:3] == ["point_id", "label", "measure"]
    for col in ("n", "mean", "sd", "median", "ci_low", "ci_high"):
        assert col in summary[0]
    measures = {r["measure"] for r in summary}
    assert {"final_error", "library_size", "consensus"} <= measures
    assert len(summary) == 4 * len(measures)
    for r in summary:
        if r["measure"] == "consensus" and r["ci_low"]:
            assert 0.0 <= float(r["ci_low"]) <= float(r["mean"]) <= float(r["ci_high"]) <= 1.0
    comps = read(out / "comparisons.csv")
    assert len([c for c in comps if c["measure"] == "final_error"]) == 6  # 4 points: 6 pairs
    for col in ("point_a", "point_b", "difference", "ci_low", "ci_high", "p_value", "p_holm"):
        assert col in comps[0]
    assert "cliffs_delta" in comps[0]
    assert all(float(c["p_holm"]) >= float(c["p_value"]) for c in comps if c["p_value"])
    assert not (out / "sensitivity.csv").exists()  # a grid has no sensitivity indices
    report = (out / "report.md").read_text()
    assert "final_error" in report and "alice.looseness" in report
    for line in report.splitlines():
        if line.startswith("!["):
            assert (out / line.split("(")[1].rstrip(")")).is_file(), line


def test_analyse_bad_input_exits_2_and_writes_nothing(tmp_path, capsys):
    assert main(["analyse", str(tmp_path / "nothing")]) == 2
    assert "results folder" in capsys.readouterr().err
    p = write(tmp_path)
    out = tmp_path / "out"
    assert main(["run", str(p), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    before = sorted(x.name for x in out.iterdir())
    assert main(["analyse", str(out), "--measure", "happiness"]) == 2
    err = capsys.readouterr().err
    assert "--measure" in err and "happiness" in err and "final_error" in err
    assert sorted(x.name for x in out.iterdir()) == before


# --- figures ----------------------------------------------------------------------------------
def test_learning_curves_keep_their_axes_and_bands_at_many_points(tmp_path):
    design = {
        "kind": "lhs",
        "samples": 40,
        "parameters": {"alice.looseness": {"low": 0, "high": 1}},
    }
    p = write(tmp_path, design=design)
    out = tmp_path / "out"
    assert main(["run", str(p), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    from culture_sim.figures import learning_curves, load_results

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # constrained_layout collapsing the axes warns
        fig = learning_curves(load_results(out))
        fig.canvas.draw() if hasattr(fig.canvas, "draw") else None
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig).draw()
    ax = fig.axes[0]
    assert ax.get_position().height > 0.3  # the axes were not squeezed by a 40-entry legend
    labels = [t.get_text() for t in ax.get_legend().get_texts()] if ax.get_legend() else []
    assert len(labels) <= 8
    for coll in ax.collections:  # bands: error >= 0
        for path in coll.get_paths():
            assert path.vertices[:, 1].min() >= 0.0


def test_fidelity_bands_stay_inside_the_measures_bounds(tmp_path):
    import pandas as pd

    from culture_sim.figures import Results
    from culture_sim.figures.study import fidelity_by_generation

    rng = np.random.default_rng(0)
    rows = []
    for run in range(6):
        for gen in (1, 2, 3):
            d = 0.05 if run < 5 else 0.95  # one outlier: a t interval would leave [0, 1]
            rows.append(
                {
                    "run_id": run,
                    "replicate": run,
                    "seed": run,
                    "agent": f"a{gen}",
                    "role": "imitator",
                    "generation": gen,
                    "exposure": 0,
                    "shape_disparity_to_origin": d + rng.uniform(0, 0.01),
                    "shape_disparity_to_model": d,
                    "trace_distance_to_origin": 0.0 if run < 5 else 3.0,
                    "action_edit_distance_to_origin": 1.0 if run < 5 else 0.9,
                }
            )
    table = fidelity_by_generation(Results(tmp_path, pd.DataFrame(rows), pd.DataFrame()))
    from culture_sim.figures.study import BOUNDS

    for r in table.itertuples():
        lo, hi = BOUNDS[r.measure]
        assert lo <= r.lo <= r.mean <= r.hi <= hi, r


@pytest.mark.parametrize(("n_points", "drawn"), [(3, True), (40, False)])
def test_per_point_study_figures_leave_many_points_to_analyse(tmp_path, n_points, drawn):
    import pandas as pd

    from culture_sim.figures import Results
    from culture_sim.figures.study import study_convergence

    ex, runs = [], []
    for run in range(2 * n_points):
        x = run % n_points
        ex.append(
            {"run_id": run, "replicate": 0, "seed": run, "point_id": x, "x": 0.1 * x}
            | {"agent": "0", "role": "imitator", "exposure": 0, "generation": np.nan}
        )
        runs.append(
            {"run_id": run, "point_id": x, "x": 0.1 * x, "status": "ok"}
            | {"converged_tick": 72.0 * (1 + x % 3), "traditions": 1, "consensus": 1.0}
        )
    res = Results(tmp_path, pd.DataFrame(ex), pd.DataFrame(runs))
    fig = study_convergence(res)
    assert (fig is not None) == drawn


# --- honest statistics ------------------------------------------------------------------------
SOBOL = {
    "kind": "sobol",
    "parameters": {
        "alice.looseness": {"low": 0.0, "high": 0.5},
        "ticks_per_exposure": {"low": 10, "high": 100},
    },
}


def fake_folder(tmp_path: Path, design: dict | None, columns, replicates: int = 1, **manifest):
    """A results folder written by hand (no model run): ``columns(point, replicate) -> dict``.

    The scenario is ``BASE`` with ``design``; every run of replicate ``r`` has seed ``100 + r``
    (common random numbers across points, as a design's runs have).
    """
    from culture_sim.scenario.design import design_of, point_label
    from culture_sim.scenario.schema import Scenario

    content = copy.deepcopy(BASE) | {"replicates": replicates}
    if design is not None:
        content["design"] = design
    points = design_of(Scenario.model_validate(content)).points if design else [{}]
    out = tmp_path / "fake"
    out.mkdir()
    names = list(points[0])
    with open(out / "points.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["point_id", "label", *names])
        for k, p in enumerate(points):
            w.writerow([k, point_label(p), *p.values()])
    rows = []
    for k, p in enumerate(points):
        for r in range(replicates):
            head = {"run_id": len(rows), "replicate": r, "seed": 100 + r, "point_id": k}
            rows.append(head | p | {"status": "ok", "message": "", "wall_s": 0.1} | columns(p, r))
    with open(out / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    meta = {"status": "complete", "runs": {"total": len(rows), "ok": len(rows), "failed": 0}}
    meta |= manifest
    meta["scenario"] = {"name": "a", "content": content}
    (out / "manifest.json").write_text(json.dumps(meta))
    return out


def outputs(folder: Path) -> dict[str, bytes]:
    return {f.name: f.read_bytes() for f in sorted(folder.iterdir()) if f.suffix in (".csv", ".md")}


def test_analyse_twice_on_the_same_folder_gives_the_same_bytes(tmp_path):
    pytest.importorskip("SALib")
    p = write(tmp_path, design=SOBOL | {"samples": 4}, replicates=2, alice={"proprioception": True})
    # two measures (one a share in [0, 1]): each other one adds rows of the same kinds and a
    # figure to draw (figures are not compared)
    measures = ("final_error", "consensus")
    out = run_and_analyse(tmp_path, p, *measures)
    again = ["analyse", str(out), *(a for m in measures for a in ("--measure", m))]
    first = outputs(out)
    assert "sensitivity.csv" in first and "summary.csv" in first
    assert main(again) == 0
    assert outputs(out) == first
    assert main([*again, "--seed", "7"]) == 0
    other = outputs(out)
    assert other["summary.csv"] == first["summary.csv"]  # t intervals: no resampling
    assert other["sensitivity.csv"] != first["sensitivity.csv"]  # SALib's bootstrap moved
    assert main([*again, "--seed", "7"]) == 0
    assert outputs(out) == other


def test_t_interval_of_two_runs_against_a_hand_computation():
    # mean 23.5, sd 5 / sqrt(2), t(0.975, 1 df) = tan(0.475 pi) (the Cauchy quantile)
    half = math.tan(0.475 * math.pi) * (5 / math.sqrt(2)) / math.sqrt(2)
    est = analysis.mean_interval([21.0, 26.0])
    assert est.method == "t"
    assert est.low == pytest.approx(23.5 - half, rel=1e-12)
    assert est.low == pytest.approx(-8.27, abs=0.01)  # the issue's [-8.3, 55.3]
    assert est.high == pytest.approx(23.5 + half, rel=1e-12)
    bounded = analysis.mean_interval([21.0, 26.0], bounds=(0.0, INF))
    assert (bounded.low, bounded.high) == (0.0, pytest.approx(23.5 + half, rel=1e-12))
    assert analysis.mean_interval([3.0]).method == "none"


def test_bca_interval_from_the_trustworthy_run_count_on():
    from scipy import stats

    n = analysis.MIN_BOOTSTRAP_RUNS
    assert n >= 10
    x = np.random.default_rng(5).exponential(1.0, n)
    assert analysis.mean_interval(x[:-1]).method == "t"
    est = analysis.mean_interval(x, seed=11)
    ref = stats.bootstrap(
        (x,), np.mean, n_resamples=analysis.N_RESAMPLES, method="BCa", rng=np.random.default_rng(11)
    )
    assert est.method == "bca"
    assert est.low == pytest.approx(ref.confidence_interval.low, rel=1e-9)
    assert est.high == pytest.approx(ref.confidence_interval.high, rel=1e-9)


def test_summary_says_which_interval(tmp_path):
    def columns(p, r):
        return {"n_agents": 2, "consensus": 0.5 + 0.1 * r, "traditions": 1 + r}

    out = fake_folder(tmp_path, None, columns, replicates=3)
    assert main(["analyse", str(out)]) == 0
    rows = {r["measure"]: r for r in read(out / "summary.csv")}
    assert rows["consensus"]["ci_method"] == "t"
    p = 0.975  # Student's t with 2 df: t_p = (2p - 1) sqrt(2 / (4 p (1 - p))) in closed form
    half = (2 * p - 1) * math.sqrt(2 / (4 * p * (1 - p))) * 0.1 / math.sqrt(3)
    assert float(rows["consensus"]["ci_low"]) == pytest.approx(0.6 - half, rel=1e-9)
    assert float(rows["consensus"]["ci_high"]) == pytest.approx(min(0.6 + half, 1.0), rel=1e-9)
    (tmp_path / "one").mkdir()
    one = fake_folder(tmp_path / "one", None, columns, replicates=1)
    assert main(["analyse", str(one)]) == 0
    assert {r["ci_method"] for r in read(one / "summary.csv")} == {"none"}


def test_sobol_estimates_that_cannot_be_right_are_flagged_and_left_raw():
    pytest.importorskip("SALib")
    space = [Parameter(f"x{k}", low=0.0, high=1.0) for k in (1, 2)]
    design = sample_design("sobol", space, 256, seed=0)
    # rows come as (A, AB_1, AB_2, B) per sample: A = AB_2 = 0, AB_1 = B = b with mean 0.
    # Saltelli's S1 and Jansen's ST of x1 are then 2 and 1 (the output's variance is half of
    # E[b^2]): an S1 above 1, and above ST, far beyond their intervals.
    b = np.random.default_rng(3).normal(0.0, 1.0, 256)
    b -= b.mean()
    y = np.zeros((256, 4))
    y[:, 1] = y[:, 3] = b
    table = analysis.sensitivity(design, {"y": y.ravel()}).set_index("parameter")
    x1 = table.loc["x1"]
    assert x1["S1"] == pytest.approx(2.0, abs=0.05) and x1["ST"] == pytest.approx(1.0, abs=0.05)
    assert x1["S1_low"] > 1.0  # raw: not clipped
    assert "S1 outside [0, 1]" in x1["warning"] and "S1 > ST" in x1["warning"]
    few = sample_design("sobol", space, 8, seed=0)
    y = np.random.default_rng(4).normal(size=len(few.points))
    rows = analysis.sensitivity(few, {"y": y})
    assert all("too few samples" in w for w in rows["warning"])


def test_ishigami_indices_carry_no_warning():
    pytest.importorskip("SALib")
    space = [Parameter(f"x{k}", low=-math.pi, high=math.pi) for k in (1, 2, 3)]
    design = sample_design("sobol", space, 1024, seed=0)
    x = np.array([[p[f"x{k}"] for k in (1, 2, 3)] for p in design.points])
    table = analysis.sensitivity(design, {"y": ishigami(x)})
    assert list(table["warning"].fillna("")) == ["", "", ""]
    for r in table.itertuples():  # raw intervals: SALib's estimate +- its half-width
        assert r.ST_high - r.ST == pytest.approx(r.ST - r.ST_low, rel=1e-9)
        assert r.S1_high - r.S1 == pytest.approx(r.S1 - r.S1_low, rel=1e-9)


def test_a_measure_with_missing_values_is_censored_or_explained(tmp_path):
    pytest.importorskip("SALib")

    def columns(p, r):
        loose = p["alice.looseness"]
        t50 = "" if loose > 0.3 else int(1 + 4 * loose)  # never half: empty
        rho = "" if loose > 0.4 else loose - 0.2
        return {"n_agents": 2, "t50": t50, "acquisition_distance_rho": rho, "consensus": loose}

    out = fake_folder(tmp_path, SOBOL | {"samples": 8}, columns)
    assert main(["analyse", str(out)]) == 0
    rows = [r for r in read(out / "sensitivity.csv") if r["measure"] == "t50"]
    assert len(rows) == 2
    assert all("censored" in r["warning"] for r in rows)
    report = (out / "report.md").read_text()
    assert "`t50`" in report and "censored at the run length" in report
    assert "`acquisition_distance_rho`" in report and "no indices" in report.lower()
    assert not [
        r for r in read(out / "sensitivity.csv") if r["measure"] == "acquisition_distance_rho"
    ]


def test_report_describes_t50_as_performing_and_t50_acquired_as_cumulative(tmp_path):
    def columns(p, r):
        return {"n_agents": 2, "t50": 7 + r, "t50_acquired": 3 + r}

    out = fake_folder(tmp_path, None, columns, replicates=2)
    assert main(["analyse", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "first exposure at which at least half of the imitators perform" in report
    assert "half the imitators acquired" not in report
    line = next(x for x in report.splitlines() if x.startswith("| `t50_acquired`"))
    assert "at least once" in line and "cumulative" in line


def test_p_values_say_when_replicates_share_seeds(tmp_path):
    def columns(p, r):
        return {"n_agents": 2, "consensus": p["alice.looseness"] + 0.01 * r}

    design = {"kind": "lhs", "samples": 6, "parameters": SOBOL["parameters"]}
    out = fake_folder(tmp_path, design, columns, replicates=2)
    assert main(["analyse", str(out)]) == 0
    assert "share seeds" in (out / "report.md").read_text()


def test_report_says_when_a_measure_sits_at_its_bound(tmp_path):
    def columns(p, r):
        return {"n_agents": 2, "consensus": 1.0 if r < 4 else 0.5, "traditions": 1 + r}

    out = fake_folder(tmp_path, None, columns, replicates=5)
    assert main(["analyse", str(out)]) == 0
    report = (out / "report.md").read_text()
    line = next(x for x in report.splitlines() if "`consensus`" in x and "bound" in x)
    assert "80 %" in line and "1" in line
    assert not [x for x in report.splitlines() if "`traditions`" in x and "at its" in x]


# --- the folder's state -------------------------------------------------------------------------
def test_analyse_and_plot_respect_the_folders_lock(tmp_path, capsys):
    from culture_sim.batch.lock import FolderLock

    def columns(p, r):
        return {"n_agents": 2, "consensus": 0.5 + 0.1 * r}

    out = fake_folder(tmp_path, None, columns, replicates=3)
    (out / "exposures.csv").write_text("run_id,replicate,seed,agent,role,exposure\n")
    before = sorted(x.name for x in out.iterdir())
    lock = FolderLock(out)
    try:
        assert main(["analyse", str(out)]) == 2
        err = capsys.readouterr().err
        assert "being written" in err and str(os.getpid()) in err and "--wait" in err
        assert main(["plot", str(out)]) == 2
        assert "being written" in capsys.readouterr().err
        assert sorted(x.name for x in out.iterdir() if x.name != ".culture-sim.lock") == [
            x for x in before if x != ".culture-sim.lock"
        ]
        waited = []

        def waiting(holder: str) -> None:  # the writer ends while analyse waits
            waited.append(holder)
            lock.release()

        analyse(out, wait=True, note=waiting)
    finally:
        lock.release()
    assert waited and str(os.getpid()) in waited[0]
    assert (out / "summary.csv").is_file()


def test_analyse_and_plot_say_when_a_folder_is_incomplete(tmp_path, capsys):
    out = tmp_path / "out"
    p = write(tmp_path, replicates=3)
    assert main(["run", str(p), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    manifest |= {"status": "interrupted", "runs": {"total": 8, "done": 3}}  # killed at 3 of 8
    (out / "manifest.json").write_text(json.dumps(manifest))
    capsys.readouterr()
    assert main(["analyse", str(out)]) == 0
    err = capsys.readouterr().err
    assert "incomplete" in err and "3 of 8" in err
    report = (out / "report.md").read_text()
    assert "incomplete" in report and "3 of 8" in report and "--resume" in report
    assert main(["plot", str(out)]) == 0
    err = capsys.readouterr().err
    assert "incomplete" in err and "3 of 8" in err


def test_analyse_refuses_duplicated_run_ids(tmp_path, capsys):
    def columns(p, r):
        return {"n_agents": 2, "consensus": 0.5 + 0.1 * r}

    out = fake_folder(tmp_path, None, columns, replicates=3)
    lines = (out / "runs.csv").read_text().splitlines(keepends=True)
    (out / "runs.csv").write_text("".join(lines + lines[1:3]))
    assert main(["analyse", str(out)]) == 2
    err = capsys.readouterr().err
    assert "runs.csv" in err and "run_id 0" in err and "Traceback" not in err
    assert not (out / "summary.csv").exists() and not (out / "report.md").exists()


@pytest.mark.parametrize("bad", ["inf", "-inf"])
def test_analyse_refuses_infinite_values_before_writing(tmp_path, capsys, bad):
    def columns(p, r):
        return {"n_agents": 2, "consensus": 0.5 + 0.1 * r, "traditions": bad if r == 1 else 2}

    out = fake_folder(tmp_path, None, columns, replicates=3)
    assert main(["analyse", str(out)]) == 2
    err = capsys.readouterr().err
    assert "runs.csv" in err and "traditions" in err and "run_id 1" in err
    assert not (out / "summary.csv").exists() and not (out / "report.md").exists()


def test_analyse_seed_must_be_a_whole_number(tmp_path, capsys):
    def columns(p, r):
        return {"n_agents": 2, "consensus": 0.5}

    out = fake_folder(tmp_path, None, columns, replicates=2)
    assert main(["analyse", str(out), "--seed", "-1"]) == 2
    assert "--seed" in capsys.readouterr().err
