"""Network-based diffusion analysis: likelihoods by hand, recovery of a known s, the command."""

from __future__ import annotations

import csv
import json
import math

import networkx as nx
import numpy as np
import pytest
from scipy import sparse

from culture_sim.cli import main
from culture_sim.inference.nbda import (
    COLUMNS,
    DROP_95,
    Diffusion,
    aicc,
    events,
    fit,
    folder_diffusions,
    oada_loglik,
    simulate,
    tada_loglik,
)
from culture_sim.scenario import load_scenario

HEADER = list(COLUMNS)


def _diffusion(edges, times, end, n=4) -> Diffusion:
    """Individuals 0..n-1; ``edges`` (j, i, a_ji): i observes j."""
    w = np.zeros((n, n))
    for j, i, a in edges:
        w[i, j] = a
    return Diffusion([str(k) for k in range(n)], sparse.csr_matrix(w), np.array(times), end)


# A (0) knows from the start; 0 -> 1 weight 2, 1 -> 2 weight 1; 3 observes nobody, never learns.
CHAIN = _diffusion([(0, 1, 2.0), (1, 2, 1.0)], [0.0, 1.0, 2.0, math.inf], end=3.0)


@pytest.mark.parametrize("s", [0.0, 0.5, 1.0, 7.0])
def test_oada_likelihood_by_hand(s):
    # first event: 1 of {1, 2, 3} with connections (2, 0, 0); then 2 of {2, 3} with (1, 0)
    by_hand = math.log((1 + 2 * s) / (3 + 2 * s)) + math.log((1 + s) / (2 + s))
    assert oada_loglik(events([CHAIN]), s) == pytest.approx(by_hand, rel=1e-12)


@pytest.mark.parametrize(("lam", "s"), [(0.1, 0.0), (0.3, 2.0), (1.5, 0.2)])
def test_tada_likelihood_by_hand(lam, s):
    # (0,1]: 1 acquires at rate lam(1+2s), 2 and 3 survive at lam; (1,2]: 2 acquires at
    # lam(1+s), 3 survives; (2,3]: 3 survives
    acquire = math.log(-math.expm1(-lam * (1 + 2 * s))) + math.log(-math.expm1(-lam * (1 + s)))
    by_hand = acquire - 4 * lam
    assert tada_loglik(events([CHAIN]), lam, s) == pytest.approx(by_hand, rel=1e-12)


def test_tied_acquirers_get_the_probability_of_both_orders():
    # 0 -> 1 and 0 -> 2, both recorded at time 1; neither observes the other, so the
    # probability of the tie is the sum over the two orders (Efron's is exact here)
    d = _diffusion([(0, 1, 1.0), (0, 2, 1.0)], [0.0, 1.0, 1.0, math.inf], end=1.0)
    for s in (0.0, 1.0, 4.0):
        first = (1 + s) / (3 + 2 * s)
        second = (1 + s) / (2 + s)
        assert oada_loglik(events([d]), s) == pytest.approx(math.log(2 * first * second))


def test_asocial_oada_is_the_log_of_the_risk_sets():
    ev = events([CHAIN])
    assert oada_loglik(ev, 0.0) == pytest.approx(-math.log(3) - math.log(2))


def test_tada_baseline_without_a_network_is_the_binomial_rate():
    # no edges, observed at 1, 2, 3, 4: every step of a naive individual is a Bernoulli trial
    # with p = 1 - exp(-lambda0)
    d = _diffusion([], [0.0, 1.0, 3.0, math.inf], end=4.0)
    d.observed = np.array([1.0, 2.0, 3.0, 4.0])
    tada = next(f for f in fit([d]) if f.model == "tada")
    acquired, survived = 2, 2 + 4  # 1 at time 1; 2 at 3 (after two naive steps); 3 never
    assert tada.lambda0 == pytest.approx(-math.log(1 - acquired / (acquired + survived)))
    assert math.isnan(tada.s)  # nobody was connected to a knowledgeable individual


def test_tada_cuts_at_recorded_times_when_observations_are_unknown():
    # recorded at 1 and 3 only: 2 acquired somewhere in (1, 3], a gap of length 2; naive
    # time: 2 for (0, 1], 3 for (0, 4]
    d = _diffusion([], [0.0, 1.0, 3.0, math.inf], end=4.0)
    lam = 0.3
    by_hand = math.log(-math.expm1(-lam)) + math.log(-math.expm1(-2 * lam)) - lam * (1 + 4)
    assert tada_loglik(events([d]), lam, 0.0) == pytest.approx(by_hand)


def test_aicc_formula():
    assert aicc(-10.0, 2, 20) == pytest.approx(20 + 4 + 12 / 17)
    assert aicc(-10.0, 0, 5) == 20.0
    assert math.isnan(aicc(-1.0, 2, 3))


def test_profile_interval_ends_are_the_chi_squared_drop():
    rng = np.random.default_rng(3)
    w = nx.to_scipy_sparse_array(nx.watts_strogatz_graph(80, 4, 0.1, seed=3), format="csr")
    data = [simulate(w, 2.0, 0.02, demonstrators=[0], end=25, rng=rng) for _ in range(4)]
    oada = fit(data)[0]
    ev = events(data)
    assert 0 < oada.s_low < oada.s < oada.s_high < math.inf
    for end in (oada.s_low, oada.s_high):
        assert oada_loglik(ev, end) == pytest.approx(oada.log_likelihood - DROP_95, abs=1e-6)
    assert oada_loglik(ev, oada.s) >= oada_loglik(ev, oada.s * 1.01)
    assert oada_loglik(ev, oada.s) >= oada_loglik(ev, oada.s * 0.99)


def test_pure_social_spread_gives_an_unbounded_s():
    # on a path 0 -> 1 -> 2 -> ..., each acquires right after its model: no asocial learning
    n = 8
    d = _diffusion([(k, k + 1, 1.0) for k in range(n - 1)], [float(k) for k in range(n)], n, n)
    oada, tada = fit([d])
    assert math.isinf(oada.s) and math.isinf(oada.s_high) and oada.s_low > 0
    assert math.isinf(tada.s) and tada.lambda0 == 0.0 and tada.social_rate > 0


W_RECOVERY = nx.to_scipy_sparse_array(nx.watts_strogatz_graph(100, 6, 0.1, seed=1), format="csr")
S_TRUE, LAMBDA0_TRUE = 3.0, 0.01


def _recoveries(repeats: int, continuous: bool, diffusions: int = 3, seed: int = 1):
    rng = np.random.default_rng(seed)
    out = {"oada": [], "tada": []}
    for _ in range(repeats):
        data = [
            simulate(
                W_RECOVERY,
                S_TRUE,
                LAMBDA0_TRUE,
                demonstrators=[0],
                end=30,
                rng=rng,
                continuous=continuous,
            )
            for _ in range(diffusions)
        ]
        for f in fit(data):
            out[f.model].append(f)
    return out


@pytest.mark.parametrize("continuous", [False, True])
def test_a_large_simulated_data_set_recovers_s(continuous):
    # 20 pooled diffusions: the estimate within 3 standard errors (from the 95 % interval's
    # width, 2 x 1.96 standard errors) of the truth, the interval covering it
    fits = _recoveries(1, continuous, diffusions=20, seed=7)
    for model in ("oada", "tada"):
        f = fits[model][0]
        se = (f.s_high - f.s_low) / (2 * 1.96)
        assert abs(f.s - S_TRUE) < 3 * se, (model, f.s, se)
        assert f.s_low <= S_TRUE <= f.s_high
        assert f.aicc < f.aicc_asocial
    assert fits["tada"][0].lambda0 == pytest.approx(LAMBDA0_TRUE, rel=0.3)


@pytest.mark.slow
@pytest.mark.parametrize("continuous", [False, True])
def test_interval_coverage_over_many_simulated_data_sets(continuous):
    # 200 data sets: coverage of the 95 % intervals within 3 binomial standard deviations of
    # 0.95 (0.904 .. 0.996), the median estimate within 3 standard errors of a median
    # (1.2533 sd / sqrt(N), the sd from the interquartile range) of the truth
    n = 200
    fits = _recoveries(n, continuous)
    band = 3 * math.sqrt(0.95 * 0.05 / n)
    for model, rows in fits.items():
        covered = np.mean([f.s_low <= S_TRUE <= f.s_high for f in rows])
        assert 0.95 - band <= covered <= 0.95 + band, (model, covered)
        s = np.array([f.s for f in rows])
        sd = np.subtract(*np.percentile(s, [75, 25])) / 1.349
        assert abs(np.median(s) - S_TRUE) < 3 * 1.2533 * sd / math.sqrt(n), (model, s)


# --- the command line -------------------------------------------------------------------------
def _write(path, text):
    path.write_text(text)
    return path


def _user_data(tmp_path, rows="individual,time\na,0\nb,1\nc,2\nd,\ne,2\nf,1\ng,\n"):
    edges = _write(tmp_path / "edges.txt", "a b\nb c\na e 2\nc d\ng f\n")
    data = _write(tmp_path / "acq.csv", rows)
    return data, edges


def _table(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_command_on_user_data_writes_both_models(tmp_path, capsys):
    data, edges = _user_data(tmp_path)
    assert main(["nbda", "--acquisitions", str(data), "--network", str(edges)]) == 0
    with open(tmp_path / "nbda.csv", newline="") as fh:
        assert next(csv.reader(fh)) == HEADER
    rows = _table(tmp_path / "nbda.csv")
    assert [r["model"] for r in rows] == ["oada", "tada"]
    assert all(r["n"] == "4" for r in rows)  # b, c, e and f acquired after the start
    assert rows[0]["lambda0"] == "" and float(rows[1]["lambda0"]) > 0
    assert "What `s` means" in (tmp_path / "nbda.md").read_text()
    assert (tmp_path / "nbda_profile.png").read_bytes().startswith(b"\x89PNG")


def test_no_plots_draws_no_figure(tmp_path):
    data, edges = _user_data(tmp_path)
    assert main(["nbda", "--acquisitions", str(data), "--network", str(edges), "--no-plots"]) == 0
    assert (tmp_path / "nbda.csv").exists() and not (tmp_path / "nbda_profile.png").exists()


def test_command_on_an_order_fits_oada_alone(tmp_path):
    data, edges = _user_data(tmp_path, "individual,order,demonstrator\na,,true\nb,1,\nc,2,\n")
    out = tmp_path / "out"
    assert (
        main(["nbda", "--acquisitions", str(data), "--network", str(edges), "--out", str(out)]) == 0
    )
    rows = _table(out / "nbda.csv")
    assert [r["model"] for r in rows] == ["oada"] and rows[0]["n"] == "2"
    assert "not in the CSV: never acquired" in (out / "nbda.md").read_text()


def test_undirected_edge_list_is_both_directions(tmp_path):
    data, edges = _user_data(tmp_path)
    both = _write(tmp_path / "both.txt", "a b\nb a\nb c\nc b\na e 2\ne a 2\nc d\nd c\ng f\nf g\n")
    for name, argv in (("one", [str(edges), "--undirected"]), ("two", [str(both)])):
        out = tmp_path / name
        assert (
            main(["nbda", "--acquisitions", str(data), "--network", *argv, "--out", str(out)]) == 0
        )
    assert (tmp_path / "one" / "nbda.csv").read_text() == (
        tmp_path / "two" / "nbda.csv"
    ).read_text()


def test_ties_together_counts_the_tied_as_knowledgeable(tmp_path):
    # c and e both at time 2; with ties together, d (observing c) has a connection during
    # (1, 2] but still did not acquire: the likelihood differs from ties apart
    data, edges = _user_data(tmp_path)
    got = {}
    for ties in ("apart", "together"):
        out = tmp_path / ties
        argv = ["--acquisitions", str(data), "--network", str(edges), "--out", str(out)]
        assert main(["nbda", *argv, "--ties", ties]) == 0
        got[ties] = _table(out / "nbda.csv")[0]["log_likelihood"]
        assert f"ties {ties}" in (out / "nbda.md").read_text()
    assert got["apart"] != got["together"]


BAD_USER = [
    ("unknown individual", "individual,time\na,0\nzz,1\n", "line 3, individual"),
    ("malformed line", "individual,time\na,0\nb,1,3\n", "line 3"),
    ("negative time", "individual,time\na,0\nb,-1\n", "line 3, time"),
    ("text time", "individual,time\na,0\nb,soon\n", "line 3, time"),
    ("no time column", "individual,when\na,0\nb,1\n", "time"),
    ("no individual column", "who,time\na,0\nb,1\n", "individual"),
    ("listed twice", "individual,time\na,0\nb,1\nb,2\n", "line 4, individual"),
    ("demonstrator with a time", "individual,time,demonstrator\na,3,true\nb,1,\n", "line 2, time"),
    ("nobody acquired", "individual,time\na,0\nb,\n", "time"),
]


@pytest.mark.parametrize(("label", "rows", "field"), BAD_USER, ids=[b[0] for b in BAD_USER])
def test_bad_user_data_exits_2_naming_file_and_field(tmp_path, capsys, label, rows, field):
    data, edges = _user_data(tmp_path, rows)
    _write(tmp_path / "nbda.csv", "kept\n")
    assert main(["nbda", "--acquisitions", str(data), "--network", str(edges)]) == 2
    err = capsys.readouterr().err
    assert f"{data}: {field}: expected" in err and "Traceback" not in err
    assert (tmp_path / "nbda.csv").read_text() == "kept\n"  # nothing written
    assert not (tmp_path / "nbda.md").exists() and not (tmp_path / "nbda_profile.png").exists()
    assert not list(tmp_path.glob(".*.tmp"))


def test_a_link_planted_in_the_output_is_replaced_not_followed(tmp_path):
    data, edges = _user_data(tmp_path)
    outside = _write(tmp_path / "outside.txt", "keep\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "nbda.csv").symlink_to(outside)
    argv = ["--acquisitions", str(data), "--network", str(edges), "--out", str(out)]
    assert main(["nbda", *argv]) == 0
    assert outside.read_text() == "keep\n" and not (out / "nbda.csv").is_symlink()


def test_bad_network_line_exits_2_naming_the_line(tmp_path, capsys):
    data, edges = _user_data(tmp_path)
    _write(edges, "a b\nb c d e\n")
    assert main(["nbda", "--acquisitions", str(data), "--network", str(edges)]) == 2
    assert f"{edges}: line 2: expected" in capsys.readouterr().err


def test_end_before_the_last_time_exits_2(tmp_path, capsys):
    data, edges = _user_data(tmp_path)
    assert main(["nbda", "--acquisitions", str(data), "--network", str(edges), "--end", "1"]) == 2
    assert "--end" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [["nbda"], ["nbda", "somewhere", "--acquisitions", "a.csv"], ["nbda", "--acquisitions", "a"]],
)
def test_folder_or_acquisitions_not_both(argv, capsys):
    assert main(argv) == 2
    assert "Traceback" not in capsys.readouterr().err


SCENARIO = """\
name: nbda-fixture
seed: 5
replicates: 2
exposures: 4
agents:
  - {id: d, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: x, lengths: [20, 20, 20]}
  - {id: y, lengths: [20, 20, 20]}
  - {id: z, lengths: [20, 20, 20]}
graph: {kind: edges, edges: [[d, x], [x, y], [y, z], [d, z, 3]]}
"""
ACQUISITIONS = """\
run_id,agent,first_exposure,source,source_distance,path_length,distance,tradition
0,x,0,d,1,1,1,m
0,y,1,x,2,2,2,m
0,z,,,,,,
1,x,1,d,1,1,1,m
1,y,0,x,2,2,2,m
1,z,,,,,,
"""


def _folder(tmp_path, acquisitions=ACQUISITIONS):
    """A results folder's manifest (the scenario of its runs) and an acquisitions table."""
    scen = _write(tmp_path / "fixture.yaml", SCENARIO)
    folder = tmp_path / "results"
    folder.mkdir()
    content = load_scenario(str(scen)).resolved()
    manifest = {"scenario": {"path": str(scen), "content": content}}
    _write(folder / "manifest.json", json.dumps(manifest))
    _write(folder / "acquisitions.csv", acquisitions)
    return folder


def test_command_on_a_results_folder_pools_its_runs(tmp_path):
    folder = _folder(tmp_path)
    assert main(["nbda", str(folder)]) == 0
    rows = _table(folder / "nbda.csv")
    assert [r["model"] for r in rows] == ["oada", "tada"] and rows[0]["n"] == "4"
    assert "ties together" in (folder / "nbda.md").read_text()


# OADA by hand on the fixture, the connection being the share of attention on knowledgeable
# models (x watches d only; y watches x; z watches y with weight 1 and d with weight 3).
# Ties apart (knowledge counts from the next exposure):
#   run 0, exposure 0: at risk x, y, z with connections (1, 0, 3/4); x acquires
#   run 0, exposure 1: at risk y, z with (1, 3/4); y acquires
#   run 1, exposure 0: at risk x, y, z with (1, 0, 3/4); y acquires (from nobody)
#   run 1, exposure 1: at risk x, z with (1, 1/4 + 3/4); x acquires
# Ties together (knowledge counts from the exposure of acquisition):
#   run 0, exposure 0: (1, 1, 3/4), x acquires; exposure 1: (1, 1/4 + 3/4), y acquires
#   run 1, exposure 0: (1, 0, 1), y acquires; exposure 1: (1, 1), x acquires
FOLDER_BY_HAND = {
    "apart": lambda s: (
        math.log((1 + s) / (3 + 1.75 * s))
        + math.log((1 + s) / (2 + 1.75 * s))
        + math.log(1 / (3 + 1.75 * s))
        + math.log((1 + s) / (2 + 2 * s))
    ),
    "together": lambda s: (
        math.log((1 + s) / (3 + 2.75 * s))
        + math.log((1 + s) / (2 + 2 * s))
        + math.log(1 / (3 + 2 * s))
        + math.log((1 + s) / (2 + 2 * s))
    ),
}


@pytest.mark.parametrize("ties", ["apart", "together"])
def test_a_results_folder_rebuilds_each_runs_graph_and_attention(tmp_path, ties):
    data = folder_diffusions(_folder(tmp_path), ties)
    ev = events(data.groups[""])
    for s in (0.5, 1.0, 4.0):
        assert oada_loglik(ev, s) == pytest.approx(FOLDER_BY_HAND[ties](s), rel=1e-12)


def test_command_on_a_folder_culture_sim_run_wrote(tmp_path):
    scen = _write(tmp_path / "fixture.yaml", SCENARIO)
    folder = tmp_path / "ran"
    assert (
        main(["run", str(scen), "--out", str(folder), "--workers", "1", "--quiet", "--no-plots"])
        == 0
    )
    assert main(["nbda", str(folder)]) == 0
    acquired = [r for r in _table(folder / "acquisitions.csv") if r["first_exposure"] != ""]
    rows = _table(folder / "nbda.csv")
    assert [r["model"] for r in rows] == ["oada", "tada"]
    assert all(int(r["n"]) == len(acquired) for r in rows)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda t: t.replace("0,y,1,", "0,nobody,1,"), "acquisitions.csv: agent"),
        (lambda t: t.replace("first_exposure", "first"), "acquisitions.csv: first_exposure"),
        (lambda t: t.replace("0,y,1,", "0,y,9,"), "acquisitions.csv: first_exposure"),
        (
            lambda t: "\n".join(
                ",".join(c if k != 2 or n == 0 else "" for k, c in enumerate(line.split(",")))
                for n, line in enumerate(t.splitlines())
            ),
            "acquisitions.csv: first_exposure: expected at least one",
        ),
    ],
)
def test_bad_results_folder_exits_2(tmp_path, capsys, change, field):
    folder = _folder(tmp_path, change(ACQUISITIONS))
    assert main(["nbda", str(folder)]) == 2
    assert field in capsys.readouterr().err
    assert not (folder / "nbda.csv").exists()


def test_a_folder_without_acquisitions_exits_2(tmp_path, capsys):
    assert main(["nbda", str(tmp_path)]) == 2
    assert "acquisitions.csv" in capsys.readouterr().err
