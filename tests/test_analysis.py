"""``culture-sim analyse``: summaries with bounded intervals, comparisons, sensitivity indices."""

from __future__ import annotations

import copy
import csv
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from culture_sim.analysis import summary as analysis
from culture_sim.cli import main
from culture_sim.scenario.design import Parameter, sample_design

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
def test_bootstrap_interval_of_a_bounded_measure_stays_inside_its_bounds():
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
    from culture_sim.figures.core import learning_curves, load_results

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

    from culture_sim.figures.core import Results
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

    from culture_sim.figures.core import Results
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
