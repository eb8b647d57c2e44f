"""Acquisitions, the path a behaviour travelled, phase identity and the traditions table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from culture_sim import CultureModel
from culture_sim.alice import AliceSettings
from culture_sim.cli import main
from culture_sim.measures import acquisitions as acq
from culture_sim.model import AgentSpec
from culture_sim.rabit.behaviour import resolve_behaviour

ROOT = Path(__file__).resolve().parents[1]
EXACT = AliceSettings.of({"metric": {"action": 1}, "looseness": 0.0})


@pytest.fixture(scope="module")
def chain():
    """One demonstrator on paper.c and a path of 6 identical [20,20,20] imitators."""
    arms = [AgentSpec("demo", (20, 20, 20), resolve_behaviour("paper.c"))]
    arms += [AgentSpec(f"i{k}", (20, 20, 20), alice=EXACT) for k in range(1, 7)]
    return CultureModel(arms, exposures=10, rng=1).run()


@pytest.mark.xdist_group("acquisitions")
def test_on_a_chain_the_path_length_is_the_distance(chain):
    rows = {r["agent"]: r for r in chain.tables["acquisitions"]}
    assert sorted(rows) == [f"i{k}" for k in range(1, 7)]  # one row per imitator
    for k in range(1, 7):
        r = rows[f"i{k}"]
        assert r["first_exposure"] is not None  # every imitator of this chain acquires
        assert r["source"] == ("demo" if k == 1 else f"i{k - 1}")  # its only model
        assert r["source_distance"] == k - 1
        assert r["distance"] == k
        assert r["path_length"] == k
        assert r["tradition"] == "demo"


@pytest.mark.xdist_group("acquisitions")
def test_first_exposure_is_the_first_acquired_exposure_of_the_exposures_table(chain):
    first = {}
    for r in chain.exposures:
        if r["role"] == "imitator" and r["acquired"]:
            first[r["agent"]] = min(first.get(r["agent"], r["exposure"]), r["exposure"])
    got = {r["agent"]: r["first_exposure"] for r in chain.tables["acquisitions"]}
    assert got == first


def test_path_lengths_follow_the_sources_back_to_a_seed():
    # agents: 0 seed; 1 <- 0; 2 <- 1; 3 <- 2; 4 never acquired; 5 <- 4 (broken link);
    # 6 <- 7 and 7 <- 6 (a cycle, no seed upstream)
    source = np.array([-1, 0, 1, 2, -1, 4, 7, 6])
    valid = np.array([False, True, True, True, False, False, True, True])
    seed = np.array([True, False, False, False, False, False, False, False])
    got = acq.path_lengths(source, valid, seed)
    np.testing.assert_array_equal(got, [0, 1, 2, 3, np.nan, np.nan, np.nan, np.nan])


def test_a_source_that_did_not_perform_it_breaks_the_path():
    # agent 0 demonstrates tradition 0; imitator 1 performs it at exposures 2 and 3 only;
    # imitator 2 acquires it at exposure 1 watching 1 (which did not perform it then), and
    # imitator 3 acquires it at exposure 3 watching 1 (which did)
    codes = np.array([[0, 0, 0, 0], [5, 5, 0, 0], [5, 0, 0, 0], [5, 5, 5, 0]])
    acquired = codes == 0
    acquired[0] = False  # a demonstrator is not an acquirer
    source = np.array([-1, 0, 1, 1])
    watched = np.array([0, 2, 1, 3])
    tradition = np.array([-1, 0, 0, 0])
    seed_code = np.array([0, -1, -1, -1])
    valid = acq.valid_links(source, watched, tradition, codes, acquired, seed_code)
    assert valid.tolist() == [False, True, False, True]
    np.testing.assert_array_equal(
        acq.path_lengths(source, valid, seed_code >= 0), [0, 1, np.nan, 2]
    )


def test_phase_identity_is_one_where_the_unshifted_identity_is_zero():
    from culture_sim.measures import action_codes, action_identity

    origin = np.array([[10, 0, 0], [0, 10, 0], [0, 0, 10], [-10, 0, 0]] * 3)
    late = np.roll(origin, 1, axis=0)  # the same behaviour one tick later
    assert action_identity(late, origin) == 0.0  # every tick differs from the origin's
    codes = np.stack([action_codes(late), action_codes(origin)])
    got = acq.phase_identity(codes, action_codes(origin)[None], np.array([0, 0]))
    assert got.tolist() == [1.0, 1.0]


def test_phase_identity_is_the_best_share_over_shifts():
    # by hand: ref 1 2 3 4; row 2 3 9 1: at shift 1 (ref[t + 1]: 2 3 4 1) ticks 0, 1 and 3
    # match -> 0.75 (unshifted: none); row 4 4 4 4 matches one tick at any shift; no
    # origin -> nan
    ref = np.array([[1, 2, 3, 4]])
    codes = np.array([[2, 3, 9, 1], [4, 4, 4, 4], [1, 2, 3, 4]])
    got = acq.phase_identity(codes, ref, np.array([0, 0, -1]))
    assert got[:2].tolist() == [0.75, 0.25] and np.isnan(got[2])


def test_t50_acquired_counts_acquisitions_cumulatively():
    # four reachable imitators; who performs the tradition per exposure:
    #   exposure    0 1 2 3 4
    #   i0          0 1 0 0 1   acquires at 1, forgets, performs again at 4
    #   i1          0 0 1 0 1   acquires at 2
    #   i2          0 0 0 0 0
    #   i3          0 0 0 0 0
    # ever acquired: 0 1 2 2 2 of 4 -> one half at exposure 2; performing: 0 1 1 0 2 -> 4
    a = np.array([[0, 1, 0, 0, 1], [0, 0, 1, 0, 1], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0]], dtype=bool)
    reachable = np.ones(4, dtype=bool)
    assert acq.t50_acquired(a, reachable) == 2
    from culture_sim.measures.diffusion import spread

    assert spread(a, reachable, np.ones(4))["t50"] == 4
    # only reachable imitators count, and a share that never reaches one half gives None
    assert acq.t50_acquired(a, np.array([True, False, True, True])) is None


@pytest.mark.xdist_group("acquisitions")
def test_t50_acquired_is_never_after_t50(chain):
    s = chain.summary
    assert s["t50_acquired"] is not None and s["t50_acquired"] <= s["t50"]


def test_tradition_shares_by_hand():
    # codes of 3 imitators over 3 exposures; 0 and 1 are seeded, 2 is emergent, 3 unheld
    codes = np.array([[2, 0, 0], [2, 2, 0], [-1, 2, 2]])
    got = acq.tradition_rows(codes, ["a", "b", "e1", "e2"], n_seeded=2)
    assert got == {
        "tradition": ["a", "b", "e1"],
        "seeded": [True, True, False],
        "first_exposure": [1, None, 0],
        "peak_share": [2 / 3, 0.0, 2 / 3],
        "final_share": [2 / 3, 0.0, 1 / 3],
    }


def _run(out: Path, scenario: Path, *sets: str, workers: int = 1, resume=False) -> None:
    args = ["run", str(scenario), "--out", str(out), "--quiet", "--workers", str(workers)]
    args += ["--no-plots", *(["--resume"] if resume else [])]
    assert main([*args, *(a for s in sets for a in ("--set", s))]) == 0


def test_traditions_csv_flags_the_two_seeded_traditions(tmp_path):
    scenario = ROOT / "scenarios" / "studies" / "karate_two_traditions.yaml"
    _run(tmp_path / "out", scenario, "replicates=2", "exposures=6")
    t = pd.read_csv(tmp_path / "out" / "traditions.csv", dtype={"tradition": str})
    # the scenario's demonstrators are nodes 0 and 33, performing different behaviours
    seeded = t[t["seeded"]]
    assert sorted(set(seeded["tradition"])) == ["0", "33"]
    assert (seeded.groupby("run_id").size() == 2).all()  # both, in every run
    assert t.loc[~t["seeded"], "tradition"].str.fullmatch(r"e\d+").all()
    assert ((t["final_share"] <= t["peak_share"]) & (t["peak_share"] <= 1)).all()
    # the shares of the labels of a run's final exposure add up to one (every imitator
    # performs one label)
    np.testing.assert_allclose(t.groupby("run_id")["final_share"].sum(), 1.0)
    a = pd.read_csv(tmp_path / "out" / "acquisitions.csv", dtype={"agent": str, "tradition": str})
    assert (a.groupby("run_id").size() == 32).all()  # the 32 imitators, every run
    got = a.dropna(subset=["first_exposure"])
    assert set(got["tradition"]) <= {"0", "33"}
    assert (got["path_length"].dropna() >= got.loc[got["path_length"].notna(), "distance"]).all()
    assert a.loc[a["first_exposure"].isna(), ["source", "path_length"]].isna().all().all()


def test_each_agent_reads_its_last_phase_identity():
    # the model's reporters read the agents: an agent's value is its last exposures row's
    arms = [AgentSpec("demo", (20, 20, 20), resolve_behaviour("paper.c"))]
    arms += [AgentSpec(f"i{k}", (20, 20, 20), alice=EXACT) for k in range(1, 4)]
    model = CultureModel(arms, exposures=4, rng=3)
    model.run()
    last = {}
    for r in model.result().exposures:
        last[r["agent"]] = r["phase_identity_to_origin"]
    got = {a.name: a.phase_identity_to_origin for a in model.agents}
    assert got == last and got["demo"] is None and got["i1"] is not None


SMALL = """\
name: acquisitions-small
seed: 5
replicates: 4
exposures: 4
agents:
  - {id: demo, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: i1, lengths: [20, 20, 20]}
  - {id: i2, lengths: [20, 20, 20]}
  - {id: i3, lengths: [20, 20, 20]}
graph: {kind: chain}
alice: {metric: {action: 1}, looseness: 0.1}
"""
NEW_TABLES = ("acquisitions", "traditions", "fidelity_by_distance")


def test_new_tables_survive_workers_resume_and_parquet(tmp_path):
    import shutil

    from culture_sim.batch.frames import read_table

    p = tmp_path / "small.yaml"
    p.write_text(SMALL)
    one, two = tmp_path / "one", tmp_path / "two"
    _run(one, p)
    _run(two, p, workers=2)
    for t in NEW_TABLES:
        assert (one / f"{t}.csv").read_bytes() == (two / f"{t}.csv").read_bytes(), t
    # a table cut in the middle of a run's rows: --resume runs that run again
    cut = tmp_path / "cut"
    shutil.copytree(one, cut)
    text = (cut / "acquisitions.csv").read_bytes()
    (cut / "acquisitions.csv").write_bytes(text[: len(text) - 30])
    _run(cut, p, resume=True)
    for t in NEW_TABLES:
        assert (cut / f"{t}.csv").read_bytes() == (one / f"{t}.csv").read_bytes(), t
    pytest.importorskip("pyarrow")
    pq = tmp_path / "pq"
    _run(pq, p, "output.format=parquet")
    for t in NEW_TABLES:
        assert not (pq / f"{t}.csv").exists()
        pd.testing.assert_frame_equal(read_table(pq, t), read_table(one, t))
    assert pd.api.types.is_string_dtype(read_table(pq, "acquisitions")["source"])
