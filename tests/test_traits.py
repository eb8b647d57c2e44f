"""Choice rules at extreme settings, naive arms, payoff bias, initial traits and ideal learners.

Expected values come from the rules' definitions and from the textbook models of cultural
transmission (Boyd & Richerson 1985; Cavalli-Sforza & Feldman 1981), not from the code's output.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from culture_sim.model.transmission import TransmissionSettings, choice_weights


# --- every rule keeps its choice at extreme settings --------------------------------------
def test_weight_extreme_weights_keep_their_proportions():
    # the sum overflows: 1e308 + 1e308 is inf in floating point
    p = choice_weights(TransmissionSettings(), np.array([1e308, 1e308, 1e-300]))
    assert np.allclose(p, [0.5, 0.5, 0.0])


def test_uniform_ignores_extreme_weights():
    p = choice_weights(TransmissionSettings(choice="uniform"), np.array([1e308, 1e308, 1e-300]))
    assert np.allclose(p, [1 / 3, 1 / 3, 1 / 3])


def test_conformist_700_attends_the_majority():
    # 3^700 overflows; the minority's share is (2/3)^700 = 1e-123 of the majority's
    t = TransmissionSettings(choice="conformist", conformity=700.0)
    p = choice_weights(t, np.ones(5), labels=np.array([1, 1, 1, 2, 2]))
    assert np.allclose(p, [1 / 3, 1 / 3, 1 / 3, 0, 0])
    t = TransmissionSettings(choice="conformist", conformity=1e-300)  # every class alike
    p = choice_weights(t, np.ones(3), labels=np.array([1, 1, 2]))
    assert np.allclose(p, [0.25, 0.25, 0.5])


def test_prestige_exponent_1000_attends_the_most_prestigious():
    t = TransmissionSettings(choice="prestige", prestige_exponent=1000.0)
    p = choice_weights(t, np.ones(3), prestige=np.array([5.0, 4.0, 0.5]))
    assert np.allclose(p, [1, 0, 0])
    t = TransmissionSettings(choice="prestige", prestige_exponent=-1000.0)
    p = choice_weights(t, np.ones(3), prestige=np.array([5.0, 4.0, 0.5]))
    assert np.allclose(p, [0, 0, 1])


def test_success_selectivity_50_attends_the_lowest_error():
    # exp(-50 * 15) and exp(-50 * 25) both underflow to 0
    t = TransmissionSettings(choice="success", selectivity=50.0)
    p = choice_weights(t, np.array([1.0, 1.0, 2.0]), errors=np.array([25.0, 15.0, 20.0]))
    assert np.allclose(p, [0, 1, 0])
    # two models at the lowest error share it by weight
    p = choice_weights(t, np.array([1.0, 3.0, 2.0]), errors=np.array([15.0, 15.0, 20.0]))
    assert np.allclose(p, [0.25, 0.75, 0])


def test_payoff_extreme_payoffs_keep_their_proportions():
    t = TransmissionSettings(choice="payoff")
    p = choice_weights(t, np.array([10.0, 10.0]), payoffs=np.array([1e308, 1e307]))
    assert np.allclose(p, [10 / 11, 1 / 11])
    p = choice_weights(t, np.array([1.0, 1.0]), payoffs=np.array([1e-320, 1e-322]))
    assert np.allclose(p, [1, 0], atol=0.02)  # subnormal: 100 : 1 within their precision


def test_payoff_bias_is_weight_times_payoff():
    t = TransmissionSettings(choice="payoff")
    p = choice_weights(t, np.array([1.0, 2.0, 1.0]), payoffs=np.array([2.0, 1.0, 4.0]))
    assert np.allclose(p, np.array([2, 2, 4]) / 8)


# --- naive arms ---------------------------------------------------------------------------
def test_naive_ignore_leaves_arms_that_have_not_performed_out_of_the_classes():
    labels = np.array([-1, -1, -1, -1, -1, 3])  # five naive neighbours and a demonstrator
    count = TransmissionSettings(choice="conformist", conformity=3.0)
    p = choice_weights(count, np.ones(6), labels=labels)
    assert math.isclose(p[5], 1 / (1 + 5**3))
    ignore = TransmissionSettings(choice="conformist", conformity=3.0, naive="ignore")
    assert np.allclose(choice_weights(ignore, np.ones(6), labels=labels), [0, 0, 0, 0, 0, 1])
    # nobody has performed: by weight
    p = choice_weights(ignore, np.array([1.0, 3.0]), labels=np.array([-1, -1]))
    assert np.allclose(p, [0.25, 0.75])
    # payoff: naive arms are left out too
    t = TransmissionSettings(choice="payoff", naive="ignore")
    p = choice_weights(t, np.ones(3), labels=np.array([-1, 2, 4]), payoffs=np.array([9.0, 1, 3]))
    assert np.allclose(p, [0, 0.25, 0.75])


def test_bad_transmission_settings_are_refused():
    for kw in (
        {"naive": "skip"},
        {"default_payoff": 0.0},
        {"payoffs": {"m": -1.0}},
        {"payoffs": {"m": math.inf}},
    ):
        with pytest.raises(ValueError):
            TransmissionSettings(**kw)


# --- ideal learners -----------------------------------------------------------------------
from culture_sim.alice import AliceSettings  # noqa: E402
from culture_sim.model import CultureModel  # noqa: E402
from culture_sim.model.specs import AgentSpec  # noqa: E402
from culture_sim.rabit.behaviour import parse_behaviour  # noqa: E402

L3 = (20.0, 20.0, 20.0)
A = parse_behaviour("[10,0,0]^2 [0,10,0]^2")
C = parse_behaviour("[0,0,-10]^2 [-10,0,0]^2")


def ideal(name, initial=None, label=None, lengths=L3, corr=None, **transmission):
    alice = AliceSettings.of({"correspondence": corr}) if corr else AliceSettings()
    return AgentSpec(
        name,
        lengths,
        alice=alice,
        learner="ideal",
        initial=initial,
        initial_label=label,
        transmission=TransmissionSettings(**transmission),
    )


def both_engines(specs, graph, **kw):
    """Run on both engines; the exposures rows must be equal; return the reference's model."""
    models = [CultureModel(specs, graph, engine=e, **kw) for e in ("reference", "fast")]
    out = [m.run() for m in models]
    a, b = (r.exposures for r in out)
    assert len(a) == len(b) > 0
    for x, y in zip(a, b, strict=True):
        assert x.keys() == y.keys()
        for k in x:
            assert x[k] == y[k] or (x[k] != x[k] and y[k] != y[k]), (k, x[k], y[k])
    models[0].exposures = a
    return models[0]


def test_ideal_chain_performs_the_demonstration_exactly():
    demo = AgentSpec("d", L3, behaviour=parse_behaviour("([10,0,0]^3 [0,-10,10]^3)^2"))
    specs = [demo, ideal("i0"), ideal("i1")]
    g = nx.DiGraph([("d", "i0"), ("i0", "i1")])
    r = both_engines(specs, g, exposures=3, rng=1)
    rows = [x for x in r.exposures if x["role"] == "imitator"]
    assert len(rows) == 6
    for x in rows:
        # i1 first copies i0 before i0 has performed: it stands outstretched
        first = (x["agent"], x["exposure"]) == ("i1", 0)
        assert (x["tradition"] == "d") != first and x["acquired"] is not first
        assert x["error"] is None and x["library_keys"] is None
    # i0 performs d's behaviour from its first exposure, i1 from its second (i0's first)
    assert np.array_equal(r.last_behaviours["i1"][1], demo.behaviour)
    ident = {(x["agent"], x["exposure"]): x["action_identity_to_origin"] for x in rows}
    assert ident[("i0", 0)] == 1.0 and ident[("i1", 1)] == 1.0 and ident[("i1", 0)] < 1.0


def test_ideal_learner_of_another_embodiment_copies_through_the_correspondence():
    beh = parse_behaviour("[10,10,-10]^2 [0,-10,0]^2")
    specs = [AgentSpec("d", L3, behaviour=beh), ideal("two", lengths=(30.0, 30.0))]
    r = both_engines(specs, nx.DiGraph([("d", "two")]), exposures=2, rng=1)
    # clamp from 3 joints to 2: the smaller arm's joints 1, 2 correspond to joints 2, 3
    assert np.array_equal(r.last_behaviours["two"][1], beh[:, 1:])
    specs = [AgentSpec("d", L3, behaviour=beh), ideal("two", lengths=(30.0, 30.0), corr="mirror")]
    r = both_engines(specs, nx.DiGraph([("d", "two")]), exposures=2, rng=1)
    assert np.array_equal(r.last_behaviours["two"][1], -beh[:, 1:])


def test_initial_behaviours_are_classes_before_the_first_exposure():
    # five naive neighbours beside one that starts with a behaviour: D = 3 attends it with
    # probability 1 / (1 + 5^3) counting the naive, 1 ignoring them
    for naive, expected in (("ignore", 1.0), ("count", 1 / 126)):
        picks = []
        for seed in range(40):
            specs = [ideal("x", choice="conformist", conformity=3.0, naive=naive)]
            specs += [ideal("a", initial=A, label="A")] + [ideal(f"n{k}") for k in range(5)]
            g = nx.DiGraph([(s.id, "x") for s in specs[1:]] + [("x", s.id) for s in specs[1:]])
            r = CultureModel(specs, g, exposures=1, ticks_per_exposure=4, rng=seed).run()
            row = next(x for x in r.exposures if x["agent"] == "x")
            picks.append(row["model"] == "a")
            assert (row["tradition"] == "A") == (row["model"] == "a")
        if expected == 1.0:
            assert all(picks)
        else:  # 40 draws at 1/126: at most 3 with probability > 0.999
            assert sum(picks) <= 3


# --- the textbook models on a complete graph of ideal learners ----------------------------
def complete_population(n_a: int, n: int, **transmission):
    specs = [
        ideal(str(k), A if k < n_a else C, "A" if k < n_a else "C", **transmission)
        for k in range(n)
    ]
    g = nx.complete_graph([s.id for s in specs], create_using=nx.DiGraph)
    return specs, g


def shares_after(n_a, n, rounds, replicates, **transmission):
    """Share of A after each round, per replicate: ``(replicates, rounds)``."""
    specs, g = complete_population(n_a, n, **transmission)
    out = np.zeros((replicates, rounds))
    for r in range(replicates):
        res = CultureModel(
            specs,
            g,
            exposures=rounds,
            ticks_per_exposure=4,
            rng=1000 + r,
            engine="fast",
            measures=False,
        ).run()
        for x in res.exposures:
            out[r, x["exposure"]] += (x["tradition"] == "A") / n
    return out


def one_round_expectation(n_a, n, attraction):
    """Expected share of A after one round, each learner excluding itself from its models.

    ``attraction(a, c)``: probability of copying A with ``a`` models of A and ``c`` of C.
    Returns the expected share and its per-replicate variance (independent draws).
    """
    q = [attraction(n_a - 1, n - n_a)] * n_a + [attraction(n_a, n - n_a - 1)] * (n - n_a)
    q = np.array(q)
    return q.mean(), float((q * (1 - q)).sum()) / n**2


def assert_mean(shares, mean, var, replicates):
    se = math.sqrt(var / replicates)  # binomial standard error of the replicates' mean
    assert abs(shares.mean() - mean) < 4 * se, (shares.mean(), mean, se)


@pytest.mark.parametrize("d", [2.0, 3.0])
def test_conformist_round_meets_the_textbook_share(d):
    n, n_a, reps = 40, 24, 150
    shares = shares_after(n_a, n, 1, reps, choice="conformist", conformity=d)[:, 0]
    mean, var = one_round_expectation(n_a, n, lambda a, c: a**d / (a**d + c**d))
    p = n_a / n
    # the large-population formula, for scale: it differs from the exact mean by < 0.01 here
    assert abs(mean - p**d / (p**d + (1 - p) ** d)) < 0.01
    assert_mean(shares, mean, var, reps)


def test_unbiased_copying_keeps_the_share_with_binomial_drift():
    n, n_a, reps = 40, 16, 300
    shares = shares_after(n_a, n, 1, reps, choice="uniform")[:, 0]
    mean, var = one_round_expectation(n_a, n, lambda a, c: a / (a + c))
    assert mean == pytest.approx(n_a / n)  # exactly p, self-exclusion and all
    assert var == pytest.approx((n_a / n) * (1 - n_a / n) / n, rel=0.01)
    assert_mean(shares, mean, var, reps)
    # sample variance of a normal-ish mean: its standard error is var * sqrt(2 / (reps - 1))
    assert abs(shares.var(ddof=1) - var) < 4 * var * math.sqrt(2 / (reps - 1))


def test_payoff_bias_follows_the_replicator_map():
    n, n_a, reps, b_a, b_c = 40, 12, 150, 3.0, 1.0
    shares = shares_after(n_a, n, 1, reps, choice="payoff", payoffs={"A": b_a})[:, 0]
    mean, var = one_round_expectation(n_a, n, lambda a, c: a * b_a / (a * b_a + c * b_c))
    p = n_a / n
    assert abs(mean - p * b_a / (p * b_a + (1 - p) * b_c)) < 0.01
    assert_mean(shares, mean, var, reps)


@pytest.mark.slow
def test_unbiased_drift_over_many_rounds_keeps_p_in_expectation():
    n, n_a, reps, rounds = 40, 16, 400, 10
    shares = shares_after(n_a, n, rounds, reps, choice="uniform")
    p = n_a / n
    # Wright-Fisher: E[p_t] = p; Var[p_t] = p(1-p)(1 - (1 - 1/N)^t) with N = n
    final = shares[:, -1]
    var_t = p * (1 - p) * (1 - (1 - 1 / n) ** rounds)
    assert abs(final.mean() - p) < 4 * math.sqrt(var_t / reps)
    assert abs(final.var(ddof=1) - var_t) < 4 * var_t * math.sqrt(2 / (reps - 1))


# --- scenario keys ------------------------------------------------------------------------
import copy  # noqa: E402
import csv  # noqa: E402

import yaml  # noqa: E402

from culture_sim.cli import main  # noqa: E402

SCENARIO = {
    "name": "traits",
    "seed": 2,
    "exposures": 2,
    "learner": "ideal",
    "ticks_per_exposure": 4,
    "population": {
        "size": 10,
        "embodiments": [{"lengths": [20, 20, 20]}],
        "initial": {"[10,0,0]^4": 0.6, "[0,0,10]^4": 0.4},
    },
    "graph": {"kind": "complete"},
    "transmission": {"choice": "payoff", "payoffs": {"[10,0,0]^4": 2.0}, "naive": "ignore"},
    "output": {"figures": False},
}


def write(tmp_path, d, name="s.yaml"):
    f = tmp_path / name
    f.write_text(yaml.safe_dump(d))
    return f


def read(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_population_initial_shares_and_payoff_run_from_the_command_line(tmp_path):
    d = copy.deepcopy(SCENARIO)
    d["sweep"] = {"transmission.default_payoff": [0.5, 1.0]}
    f = write(tmp_path, d)
    assert main(["run", str(f), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    rows = read(tmp_path / "out" / "exposures.csv")
    assert {r["transmission.default_payoff"] for r in rows} == {"0.5", "1.0"}
    assert {r["tradition"] for r in rows} <= {"[10,0,0]^4", "[0,0,10]^4"}
    assert all(r["error"] == "" and r["role"] == "imitator" for r in rows)


def test_initial_counts_are_the_shares_of_the_learners(tmp_path):
    # uniform copying for one exposure of 0 rounds is not possible: count the initial layout
    from culture_sim.scenario import load_scenario
    from culture_sim.scenario.parts import build_parts

    d = copy.deepcopy(SCENARIO)
    d["population"]["size"] = 9
    d["population"]["demonstrators"] = [{"node": 0, "behaviour": "[10,0,0]^4"}]
    d["population"]["initial"] = {"[0,0,10]^4": 0.5}  # half of 8 learners; the rest naive
    sc = load_scenario(write(tmp_path, d))
    for seed in (1, 2):
        specs = build_parts(sc, seed).specs
        assert sum(s.initial is not None for s in specs) == 4
        assert specs[0].initial is None and specs[0].is_demonstrator


BAD = [
    (("learner",), "copy", "learner"),
    (("population", "learner"), "textbook", "population.learner"),
    (("transmission", "naive"), "skip", "transmission.naive"),
    (("transmission", "default_payoff"), 0, "transmission.default_payoff"),
    (("transmission", "payoffs"), {"m": -1}, "transmission.payoffs.m"),
    (("transmission", "choice"), "payof", "transmission.choice"),
    (("population", "initial"), {"[10,0,0]^4": 0.7, "[0,0,10]^4": 0.4}, "population.initial"),
    (("population", "initial"), {"[10,0,0]^3": 1.0}, "population.initial"),
    (("population", "initial"), {"[20,0,0]^4": 1.0}, "population.initial"),
    (("population", "initial"), {"paper.z": 1.0}, "population.initial"),
]


@pytest.mark.parametrize("path,value,field", BAD, ids=[b[2] + str(k) for k, b in enumerate(BAD)])
def test_bad_trait_keys_exit_2_naming_the_field(tmp_path, capsys, path, value, field):
    d = copy.deepcopy(SCENARIO)
    cur = d
    for p in path[:-1]:
        cur = cur[p]
    cur[path[-1]] = value
    f = write(tmp_path, d)
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and field in err and "Traceback" not in err, err
    assert not out.exists()


def test_initial_is_for_learners_of_either_kind_and_not_demonstrators(tmp_path, capsys):
    d = {
        "name": "a",
        "agents": [
            {"id": "d", "lengths": [20, 20, 20], "behaviour": "[10,0,0]^4"},
            {"id": "i", "lengths": [20, 20, 20], "initial": "[0,0,10]^4"},
        ],
        "output": {"figures": False},
    }
    f = write(tmp_path, d)
    assert main(["validate", str(f)]) == 0  # an ALICE learner
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out), "--quiet"]) == 0
    rows = [r for r in read(out / "exposures.csv") if r["agent"] == "i"]
    assert rows and all(int(r["library_keys"]) > 0 for r in rows)
    # an ALICE learner's segments are answered by their own actions: k' = k only
    d["agents"][1]["alice"] = {"granularity": {"model": 2, "imitator": 1}}
    assert main(["validate", str(write(tmp_path, d))]) == 2
    err = capsys.readouterr().err
    assert "agents[1].initial" in err and "granularity" in err
    d["agents"][1]["alice"] = {"granularity": 2}
    assert main(["validate", str(write(tmp_path, d))]) == 0
    d["agents"][1]["learner"] = "ideal"
    d["agents"][1]["alice"] = {"granularity": {"model": 2, "imitator": 1}}
    assert main(["validate", str(write(tmp_path, d))]) == 0
    d["agents"][0]["initial"] = "[0,0,10]^4"
    assert main(["validate", str(write(tmp_path, d))]) == 2
    assert "agents[0].initial" in capsys.readouterr().err


def test_set_overrides_the_learner_and_the_rule(tmp_path):
    d = copy.deepcopy(SCENARIO)
    f = write(tmp_path, d)
    out = tmp_path / "out"
    args = ["--set", "transmission.choice=conformist", "--set", "transmission.conformity=700"]
    assert main(["run", str(f), "--out", str(out), "--quiet", *args]) == 0
    rows = read(out / "exposures.csv")
    # D = 700 on 6 : 4 (each excluding itself, 5 : 4 at worst): every learner copies the majority
    assert {r["tradition"] for r in rows} == {"[10,0,0]^4"}
    assert main(["run", str(f), "--out", str(tmp_path / "o2"), "--set", "learner=ideals"]) == 2


def test_schema_lists_the_new_keys():
    from culture_sim.scenario.schema import json_schema

    text = str(json_schema())
    for key in ("learner", "initial", "payoffs", "default_payoff", "naive", "payoff"):
        assert key in text


def test_learner_is_sweepable_beside_alice(tmp_path):
    d = {
        "name": "side-by-side",
        "exposures": 2,
        "agents": [
            {"id": "d", "lengths": [20, 20, 20], "behaviour": "([10,0,0]^3 [0,10,0]^3)^2"},
            {"id": "i", "lengths": [20, 20, 20]},
        ],
        "sweep": {"learner": ["alice", "ideal"]},
        "output": {"figures": False},
    }
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, d)), "--out", str(out), "--quiet"]) == 0
    rows = [r for r in read(out / "exposures.csv") if r["agent"] == "i"]
    alice = [r for r in rows if r["learner"] == "alice"]
    ideal_rows = [r for r in rows if r["learner"] == "ideal"]
    assert all(r["error"] != "" for r in alice) and all(r["error"] == "" for r in ideal_rows)
    assert all(float(r["action_identity_to_origin"]) == 1.0 for r in ideal_rows)


def test_the_worked_study_runs_reduced(tmp_path):
    from pathlib import Path

    f = Path(__file__).resolve().parents[1] / "scenarios" / "studies" / "traits_conformity.yaml"
    out = tmp_path / "out"
    args = ["--set", "replicates=2", "--set", "exposures=1", "--quiet"]
    assert main(["run", str(f), "--out", str(out), *args]) == 0
    rows = read(out / "exposures.csv")
    assert len(rows) == 3 * 2 * 50
    assert {r["tradition"] for r in rows} == {"paper.a", "paper.c"}


def test_naive_ignore_also_leaves_out_arms_that_never_moved():
    # n0..n4 copy one another and stand outstretched exposure after exposure: not performing
    picks = []
    for seed in range(20):
        specs = [ideal("x", choice="conformist", conformity=3.0, naive="ignore")]
        specs += [AgentSpec("d", L3, behaviour=A)] + [ideal(f"n{k}") for k in range(5)]
        edges = [(s.id, "x") for s in specs[1:]]
        edges += [(f"n{k}", f"n{(k + 1) % 5}") for k in range(5)]
        r = CultureModel(specs, nx.DiGraph(edges), exposures=4, rng=seed).run()
        picks += [x["model"] == "d" for x in r.exposures if x["agent"] == "x"]
    assert len(picks) == 80 and all(picks)


# --- ALICE learners that start knowing a behaviour ------------------------------------------
def knows(name, initial, label, **alice):
    return AgentSpec(name, L3, alice=AliceSettings.of(alice), initial=initial, initial_label=label)


@pytest.mark.parametrize("looseness", [0.0, 0.1])
@pytest.mark.parametrize("engine", ["reference", "fast"])
def test_a_learner_knowing_the_behaviour_reproduces_its_demonstrator_at_once(engine, looseness):
    # its library already holds, for every percept of the demonstration, the demonstrator's
    # own action (error 0), and library actions are scored first: it cannot do otherwise
    from culture_sim.rabit.behaviour import resolve_behaviour

    c = resolve_behaviour("paper.c")
    alice = dict(metric={"action": 1, "state": 1}, looseness=looseness)
    specs = [
        AgentSpec("d", L3, behaviour=c),
        knows("k", c, "paper.c", **alice),
        AgentSpec("n", L3, alice=AliceSettings.of(alice)),
    ]
    g = nx.DiGraph([("d", "k"), ("d", "n")])
    r = CultureModel(specs, g, exposures=2, rng=3, engine=engine).run()
    row = {(x["agent"], x["exposure"]): x for x in r.exposures}
    k0 = row["k", 0]
    assert k0["error"] == 0.0 and k0["action_identity_to_origin"] == 1.0
    assert k0["tradition"] == "d" and k0["acquired"] is True
    # exact keys: one per distinct (action, state after) of the behaviour, one action each
    states = np.cumsum(c, axis=0) % 360
    distinct = len({(tuple(a), tuple(s)) for a, s in zip(c, states, strict=True)})
    if looseness == 0.0:
        assert k0["library_keys"] == k0["library_actions"] == distinct
    assert row["k", 1]["library_keys"] == k0["library_keys"]  # nothing new to learn
    assert row["n", 0]["error"] > 0  # a naive learner has to search


@pytest.mark.parametrize("engine", ["reference", "fast"])
def test_a_knowing_learner_is_a_seeded_tradition_before_its_first_exposure(engine):
    # as for ideal learners: the conformist rule reads its label before anyone performed
    for seed in range(10):
        specs = [ideal("x", choice="conformist", conformity=3.0, naive="ignore")]
        specs += [knows("a", A, "A")] + [ideal(f"n{k}") for k in range(5)]
        g = nx.DiGraph([(s.id, "x") for s in specs[1:]] + [("x", s.id) for s in specs[1:]])
        r = CultureModel(specs, g, exposures=1, ticks_per_exposure=4, rng=seed, engine=engine)
        row = next(x for x in r.run().exposures if x["agent"] == "x")
        assert row["model"] == "a" and row["tradition"] == "A"
