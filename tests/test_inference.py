"""culture-sim infer: the inference: block, ABC-SMC's outputs, resume, bad input, recovery."""

from __future__ import annotations

import copy
import json
import statistics
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from culture_sim.cli import main

pyabc = pytest.importorskip("pyabc", reason="culture-sim infer needs pyabc (the [inference] extra)")

from culture_sim.inference.abc import plan_inference  # noqa: E402
from culture_sim.inference.report import posterior_summary  # noqa: E402
from culture_sim.inference.statistics import read_observed  # noqa: E402
from culture_sim.scenario.load import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

#: A tiny world (8 arms, 4 exposures): a run takes tens of milliseconds.
TINY = {
    "name": "tiny-infer",
    "seed": 11,
    "replicates": 4,
    "exposures": 4,
    "population": {
        "size": 8,
        "embodiments": [{"lengths": [20, 20, 20]}],
        "demonstrators": [{"node": 0, "behaviour": "paper.a"}, {"node": 4, "behaviour": "paper.c"}],
    },
    "graph": {"kind": "generator", "name": "watts_strogatz_graph", "params": {"k": 4, "p": 0.1}},
    "alice": {"metric": {"action": 1}, "looseness": 0.1},
    "transmission": {"choice": "conformist", "conformity": 1.0, "noise": 0.05},
    "inference": {
        "observed": "observed.csv",
        "parameters": {"transmission.noise": {"prior": "loguniform", "low": 0.001, "high": 0.5}},
        "statistics": ["spread_share", "traditions"],
        "populations": 2,
        "particles": 8,
        "replicates": 1,
    },
}
OBSERVED = "spread_share,traditions\n0.5,4\n0.3,6\n"
POSTERIOR_HEAD = ["generation", "particle", "weight", "transmission.noise", "distance"]


def write(tmp_path: Path, scenario=None, observed: str = OBSERVED, name="s.yaml") -> Path:
    (tmp_path / "observed.csv").write_text(observed)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(scenario or TINY, sort_keys=False))
    return path


def changed(path: str, value) -> dict:
    """TINY with ``value`` at the dotted ``path`` of its inference block (None deletes)."""
    data = copy.deepcopy(TINY)
    *head, last = path.split("/")
    node = data
    for part in head:
        node = node[part]
    if value is None:
        del node[last]
    else:
        node[last] = value
    return data


# --- the block and its checks ------------------------------------------------------------------
def test_the_schema_has_the_inference_block(capsys):
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert "inference" in schema["properties"]
    block = schema["$defs"]["InferenceBlock"]["properties"]
    for key in (
        "observed",
        "parameters",
        "statistics",
        "distance",
        "populations",
        "particles",
        "replicates",
    ):
        assert key in block


def test_observed_statistics_are_the_means_of_the_rows(tmp_path):
    scenario = load_scenario(write(tmp_path))
    plan = plan_inference(scenario)
    # (0.5 + 0.3) / 2 and (4 + 6) / 2, by hand
    assert plan.observed == pytest.approx({"spread_share": 0.4, "traditions": 5.0})
    assert plan.observed_runs == 2


def test_an_observed_curve_is_the_mean_share_at_each_exposure(tmp_path):
    folder = tmp_path / "obs"
    folder.mkdir()
    (folder / "runs.csv").write_text("run_id,status,consensus\n0,ok,0.2\n1,ok,0.6\n2,failed,\n")
    rows = ["run_id,exposure,tradition,adopters,reachable,share"]
    for run, shares in ((0, [0.0, 0.5, 1.0, 1.0]), (1, [0.5, 0.5, 0.0, 1.0]), (2, [9, 9, 9, 9])):
        rows += [f"{run},{e},m,0,2,{s}" for e, s in enumerate(shares)]
    (folder / "diffusion.csv").write_text("\n".join(rows) + "\n")
    block = load_scenario(write(tmp_path)).inference.model_copy(
        update={"observed": str(folder), "statistics": ["consensus"]}
    )
    from culture_sim.scenario.schema import CurveStatistic

    block.statistics.append(CurveStatistic(curve="diffusion.share", tradition="m"))
    values, n = read_observed(block, exposures=4)
    assert n == 2  # the failed run is left out
    assert values == pytest.approx(
        {
            "consensus": 0.4,
            "diffusion.share[m]@0": 0.25,
            "diffusion.share[m]@1": 0.5,
            "diffusion.share[m]@2": 0.5,
            "diffusion.share[m]@3": 1.0,
        }
    )


def test_posterior_summary_by_hand():
    class History:
        max_t = 0

        def get_distribution(self, m, t):
            return pd.DataFrame({"x": [1.0, 2.0, 3.0, 4.0]}), np.array([0.1, 0.2, 0.3, 0.4])

    from culture_sim.scenario.schema import Prior

    (row,) = posterior_summary(History(), {"x": Prior(prior="uniform", low=0, high=5)})
    assert row["mean"] == pytest.approx(3.0)  # 0.1 + 0.4 + 0.9 + 1.6
    assert row["ess"] == pytest.approx(1 / 0.30)  # (sum w)^2 / sum w^2
    # each point at its cumulative weight less half its own (0.05, 0.2, 0.45, 0.8), linear
    # in between and clamped outside: the median is 3 + (0.5 - 0.45) / (0.8 - 0.45)
    assert row["median"] == pytest.approx(22 / 7)
    assert (row["low"], row["high"]) == (1.0, 4.0)


BAD = [
    (
        "unknown path",
        "inference/parameters",
        {"transmission.nois": {"low": 0, "high": 1}},
        'inference.parameters["transmission.nois"]',
    ),
    (
        "reversed bounds",
        "inference/parameters",
        {"transmission.noise": {"low": 0.2, "high": 0.01}},
        "inference.parameters",
    ),
    (
        "outside the domain",
        "inference/parameters",
        {"transmission.noise": {"low": 0.0, "high": 2.0}},
        'inference.parameters["transmission.noise"].high',
    ),
    (
        "loguniform from 0",
        "inference/parameters",
        {"transmission.noise": {"prior": "loguniform", "low": 0.0, "high": 0.2}},
        "inference.parameters",
    ),
    (
        "integer key",
        "inference/parameters",
        {"alice.proposals": {"low": 1, "high": 4}},
        'inference.parameters["alice.proposals"]',
    ),
    (
        "not a measure",
        "inference/statistics",
        ["spread_share", "fidelity"],
        "inference.statistics[1]",
    ),
    (
        "not an observed column",
        "inference/statistics",
        ["spread_share", "consensus"],
        "inference.statistics[1]",
    ),
    ("a sweep beside it", "sweep", {"alice.looseness": [0.1, 0.2]}, "sweep"),
    ("no observed file", "inference/observed", "missing.csv", "inference.observed"),
]


@pytest.mark.parametrize("label,path,value,field", BAD, ids=[b[0] for b in BAD])
def test_bad_input_exits_2_naming_the_field_and_writes_nothing(
    tmp_path, capsys, label, path, value, field
):
    scenario = write(tmp_path, changed(path, value))
    out = tmp_path / "out"
    assert main(["infer", str(scenario), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err
    assert not out.exists()
    assert main(["validate", str(scenario)]) == 2
    assert field in capsys.readouterr().err


def test_observed_data_with_nan_exits_2(tmp_path, capsys):
    scenario = write(tmp_path, observed="spread_share,traditions\n0.5,4\n,6\n")
    out = tmp_path / "out"
    assert main(["infer", str(scenario), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "inference.statistics[0]" in err and "data row 2" in err
    assert not out.exists()


def test_a_non_empty_folder_needs_resume_and_resume_needs_an_inference(tmp_path, capsys):
    scenario = write(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "other.txt").write_text("x")
    assert main(["infer", str(scenario), "--out", str(out), "--quiet"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["infer", str(scenario), "--out", str(out), "--quiet", "--resume"]) == 2
    assert "no inference to continue" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["other.txt"]


# --- a tiny inference, end to end ----------------------------------------------------------------
@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """One serial inference of TINY (2 generations of 8 particles), its stderr kept."""
    tmp = tmp_path_factory.mktemp("tiny")
    scenario = write(tmp)
    out = tmp / "out"
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["infer", str(scenario), "--out", str(out), "--workers", "1"])
    return scenario, out, code, err.getvalue()


@pytest.mark.xdist_group("inference")
def test_a_tiny_inference_writes_the_posterior(tiny):
    _, out, code, err = tiny
    assert code == 0
    for name in ("posterior.csv", "abc.db", "manifest.json", "report.md"):
        assert (out / name).is_file(), name
    for name in ("posterior_marginals.png", "posterior_pairs.png", "epsilon.png"):
        assert (out / "figures" / name).stat().st_size > 1000, name
    post = pd.read_csv(out / "posterior.csv")
    assert list(post.columns) == POSTERIOR_HEAD
    assert sorted(post["generation"].unique()) == [0, 1]
    for _, g in post.groupby("generation"):
        assert len(g) == 8 and list(g["particle"]) == list(range(8))
        assert g["weight"].sum() == pytest.approx(1.0)  # normalised importance weights
    # every particle lies in the prior's support
    assert post["transmission.noise"].between(0.001, 0.5).all()
    assert (post["distance"] >= 0).all()
    # each generation's progress line, on stderr
    assert "generation 1/2" in err and "generation 2/2" in err


@pytest.mark.xdist_group("inference")
def test_the_report_says_what_was_averaged(tiny):
    _, out, _, _ = tiny
    report = (out / "report.md").read_text()
    assert "means over its 2 run(s)" in report  # the observed CSV's two rows
    assert "means over its 1 run(s) at the particle's settings" in report
    for text in ("95 % interval", "ESS", "Runs used", "acceptance rate", "transmission.noise"):
        assert text in report
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    assert manifest["runs"]["generations"] == 2
    assert manifest["scenario"]["content"]["inference"]["particles"] == 8


@pytest.mark.xdist_group("inference")
def test_the_runs_used_add_up(tiny):
    _, out, _, _ = tiny
    history = pyabc.History(f"sqlite:///{out / 'abc.db'}")
    pops = history.get_all_populations()
    manifest = json.loads((out / "manifest.json").read_text())
    # one run per evaluated particle (replicates 1), calibration sample included
    assert manifest["runs"]["total"] == int(pops["samples"].sum())
    assert (pops.loc[pops["t"] >= 0, "particles"] == 8).all()


@pytest.mark.xdist_group("inference")
def test_quiet_prints_nothing_and_serial_runs_repeat(tiny, tmp_path, capsys):
    scenario, out, _, _ = tiny
    again = tmp_path / "again"
    assert (
        main(
            ["infer", str(scenario), "--out", str(again), "--workers", "1", "--quiet", "--no-plots"]
        )
        == 0
    )
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
    # one process, the same master seed: the same particles
    assert (again / "posterior.csv").read_bytes() == (out / "posterior.csv").read_bytes()


@pytest.mark.xdist_group("inference")
def test_resume_continues_a_stopped_inference(tiny, tmp_path, capsys):
    scenario, out, _, _ = tiny
    part = tmp_path / "part"
    argv = ["infer", str(scenario), "--out", str(part), "--workers", "1", "--quiet", "--no-plots"]
    assert main([*argv, "--set", "inference.populations=1"]) == 0
    first = pd.read_csv(part / "posterior.csv")
    assert list(first["generation"].unique()) == [0]
    assert main([*argv, "--resume", "--set", "inference.populations=3"]) == 0
    post = pd.read_csv(part / "posterior.csv")
    assert sorted(post["generation"].unique()) == [0, 1, 2]
    pd.testing.assert_frame_equal(post[post["generation"] == 0], first)
    # the second generation's epsilon is below the first's (the median of its distances)
    history = pyabc.History(f"sqlite:///{part / 'abc.db'}")
    eps = history.get_all_populations().set_index("t")["epsilon"]
    assert eps[1] <= eps[0] and eps[2] <= eps[1]
    manifest = json.loads((part / "manifest.json").read_text())
    assert len(manifest["resumed"]) == 1
    # a resume under another scenario is refused
    assert main([*argv, "--resume", "--set", "exposures=5"]) == 2
    assert "another scenario" in capsys.readouterr().err


@pytest.mark.xdist_group("inference")
def test_an_interrupted_inference_keeps_its_generations_and_resumes(tiny, tmp_path, monkeypatch):
    scenario, out, _, _ = tiny
    from culture_sim.inference.abc import ParticleModel

    # the first run (same seed, one process) evaluated this many particles up to generation 0
    history = pyabc.History(f"sqlite:///{out / 'abc.db'}")
    pops = history.get_all_populations()
    stop_at = int(pops.loc[pops["t"] <= 0, "samples"].sum())
    calls = []
    runs = ParticleModel.runs

    def interrupted(self, parameters, seed):
        calls.append(1)
        if len(calls) > stop_at:  # the first particle of generation 1: a Ctrl+C
            raise KeyboardInterrupt
        return runs(self, parameters, seed)

    monkeypatch.setattr(ParticleModel, "runs", interrupted)
    part = tmp_path / "part"
    argv = ["infer", str(scenario), "--out", str(part), "--workers", "1", "--quiet"]
    assert main(argv) == 130
    manifest = json.loads((part / "manifest.json").read_text())
    assert manifest["status"] == "interrupted" and manifest["runs"]["generations"] == 1
    kept = pd.read_csv(part / "posterior.csv")
    assert list(kept["generation"].unique()) == [0]
    monkeypatch.setattr(ParticleModel, "runs", runs)
    assert main([*argv, "--resume"]) == 0
    post = pd.read_csv(part / "posterior.csv")
    assert sorted(post["generation"].unique()) == [0, 1]
    pd.testing.assert_frame_equal(post[post["generation"] == 0], kept)
    full = pd.read_csv(out / "posterior.csv")
    pd.testing.assert_frame_equal(kept, full[full["generation"] == 0])
    assert json.loads((part / "manifest.json").read_text())["status"] == "complete"


@pytest.mark.xdist_group("inference")
def test_the_default_pool_runs_the_particles(tiny, tmp_path):
    scenario, _, _, _ = tiny
    out = tmp_path / "pool"
    assert (
        main(
            [
                "infer",
                str(scenario),
                "--out",
                str(out),
                "--workers",
                "2",
                "--quiet",
                "--no-plots",
                "--set",
                "inference.populations=1",
            ]
        )
        == 0
    )
    post = pd.read_csv(out / "posterior.csv")
    assert len(post) == 8 and post["weight"].sum() == pytest.approx(1.0)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["engine"]["kind"] == "process-pool"


@pytest.mark.xdist_group("inference")
def test_a_dask_cluster_runs_the_particles(tiny, tmp_path):
    distributed = pytest.importorskip("distributed")
    scenario, _, _, _ = tiny
    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    )
    try:
        out = tmp_path / "dask"
        argv = [
            "infer",
            str(scenario),
            "--out",
            str(out),
            "--quiet",
            "--no-plots",
            "--scheduler",
            cluster.scheduler_address,
            "--set",
            "inference.populations=1",
        ]
        assert main(argv) == 0
    finally:
        cluster.close()
    post = pd.read_csv(out / "posterior.csv")
    assert len(post) == 8 and post["weight"].sum() == pytest.approx(1.0)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["engine"]["kind"] == "dask"


# --- recovery ------------------------------------------------------------------------------------
#: Repeated recoveries of the worked study (the seeds of ``python -m benchmarks.bench_infer
#: --coverage 10``: one worker, so the same intervals as that study's).
RECOVERIES = 10
#: The chance of a false alarm the coverage check allows when the intervals are calibrated.
ALARM = 0.01


def fewest_covering(n: int, level: float, alarm: float = ALARM) -> int:
    """The largest ``k`` with ``P(X < k) <= alarm`` for ``X ~ Binomial(n, level)``: so many of
    ``n`` calibrated ``level`` intervals cover the truth but with probability ``alarm``."""
    from scipy.stats import binom

    return max(k for k in range(n + 1) if binom.cdf(k - 1, n, level) <= alarm)


@pytest.mark.slow
@pytest.mark.timeout(6 * 3600)
def test_recovery_covers_the_truth_over_seeds(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the repository's benchmarks package
    from benchmarks.bench_infer import TRUTH, coverage, coverage_table

    result = coverage(RECOVERIES, tmp_path)
    table = coverage_table(result)
    print(table, file=sys.stderr)

    def covered(path):
        truth = TRUTH[path]
        return sum(
            f["parameters"][path]["low"] <= truth <= f["parameters"][path]["high"]
            for f in result["fits"]
        )

    # 10 calibrated 95 % intervals: P(6 or fewer cover) = 0.0010, P(7 or fewer) = 0.0115, so
    # fewer than 7 is a biased or overconfident fit (bound: 7)
    k = fewest_covering(RECOVERIES, 0.95)
    assert covered("transmission.noise") >= k, (k, table)
    # the conformity is not identified by final-exposure statistics (docs/inference.md): its
    # posterior stays close to its prior (a 95 % interval of the prior itself spans 0.95 of
    # it); an interval of less than half the prior in most fits would mean that it is
    # identified, and its coverage is then to be checked like the noise's
    shares = [f["parameters"]["transmission.conformity"]["prior_share"] for f in result["fits"]]
    assert statistics.median(shares) >= 0.5, table
