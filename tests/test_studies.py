"""The studies of scenarios/studies/: reduced versions by default, the full ones marked slow."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from culture_sim import run_scenario
from culture_sim.figures import load_results
from culture_sim.figures import study as study_plots

STUDIES = Path(__file__).resolve().parents[1] / "scenarios" / "studies"


def reduced(name: str, tmp_path: Path, **changes) -> Path:
    """A copy of a study with some top-level or dotted keys changed."""
    content = yaml.safe_load((STUDIES / name).read_text())
    for path, value in changes.items():
        *head, leaf = path.split("__")
        node = content
        for key in head:
            node = node[key]
        node[leaf] = value
    out = tmp_path / name
    out.write_text(yaml.safe_dump(content, sort_keys=False))
    return out


def run(path: Path, out: Path) -> None:
    summary = run_scenario(path, out, workers=1, progress=False)
    assert summary.exit_code == 0


def test_fidelity_chain_reduced(tmp_path):
    path = reduced("fidelity_chain.yaml", tmp_path, replicates=2, exposures=2)
    out = tmp_path / "out"
    run(path, out)
    ex = pd.read_csv(out / "exposures.csv", dtype={"agent": str, "model": str})
    assert sorted(ex["generation"].unique()) == list(range(21))
    imitators = ex[ex["role"] == "imitator"]
    # each generation observes the previous one
    assert (imitators["model"] == imitators["agent"].map(lambda a: f"g{int(a[1:]) - 1:02d}")).all()
    # learning exposures 0, 1 and the demonstration exposure 2
    assert sorted(imitators["exposure"].unique()) == [0, 1, 2]
    # action identity to the 3-joint origin only for 3-joint arms
    three = imitators["n_joints"] == 3
    assert imitators.loc[~three, "action_identity_to_origin"].isna().all()
    assert imitators.loc[three, "action_identity_to_origin"].between(0, 1).all()
    assert imitators["shape_disparity_to_origin"].between(0, 1).all()
    res = load_results(out)
    table = study_plots.fidelity_by_generation(res)
    assert set(table["point"]) == {"action metric", "state metric", "effect metric"}
    assert sorted(table["generation"].unique()) == list(range(1, 21))
    assert (table["n"] <= 2).all() and (table["lo"] <= table["mean"] + 1e-12).all()
    assert (out / "figures" / "study_fidelity.png").is_file()


def test_emergence_rings_reduced(tmp_path):
    path = reduced(
        "emergence_rings.yaml",
        tmp_path,
        replicates=2,
        exposures=6,
        sweep={"population.size": [3, 6]},
    )
    out = tmp_path / "out"
    run(path, out)
    runs = pd.read_csv(out / "runs.csv")
    assert sorted(runs["n_agents"].unique()) == [3, 6]
    assert (runs["n_edges"] == runs["n_agents"]).all()  # a ring
    assert runs["traditions"].between(1, runs["n_agents"]).all()
    assert runs["consensus"].between(0, 1).all()
    done = runs["converged_tick"].dropna()
    assert (done <= 6 * 72 - 72).all()  # a window of 72 stable ticks must fit in the run
    for name in ("study_convergence", "study_diversity"):
        assert (out / "figures" / f"{name}.png").is_file()
    assert not (out / "figures" / "study_fidelity.png").exists()  # no chain here


def test_topology_reduced(tmp_path):
    path = reduced("topology.yaml", tmp_path, replicates=2, exposures=4, population__size=12)
    out = tmp_path / "out"
    run(path, out)
    res = load_results(out)
    labels = study_plots.point_labels(res)
    assert list(labels.values()) == ["ring", "small-world", "scale-free", "complete"]
    runs = res.runs.copy()
    runs["topology"] = runs["graph"]  # the swept graph's column: its short text
    edges = runs.groupby("topology")["n_edges"].unique()
    # directed observation edges: ring n, Watts-Strogatz k=4 undirected n*k/2 both ways,
    # Barabasi-Albert m=2: (n - m) * m undirected both ways, complete n (n - 1)
    assert edges["ring"].tolist() == [12]
    assert edges["small-world"].tolist() == [48]
    assert edges["scale-free"].tolist() == [40]
    assert edges["complete"].tolist() == [132]
    emergent = study_plots.emergent_behaviours(res)
    assert sorted(emergent) == sorted(runs["run_id"])
    assert all(len(b) == 12 and b[0][1].shape == (72, 4) for b in emergent.values())
    for name in ("study_convergence", "study_diversity"):
        assert (out / "figures" / f"{name}.png").is_file()


def test_mean_ci_against_a_hand_computation():
    m, lo, hi = study_plots.mean_ci([2.0, 4.0])
    # t_{0.975, 1} = 12.7062; sd = sqrt(2); half width = 12.7062 * sqrt(2) / sqrt(2)
    assert m == 3.0 and hi - m == pytest.approx(12.7062, abs=1e-3)
    assert np.isnan(study_plots.mean_ci([np.nan])[0])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fidelity_chain", "emergence_rings", "topology"])
def test_full_study(name, tmp_path):
    out = tmp_path / name
    cmd = [
        sys.executable,
        "-m",
        "culture_sim",
        "run",
        str(STUDIES / f"{name}.yaml"),
        "--out",
        str(out),
        "--workers",
        "2",
        "--quiet",
    ]
    assert subprocess.run(cmd, check=False).returncode == 0
    runs = pd.read_csv(out / "runs.csv")
    assert (runs["status"] == "ok").all()
    figures = {p.stem for p in (out / "figures").glob("*.png")}
    wanted = (
        {"study_fidelity"} if name == "fidelity_chain" else {"study_convergence", "study_diversity"}
    )
    assert wanted <= figures


def _final_by_group(out: Path, group) -> pd.DataFrame:
    """Share of each group's imitators performing each seeded tradition at the last exposure."""
    ex = pd.read_csv(out / "exposures.csv", dtype={"agent": str, "tradition": str})
    last = ex[(ex["role"] == "imitator") & (ex["exposure"] == ex["exposure"].max())].copy()
    last["group"] = last["agent"].map(group)
    last["performs"] = last["tradition"].where(last["acquired"].astype(str) == "True", "none")
    return last.groupby("group")["performs"].value_counts(normalize=True).unstack().fillna(0)


def test_karate_reduced(tmp_path):
    path = reduced(
        "karate_two_traditions.yaml",
        tmp_path,
        replicates=2,
        exposures=3,
        graph__path=str(STUDIES / "graphs" / "karate.graphml"),
    )
    out = tmp_path / "out"
    run(path, out)
    runs = pd.read_csv(out / "runs.csv")
    assert runs["spread_share"].between(0, 1).all()
    diff = pd.read_csv(out / "diffusion.csv", dtype={"tradition": str})
    assert set(diff["tradition"]) == {"0", "33"} and len(diff) == 2 * 2 * 3
    assert (diff["reachable"] == 32).all() and diff["share"].between(0, 1).all()
    trans = pd.read_csv(out / "transmission.csv", dtype={"agent": str, "model": str})
    assert len(trans) == 2 * 32 * 3
    figures = {p.stem for p in (out / "figures").glob("*.png")}
    assert {"diffusion_graph", "diffusion_curves", "fidelity_distance"} <= figures


@pytest.mark.slow
def test_karate_two_leaders_split_the_club(tmp_path):
    import networkx as nx

    out = tmp_path / "out"
    run(STUDIES / "karate_two_traditions.yaml", out)
    club = dict(nx.read_graphml(STUDIES / "graphs" / "karate.graphml").nodes(data="club"))
    shares = _final_by_group(out, club)
    assert shares.loc["Mr. Hi", "0"] > 2 * shares.loc["Mr. Hi", "33"]
    assert shares.loc["Officer", "33"] > 2 * shares.loc["Officer", "0"]


@pytest.mark.slow
def test_sparse_bridges_keep_traditions_at_home(tmp_path):
    out = tmp_path / "out"
    run(STUDIES / "two_communities.yaml", out)
    runs = pd.read_csv(out / "runs.csv")
    assert (runs["acquisition_distance_rho"].dropna() > -1).all()
    ex = pd.read_csv(out / "exposures.csv", dtype={"agent": str, "tradition": str})
    for path, rows in ex.groupby("graph.path"):
        sub = tmp_path / Path(path).stem
        sub.mkdir()
        rows.to_csv(sub / "exposures.csv", index=False)
    sparse = _final_by_group(tmp_path / "two_communities_sparse", lambda a: int(a) < 40)
    dense = _final_by_group(tmp_path / "two_communities_dense", lambda a: int(a) < 40)
    home = lambda s: s.loc[True, "0"] + s.loc[False, "40"]  # noqa: E731
    away = lambda s: s.loc[True, "40"] + s.loc[False, "0"]  # noqa: E731
    assert home(sparse) > 3 * away(sparse)
    assert away(dense) / home(dense) > away(sparse) / home(sparse)


# --- the ALICE-option studies (alice.correspondence, granularity, history) ------------------
def test_fig10_correspondence_reduced(tmp_path):
    sweep = {"alice.correspondence": ["clamp", "one_to_one", "many_to_one"]}
    path = reduced("fig10_correspondence.yaml", tmp_path, replicates=1, exposures=2, sweep=sweep)
    out = tmp_path / "out"
    run(path, out)
    table = study_plots.imitation_summary(load_results(out))
    assert set(table.index.get_level_values("point")) == {
        "correspondence=clamp",
        "correspondence=one_to_one",
        "correspondence=many_to_one",
    }
    assert set(table.index.get_level_values("agent")) == {"imitator0", "imitator1"}
    assert (table["runs"] == 1).all() and table["shape_to_origin"].between(0, 1).all()
    # the mappings are not all the same run: the [30,30] arm's error differs between them
    errors = table.xs("imitator0", level="agent")["error_last"]
    assert errors.nunique() > 1


def test_granularity_and_history_reduced(tmp_path):
    sweep = {"alice.granularity": [1, 8, {"model": 8, "match": "end"}]}
    small = dict(replicates=1, exposures=1, alice__proposals=2)
    path = reduced("granularity.yaml", tmp_path, sweep=sweep, **small)
    run(path, tmp_path / "g")
    table = study_plots.imitation_summary(load_results(tmp_path / "g"))
    points = list(dict.fromkeys(table.index.get_level_values("point")))
    assert points == ["granularity=1", "granularity=8", "granularity=8 end"]
    keys = table.xs("s7", level="agent")["keys"]
    # pattern (c) is 72 actions: 9 segments of 8, so at most 9 keys at granularity 8
    assert keys["granularity=8"] <= 9 and keys["granularity=8 end"] <= 9
    path = reduced(
        "history.yaml", tmp_path, replicates=1, exposures=2, sweep={"alice.history": [0, 3]}
    )
    run(path, tmp_path / "h")
    table = study_plots.imitation_summary(load_results(tmp_path / "h"))
    assert list(dict.fromkeys(table.index.get_level_values("point"))) == ["history=0", "history=3"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig10_correspondence", "granularity", "history"])
def test_full_alice_option_study(name, tmp_path):
    out = tmp_path / name
    cmd = [sys.executable, "-m", "culture_sim", "run", str(STUDIES / f"{name}.yaml")]
    cmd += ["--out", str(out), "--workers", "2", "--quiet", "--set", "output.figures=false"]
    assert subprocess.run(cmd, check=False).returncode == 0
    table = study_plots.imitation_summary(load_results(out))
    assert (
        table["runs"] == yaml.safe_load((STUDIES / f"{name}.yaml").read_text())["replicates"]
    ).all()


def test_bounded_bands_are_the_student_t_interval_clipped_to_the_bounds():
    # the figures' bands are computed, not bootstrapped (scipy.stats' import and 10^4
    # resamples of thousands of arms cost more than the rest of a population's figure)
    from scipy import stats

    x = np.array([0.9, 1.0, 1.0, 0.6, 1.0, 1.0])
    m = x.mean()
    half = stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size)
    assert m + half > 1  # the t interval leaves the bounds: clipped
    assert study_plots.mean_ci(x, bounds=(0, 1)) == pytest.approx((m, m - half, 1.0), rel=1e-9)
    assert study_plots.mean_ci([3.0, 5.0, np.nan], bounds=(0, np.inf))[1] == 0.0
    assert study_plots.mean_ci([0.5], bounds=(0, 1)) == (0.5, 0.5, 0.5)
