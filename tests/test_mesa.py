"""CultureModel and ScenarioModel as Mesa models: the loop, the DataCollector, batch_run.

Run under both Mesa lines (CI: Python 3.11 resolves Mesa 3.3, Python 3.12 Mesa 3.5).
"""

import json
import multiprocessing
import warnings

import mesa
import numpy as np
import pandas as pd
import pytest
import yaml

from culture_sim import CultureModel, ScenarioModel
from culture_sim.alice import AliceSettings
from culture_sim.cli import main
from culture_sim.model import AgentSpec, ArmAgent
from culture_sim.rabit.behaviour import resolve_behaviour
from culture_sim.scenario import ScenarioError, execute_run, expand_runs, load_scenario

MESA_35 = tuple(int(x) for x in mesa.__version__.split(".")[:2]) >= (3, 5)
T = 72  # the paper's patterns: 72 actions per exposure


def arms(n_imitators=2, lengths=(20, 20, 20)):
    alice = AliceSettings.of({"metric": {"action": 1, "state": 1}, "looseness": 0.1})
    out = [AgentSpec("model0", (20, 20, 20), resolve_behaviour("paper.c"))]
    return out + [AgentSpec(f"imitator{k}", lengths, alice=alice) for k in range(n_imitators)]


def rows(result):
    return pd.DataFrame(result.exposures)


# --- 1. the Mesa loop -----------------------------------------------------------------------
@pytest.mark.parametrize(
    "protocol, expected_ticks",
    # concurrent chain of depth 2: 2 ticks of lag + 4 exposures of 72 ticks;
    # generational: per generation 1 tick of replay lag + (4 + 1 demonstration) x 72
    [("concurrent", 2 + 4 * T), ("generational", 2 * (1 + 5 * T))],
)
def test_while_running_ends_after_the_last_tick_with_the_rows_of_run(protocol, expected_ticks):
    reference = CultureModel(arms(), exposures=4, protocol=protocol, rng=3).run()
    model = CultureModel(arms(), exposures=4, protocol=protocol, rng=3)
    assert model.running
    steps = 0
    while model.running:
        model.step()
        steps += 1
        assert steps <= expected_ticks  # never loops forever
    assert steps == expected_ticks == model.tick
    assert model.steps == expected_ticks
    assert model.result().exposures == reference.exposures


def test_run_model_returns_and_stepping_past_the_end_does_nothing():
    model = CultureModel(arms(1), exposures=2, rng=1)
    model.run_model()
    assert not model.running and model.tick == 1 + 2 * T
    before = model.result().exposures
    frame = model.datacollector.get_model_vars_dataframe()
    model.step()
    model.step()
    assert model.tick == 1 + 2 * T and not model.running
    assert model.result().exposures == before
    assert model.datacollector.get_model_vars_dataframe().equals(frame)


def test_run_sets_running_false():
    model = CultureModel(arms(1), exposures=2, rng=1)
    model.run()
    assert not model.running


def test_a_run_that_drops_its_engine_gives_the_same_records():
    # a batch run only writes the records: the engine (libraries, poses) may go before they
    # are made, which must not change them
    kept = CultureModel(arms(2), exposures=2, rng=3).run()
    model = CultureModel(arms(2), exposures=2, rng=3)
    dropped = model.run(keep_engine=False)
    assert model.engine is None
    assert dropped.exposures == kept.exposures and dropped.summary == kept.summary
    assert dropped.tables == kept.tables


def test_exposure_rows_do_not_depend_on_the_collector_or_on_stepping():
    a = CultureModel(arms(), exposures=3, rng=5, collect=False).run().exposures
    m = CultureModel(arms(), exposures=3, rng=5, step_by="exposure")
    m.run_model()
    assert m.steps == 3  # one step per exposure of the whole population
    assert m.result().exposures == a


# --- 2. the DataCollector ---------------------------------------------------------------------
MODEL_COLUMNS = {"mean_error", "traditions", "consensus", "majority_share"}
AGENT_COLUMNS = {
    "error",
    "library_keys",
    "distinct_actions",
    "model",
    "tradition",
    "acquired",
    "distance",
    "phase_identity_to_origin",
}


@pytest.fixture(scope="module")
def stepped():
    model = CultureModel(arms(), exposures=4, rng=11)
    while model.running:
        model.step()
    return model


@pytest.mark.xdist_group("mesa")
def test_model_frame_has_one_row_per_exposure(stepped):
    df = stepped.datacollector.get_model_vars_dataframe()
    assert MODEL_COLUMNS <= set(df.columns)
    assert len(df) == 4
    assert df["exposure"].tolist() == [0, 1, 2, 3]
    # the deepest arm (distance 2) closes exposure e at tick 2 + (e + 1) T
    assert df["tick"].tolist() == [2 + (e + 1) * T for e in range(4)]
    ex = rows(stepped.result())
    imitators = ex[ex.role == "imitator"]
    expected = imitators.groupby("exposure")["error"].mean().to_numpy()
    np.testing.assert_allclose(df["mean_error"].to_numpy(dtype=float), expected, rtol=1e-12)
    assert df["consensus"].between(0, 1).all() and df["majority_share"].between(0, 1).all()
    assert (df["traditions"] >= 1).all()


@pytest.mark.xdist_group("mesa")
def test_agent_frame_is_indexed_by_step_and_agent_and_matches_the_rows(stepped):
    df = stepped.datacollector.get_agent_vars_dataframe()
    assert list(df.index.names) == ["Step", "AgentID"]
    assert AGENT_COLUMNS <= set(df.columns)
    assert len(df) == 4 * 3  # exposure x agent
    assert sorted(set(df.index.get_level_values("Step"))) == [2 + (e + 1) * T for e in range(4)]
    ex = rows(stepped.result()).set_index(["agent", "exposure"])
    for (_, _), r in df.iterrows():
        row = ex.loc[(r["agent"], r["exposure"])]
        assert r["distinct_actions"] == row["distinct_actions"]
        assert (None if pd.isna(r["model"]) else r["model"]) == (
            None if pd.isna(row["model"]) else row["model"]
        )
        assert r["tradition"] == row["tradition"]  # the exposures table's label
        assert r["distance"] == row["distance"]
        assert r["acquired"] is row["acquired"]  # True / False, None for a demonstrator
        got, want = r["phase_identity_to_origin"], row["phase_identity_to_origin"]
        assert (pd.isna(got) and pd.isna(want)) or got == want
        if row["role"] == "imitator":
            assert r["error"] == pytest.approx(row["error"], rel=1e-12)
            assert r["library_keys"] == row["library_keys"]
        else:
            assert pd.isna(r["error"]) and r["tradition"] == "model0"


@pytest.mark.xdist_group("mesa")
def test_majority_share_is_the_share_of_the_most_common_tradition(stepped):
    agents = stepped.datacollector.get_agent_vars_dataframe()
    models = stepped.datacollector.get_model_vars_dataframe()
    imi = agents[agents["agent"] != "model0"]
    for k, (_, g) in enumerate(imi.groupby(level="Step")):
        share = g["tradition"].value_counts().max() / len(g)
        assert models["majority_share"].iloc[k] == pytest.approx(share)
    # the last exposure's traditions and consensus are the run's (runs.csv)
    summary = stepped.result().summary
    assert models["traditions"].iloc[-1] == summary["traditions"]
    assert models["consensus"].iloc[-1] == pytest.approx(summary["consensus"])


def test_no_collector_rows_when_collect_is_off():
    model = CultureModel(arms(1), exposures=2, rng=1, collect=False)
    model.run()
    assert model.datacollector.model_vars == {}
    assert len(model.datacollector.tables["exposures"]["agent"]) == 2 * 2


def test_a_model_no_longer_used_is_freed_with_its_agents():
    # Mesa's Agent counts unique ids in a class-level dict keyed by the model: every model
    # (a population's arrays, graph and rows) stayed alive for the life of the process, and a
    # sweep of many runs in one worker kept all of them
    import gc
    import weakref

    model = CultureModel(arms(2), exposures=1, rng=1)
    model.run()
    ids = [a.unique_id for a in model.arms]
    assert ids == [1, 2, 3]  # Mesa's ids, counted per model from 1
    gone = weakref.ref(model)
    del model
    gc.collect()  # (the agents and the model refer to each other)
    assert gone() is None
    again = CultureModel(arms(2), exposures=1, rng=1)
    assert [a.unique_id for a in again.arms] == ids


# --- 4. ArmAgent --------------------------------------------------------------------------------
def test_arm_agent_state_is_readable():
    model = CultureModel(arms(1, lengths=(30, 30)), exposures=2, rng=4)
    imitator = model.agents.select(lambda a: a.role == "imitator")
    assert len(imitator) == 1 and isinstance(list(imitator)[0], ArmAgent)
    (a,) = list(imitator)
    assert a.lengths.tolist() == [30, 30]
    np.testing.assert_allclose(a.pose[-1], [60, 0])  # outstretched along +x
    assert a.error is None and a.exposure is None and a.library_size == (0, 0)
    model.step()
    model.step()  # its first window opens at tick 1 (one tick behind its model)
    assert a.attending == "model0"
    model.run()
    assert a.exposure == 1 and a.attended == "model0"
    assert a.error == pytest.approx(model.result().exposures[-1]["error"])
    keys, actions = a.library_size
    assert keys == a.library_keys > 0 and actions >= keys
    assert a.pose.shape == (2, 2)
    errors = model.agents.select(lambda x: x.role == "imitator").get("error")
    assert errors == [a.error]


# --- 3. ScenarioModel and batch_run ---------------------------------------------------------------
def test_scenario_model_runs_a_scenario_run_exactly():
    scenario = load_scenario("scenarios/chain.yaml", ["exposures=2"])
    first = expand_runs(scenario)[1]
    model = ScenarioModel("scenarios/chain.yaml", replicate=1, exposures=2)
    model.run_model()
    got = [{k: r[k] for k in ("agent", "exposure", "error")} for r in model.result().exposures]
    want = [{k: r[k] for k in ("agent", "exposure", "error")} for r in execute_run(first).exposures]
    assert got == want


def test_scenario_model_parameters():
    m = ScenarioModel("scenarios/chain.yaml", looseness=0.3, proposals=2, exposures=2)
    assert {s.alice.looseness for s in m.specs if not s.is_demonstrator} == {0.3}
    assert {s.alice.proposals for s in m.specs if not s.is_demonstrator} == {2}
    assert m.exposures == 2
    d = ScenarioModel(
        {
            "name": "pair",
            "agents": [
                {"id": "m", "lengths": [20, 20, 20], "behaviour": "paper.a"},
                {"id": "i", "lengths": [20, 20, 20]},
            ],
        },
        **{"alice.proposals": 3},
    )
    assert d.n_agents == 2 and d.specs[1].alice.proposals == 3
    with pytest.raises(ScenarioError, match="loosenes"):
        ScenarioModel("scenarios/chain.yaml", loosenes=0.1)
    with pytest.raises(ScenarioError, match="alice.looseness"):
        ScenarioModel("scenarios/chain.yaml", looseness=3)


def test_scenario_model_refuses_a_scenario_that_is_neither_a_path_nor_a_mapping():
    # Mesa 3.5's SolaraViz Reset passes its own Scenario object as `scenario`: say so
    others = [3, ["scenarios/chain.yaml"]]
    try:
        from mesa.experimental.scenarios import Scenario  # Mesa 3.5
    except ImportError:
        pass
    else:
        others.append(Scenario())
    for other in others:
        with pytest.raises(ScenarioError, match="a scenario file's path or a mapping") as e:
            ScenarioModel(scenario=other)
        assert "ViewModel" in str(e.value)


def _batch(parameters=None, **kwargs):
    parameters = parameters or {"scenario": "scenarios/chain.yaml", "looseness": [0.0, 0.5]}
    method = multiprocessing.get_start_method(allow_none=True)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # Mesa 3.5: iterations
            return pd.DataFrame(
                mesa.batch_run(
                    ScenarioModel,
                    parameters=parameters,
                    number_processes=1,
                    display_progress=False,
                    **kwargs,
                )
            )
    finally:  # Mesa 3.5's batch_run forces the "spawn" start method for the whole process
        multiprocessing.set_start_method(method, force=True)


@pytest.mark.parametrize("how", ["iterations", "rng"])
def test_batch_run_returns_outcomes_and_stops_at_each_models_end(how):
    if how == "rng" and not MESA_35:
        pytest.skip("rng= of batch_run is Mesa 3.5's replacement for iterations=")
    kwargs = {"iterations": 2} if how == "iterations" else {"rng": [1, 2]}
    df = _batch(max_steps=1000, **kwargs)
    # chain.yaml: 2 generations x (20 exposures + 1 demonstration) = 42 rounds (3,026 ticks)
    assert set(df["RunId"]) == {0, 1, 2, 3}
    assert (df["Step"] == 41).all()  # the last round, far before max_steps
    assert MODEL_COLUMNS | AGENT_COLUMNS <= set(df.columns)
    assert df["mean_error"].notna().all()
    last = ScenarioModel(
        "scenarios/chain.yaml", looseness=0.5, **({"rng": 1} if how == "rng" else {})
    )
    last.run_model()
    one = df[(df["looseness"] == 0.5) & (df["iteration"] == 0)]
    assert one["mean_error"].iloc[0] == pytest.approx(last.mean_error)
    assert sorted(one["agent"]) == ["imitator0", "imitator1", "model0"]


# --- 5. ScenarioModel runs the command line's runs ------------------------------------------------
def test_a_sweep_point_given_as_keywords_gets_the_command_lines_seed():
    # sweep.yaml: alice.looseness [0.0, 0.1] x 10 replicates; exposures is not swept, so
    # exposures=1 is a setting (as --set exposures=1) and leaves every seed as it is
    runs = expand_runs(load_scenario("scenarios/sweep.yaml"))
    for spec in runs[::3]:
        m = ScenarioModel("scenarios/sweep.yaml", spec.replicate, exposures=1, **spec.point)
        assert m.run_seed == spec.seed
        assert m.point == spec.point and m.point_id == spec.point_id
        short = ScenarioModel(
            "scenarios/sweep.yaml", spec.replicate, looseness=spec.point["alice.looseness"]
        )
        assert short.run_seed == spec.seed and short.point_id == spec.point_id


def test_a_value_off_the_grid_gets_the_seed_it_would_have_on_it():
    # the seed of a point depends only on its values: the run a value off the grid makes is
    # the run the command line makes once that value is added to the sweep
    wider = load_scenario("scenarios/sweep.yaml", ["sweep.alice.looseness=[0.0, 0.05, 0.1]"])
    want = {(s.point["alice.looseness"], s.replicate): s.seed for s in expand_runs(wider)}
    m = ScenarioModel("scenarios/sweep.yaml", 3, looseness=0.05, exposures=1)
    assert m.run_seed == want[(0.05, 3)]
    assert m.point == {"alice.looseness": 0.05} and m.point_id is None
    assert {s.alice.looseness for s in m.specs[1:]} == {0.05}
    on_grid = {s.seed for s in expand_runs(load_scenario("scenarios/sweep.yaml"))}
    assert m.run_seed not in on_grid
    with pytest.raises(ScenarioError, match="point"):
        ScenarioModel("scenarios/sweep.yaml", point=2)


def _write(tmp_path, data, name="s.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_design_point_given_as_keywords_gets_its_seed_and_index(tmp_path):
    path = _write(
        tmp_path,
        {
            "name": "designed",
            "seed": 9,
            "replicates": 2,
            "exposures": 1,
            "agents": [
                {"id": "m", "lengths": [20, 20, 20], "behaviour": "paper.c"},
                {"id": "i", "lengths": [20, 20, 20]},
            ],
            "sweep": {"alice.synchronize": [True, False]},
            "design": {
                "kind": "lhs",
                "samples": 3,
                "parameters": {
                    "alice.looseness": {"low": 0.0, "high": 0.3},
                    "alice.proposals": {"low": 1, "high": 3},
                },
            },
        },
    )
    runs = expand_runs(load_scenario(path))
    assert len(runs) == 2 * 3 * 2
    for spec in runs:
        short = {k.split(".")[-1]: v for k, v in spec.point.items()}
        m = ScenarioModel(path, spec.replicate, **short)
        assert m.run_seed == spec.seed and m.point_id == spec.point_id
        assert m.point == spec.point
        assert m.specs[1].alice.proposals == spec.point["alice.proposals"]


TURNOVER = {"every": 2, "count": 1}
SMALL = {
    "name": "mesa-small",
    "seed": 5,
    "replicates": 2,
    "exposures": 4,
    "ticks_per_exposure": 24,
    "max_period": 12,
    "population": {
        "size": 8,
        "embodiments": [{"lengths": [20, 20, 20], "share": 1}],
        "demonstrators": [{"node": 0, "behaviour": "paper.c"}],
    },
    "graph": {"kind": "generator", "name": "watts_strogatz_graph", "params": {"k": 4, "p": 0.1}},
    "alice": {"metric": {"action": 1}, "looseness": 0.1, "synchronize": False},
    "transmission": {"choice": "conformist", "conformity": 1.0},
    "sweep": {"transmission.conformity": [1.0, 3.0], "turnover": [None, TURNOVER]},
    "output": {"ticks": False, "figures": False},
}


def test_batch_run_with_short_keywords_and_a_mapping_gives_the_command_lines_rows(tmp_path):
    path = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    text = {"agent": str, "model": str, "tradition": str, "acquired": str}
    exposures = pd.read_csv(out / "exposures.csv", dtype=text)
    runs = pd.read_csv(out / "runs.csv").set_index("run_id")
    run_of = {
        (s.point["transmission.conformity"], json.dumps(s.point["turnover"]), s.replicate): s
        for s in expand_runs(load_scenario(path))
    }
    batch = _batch(
        {
            "scenario": str(path),
            "conformity": [1.0, 3.0],
            "turnover": [None, TURNOVER],  # a mapping: a list of one (or more) mappings
            "replicate": range(2),
        },
        data_collection_period=1,
    )
    assert batch["RunId"].nunique() == len(run_of) == 8
    for _, got in batch.groupby("RunId"):
        first = got.iloc[0]
        spec = run_of[(first["conformity"], json.dumps(first["turnover"]), first["replicate"])]
        want = exposures[exposures["run_id"] == spec.run_id].set_index(["agent", "exposure"])
        got = got.set_index(["agent", "exposure"])
        assert sorted(got.index) == sorted(want.index)  # one row per agent and exposure
        want = want.loc[got.index]
        np.testing.assert_array_equal(got["error"].astype(float), want["error"])
        for column in ("model", "tradition"):
            assert got[column].fillna("").tolist() == want[column].fillna("").tolist()
        assert (
            got["acquired"].map(lambda a: "" if a is None else str(a)).tolist()
            == want["acquired"].fillna("").tolist()
        )
        assert got["distance"].tolist() == want["distance"].tolist()
        np.testing.assert_array_equal(
            got["phase_identity_to_origin"].astype(float), want["phase_identity_to_origin"]
        )
        assert got["library_keys"].fillna(-1).tolist() == want["library_keys"].fillna(-1).tolist()
        last = got[got["Step"] == got["Step"].max()].iloc[0]  # the model reporters' last row
        assert last["traditions"] == runs.loc[spec.run_id, "traditions"]
        assert last["consensus"] == pytest.approx(runs.loc[spec.run_id, "consensus"], rel=1e-12)


def test_a_mapping_given_directly_to_batch_run_says_how_to_pass_it(tmp_path):
    # batch_run iterates a mapping over its keys: the model is given turnover="every"
    path = _write(tmp_path, {k: v for k, v in SMALL.items() if k != "sweep"})
    with pytest.raises(ScenarioError, match="list of one mapping") as e:
        _batch({"scenario": str(path), "turnover": TURNOVER})
    assert "turnover" in str(e.value) and "every" in str(e.value)
    one = _batch({"scenario": str(path), "turnover": [TURNOVER]})  # as documented
    assert one["turnover"].tolist()[0] == TURNOVER


def test_short_keywords_of_every_block_set_their_paths():
    data = {k: v for k, v in SMALL.items() if k != "sweep"}
    m = ScenarioModel(
        data,
        conformity=3.0,
        noise=0.01,
        choice="uniform",
        looseness=0.2,
        proposals=2,
        turnover=TURNOVER,
        size=6,
        stable_for=3,
        **{"graph.params.p": 0.2},
    )
    sc = m.resolved_scenario
    assert (sc.transmission.conformity, sc.transmission.noise) == (3.0, 0.01)
    assert sc.transmission.choice == "uniform"
    assert (sc.alice.looseness, sc.alice.proposals) == (0.2, 2)
    assert sc.turnover.every == 2 and sc.population.size == m.n_agents == 6
    assert sc.measures.stable_for == 3 and sc.graph.params["p"] == 0.2
    assert m.point == {}  # nothing swept: the scenario's one point
    every = ScenarioModel({**data, "turnover": TURNOVER}, every=1).resolved_scenario.turnover
    assert (every.every, every.count) == (1, 1)  # a key of a block the scenario has


def test_an_ambiguous_or_unknown_short_keyword_says_which_keys_are_accepted():
    data = {k: v for k, v in SMALL.items() if k != "sweep"}
    with pytest.raises(ScenarioError) as e:
        ScenarioModel(data, format="csv")  # graph.format (a GraphML file's) or output.format
    text = str(e.value)
    assert "ScenarioModel(format=...)" in text and "graph.format" in text
    assert "output.format" in text
    with pytest.raises(ScenarioError) as e:
        ScenarioModel(data, conformty=3.0)
    text = str(e.value)
    assert "ScenarioModel(conformty=...)" in text
    for accepted in ("conformity", "noise", "choice", "looseness", "every", "exposures"):
        assert accepted in text
    with pytest.raises(ScenarioError, match="alice.looseness"):
        ScenarioModel(data, looseness=3)  # checked as if written in the file


def test_a_setting_inside_a_swept_mapping_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match="turnover") as e:
        ScenarioModel(_write(tmp_path, SMALL), every=1)
    assert "swept" in str(e.value)


def test_the_choices_say_that_success_is_the_smallest_imitation_error():
    data = {k: v for k, v in SMALL.items() if k != "sweep"}
    with pytest.raises(ScenarioError, match="transmission.choice") as e:
        ScenarioModel(data, choice="payof")
    text = str(e.value)
    assert "smallest imitation error" in text and "payoff" in text
    for choice in ("weight", "uniform", "conformist", "prestige", "success"):
        assert choice in text
