"""The paper's claims (docs/alice.md §9) on reduced versions of scenarios/paper/.

Each test runs one paper scenario through the scenario layer and the batch runner with fewer
replicates (and, where the claim allows, fewer exposures) and asserts the *direction* the paper
reports, on means over several seeds, never on one run. The thresholds come from the paper's
statements (below / above 1, perfect = identical actions), not from our own output. The full
reproduction (``culture-sim reproduce``) is the slow test at the end.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from culture_sim import run_scenario
from culture_sim.figures import paper as pf
from culture_sim.paper import reproduce

# the repository's scenarios, wherever pytest runs from and however the package is installed
SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios" / "paper"


def _run(tmp_path, key: str, replicates: int, *sets: str) -> dict:
    exp = next(e for e in reproduce.EXPERIMENTS if e.key == key)
    exp = reproduce.Experiment(exp.key, exp.file, exp.title, (f"replicates={replicates}", *sets))
    out = tmp_path / key
    summary = run_scenario(
        reproduce.load_paper_scenario(exp, quick=True, directory=SCENARIOS),
        out,
        workers=1,
        plots=False,
        progress=False,
    )
    assert summary.failed == 0, summary.failures
    return pf.read_tables(out)


def _curves(tables, a, b):
    ex = tables["exposures"]
    return pf.condition_matrix(ex, a), pf.condition_matrix(ex, b)


def test_every_experiment_has_a_scenario_that_loads():
    for exp in reproduce.EXPERIMENTS:
        s = reproduce.load_paper_scenario(exp, directory=SCENARIOS)
        assert s.name.startswith("paper-")
        q = reproduce.load_paper_scenario(exp, quick=True, directory=SCENARIOS)
        assert q.replicates <= s.replicates and q.exposures <= s.exposures


def test_fig4_patterns_are_72_actions_that_return_home(tmp_path):
    t = _run(tmp_path, "fig4", 1)
    ticks = t["ticks"]
    for agent in "abcd":
        rows = ticks[ticks.agent == agent].sort_values("tick")
        assert len(rows) == 72
        assert np.all(pf.parse_vector(rows.iloc[-1]["state"]) == 0)
        # the trace closes: the tip is back outstretched at (60, 0)
        assert rows.iloc[-1]["tip_x"] == pytest.approx(60) and abs(rows.iloc[-1]["tip_y"]) < 1e-9


def test_7_1_loose_matching_learns_faster_than_exact(tmp_path):
    loose, exact = _curves(_run(tmp_path, "s7_1", 6, "exposures=6"), "loose", "exact")
    ratio = loose.mean(axis=0) / exact.mean(axis=0)
    assert np.all(ratio < 1)
    # fewer, more generic keys: the paper's explanation
    ex = pf.read_tables(tmp_path / "s7_1")["exposures"]
    last = ex[ex.exposure == ex.exposure.max()]
    assert (
        last[last.agent == "loose"].library_keys.mean()
        < last[last.agent == "exact"].library_keys.mean()
    )


def test_7_2_synchronised_imitator_learns_faster(tmp_path):
    sync, nosync = _curves(_run(tmp_path, "s7_2", 6, "exposures=6"), "sync", "nosync")
    # from the second exposure on (the reset acts at the start of exposures 2, 3, ...)
    assert sync[:, 1:].mean() < nosync[:, 1:].mean()
    assert sync[:, -1].mean() < nosync[:, -1].mean()
    # the synchronised imitator improves steadily: its last exposure beats its first
    assert sync[:, -1].mean() < 0.5 * sync[:, 0].mean()


def test_7_3_proprioceptive_keys_slow_early_learning(tmp_path):
    prop, none = _curves(_run(tmp_path, "s7_3", 6, "exposures=5"), "proprio", "noproprio")
    ratio = prop.mean(axis=0) / none.mean(axis=0)
    assert np.all(ratio > 1)
    ex = pf.read_tables(tmp_path / "s7_3")["exposures"]
    last = ex[ex.exposure == ex.exposure.max()]
    assert (
        last[last.agent == "proprio"].library_keys.mean()
        > last[last.agent == "noproprio"].library_keys.mean()
    )


def test_7_4_growing_imitator_becomes_perfect(tmp_path):
    ex = _run(tmp_path, "s7_4_growth", 3)["exposures"]
    ident = pf.condition_matrix(ex, "imitator0", "action_identity_to_model")
    err = pf.condition_matrix(ex, "imitator0", "error")
    im = ex[(ex.agent == "imitator0") & (ex.exposure == ex.exposure.max())]
    assert set(im.lengths) == {"20|20|20"}
    assert ident[:, -1].mean() == 1.0
    assert err[:, -1].max() == pytest.approx(0.0, abs=1e-9)


def test_7_4_shrinking_imitator_performs_the_model_again_at_full_size(tmp_path):
    ex = _run(tmp_path, "s7_4_shrink", 3)["exposures"]
    ident = pf.condition_matrix(ex, "imitator0", "action_identity_to_model")
    err = pf.condition_matrix(ex, "imitator0", "error")
    sizes = [
        pf.parse_vector(v)[0]
        for v in ex[(ex.agent == "imitator0") & (ex.run_id == 0)].sort_values("exposure").lengths
    ]
    assert min(sizes) == 10 and sizes[-1] == 20
    assert ident[:, -1].mean() == 1.0
    # the unnormalised action metric: a smaller arm has a larger error for the same actions
    assert err[:, int(np.argmin(sizes))].mean() > err[:, -1].mean()


def _last(tables, agent):
    ex = tables["exposures"]
    rows = ex[ex.agent == agent]
    return rows[rows.exposure == rows.exposure.max()]


def test_8_1_chain_3_6_3_transmits_pattern_a_faithfully(tmp_path):
    # A 6-DOF arm needs its 30 exposures to find both actions (at 15, about half the seeds
    # have). At 30, about 9 runs in 10 are perfect and the others get one action of the two
    # right (identity 0.5), so the mean over 6 seeds is near 0.95; 0.75 leaves room for chance.
    last = _last(_run(tmp_path, "s8_1_fig11", 6), "imitator1")
    assert last.action_identity_to_origin.mean() >= 0.75
    assert (last.action_identity_to_origin == 1).mean() >= 0.5


def test_8_1_chain_3_2_3_varies_the_actions_of_pattern_b(tmp_path):
    last = _last(_run(tmp_path, "s8_1_fig10", 3, "exposures=15"), "imitator1")
    assert (last.action_identity_to_origin < 1).all()
    assert (last.distinct_actions == 2).all()


def test_8_1_chain_6_3_6_simplifies_and_the_last_arm_copies_its_model(tmp_path):
    t = _run(tmp_path, "s8_1_fig12", 6)
    last, mid = _last(t, "imitator1"), _last(t, "imitator0")
    assert (mid.distinct_actions == 1).all()
    # the 3-DOF arm cannot draw the 6-DOF pattern; the last arm draws its 3-DOF model's shape
    # (in most seeds: a tie between proposals sometimes leaves another action in place)
    assert mid.shape_disparity_to_model.mean() > 0.05
    assert (last.shape_disparity_to_model < 0.05).mean() >= 0.5


def test_8_2_rings_converge_to_shared_behaviours_that_differ_between_runs(tmp_path):
    converged, behaviours = 0, set()
    total = 0
    for key in ("s8_2_ring3", "s8_2_ring6", "s8_2_ring6_mixed"):
        t = _run(tmp_path, key, 4, "exposures=30")
        runs = t["runs"]
        ok = runs.converged_tick.notna() & (runs.traditions == 1)
        converged += int(ok.sum())
        total += len(runs)
        if key == "s8_2_ring3":
            ticks = t["ticks"]
            for run in runs.run_id[ok]:
                r = ticks[(ticks.run_id == run) & (ticks.agent == "imitator0")]
                r = r[r.exposure == r.exposure.max()]
                behaviours.add(tuple(sorted(set(r.action))))
    assert converged >= total / 2
    assert len(behaviours) >= 2


@pytest.mark.slow
def test_full_reproduction_writes_a_verdict_for_every_claim(tmp_path):
    code = reproduce.reproduce(
        out=tmp_path / "paper", docs=tmp_path / "docs", workers=2, scenarios=SCENARIOS
    )
    assert code == 0
    text = (tmp_path / "docs" / "reproduction.md").read_text()
    for exp in reproduce.EXPERIMENTS:
        assert (tmp_path / "paper" / exp.key / "exposures.csv").exists()
    assert text.count("**Verdict: ") == len(reproduce.EXPERIMENTS)
    figures = list((tmp_path / "docs" / "reproduction").glob("*.png"))
    assert len(figures) >= len(reproduce.EXPERIMENTS)
    assert all(f.stat().st_size < 200_000 for f in figures)


@pytest.mark.slow
def test_full_size_claims_hold_on_the_paper_scenarios(tmp_path):
    loose, exact = _curves(_run(tmp_path, "s7_1", 10), "loose", "exact")
    assert np.all(loose.mean(axis=0) < exact.mean(axis=0))
    sync, nosync = _curves(_run(tmp_path, "s7_2", 10), "sync", "nosync")
    assert np.all(sync[:, 1:].mean(axis=0) < nosync[:, 1:].mean(axis=0))
    prop, none = _curves(_run(tmp_path, "s7_3", 10), "proprio", "noproprio")
    assert np.all(prop[:, :5].mean(axis=0) > none[:, :5].mean(axis=0))
    last = _last(_run(tmp_path, "s8_1_fig11", 10), "imitator1")
    assert last.action_identity_to_origin.mean() >= 0.8


def test_report_carries_the_fig10_correspondence_section_from_its_own_runs(tmp_path):
    # the section used to be added to docs/reproduction.md by hand, and regenerating the report
    # dropped it; now reproduce runs the study and writes the section (table and figure)
    key = reproduce.STUDIES[0].key
    code = reproduce.reproduce(
        out=tmp_path / "paper",
        docs=tmp_path / "docs",
        quick=True,
        workers=1,
        only=[key],
        scenarios=SCENARIOS,
    )
    assert code == 0
    assert (tmp_path / "paper" / key / "exposures.csv").exists()
    text = (tmp_path / "docs" / "reproduction.md").read_text()
    head = "## Beyond the paper: Fig. 10 (3 -> 2 -> 3) under each correspondence mapping"
    assert head in text
    section = text[text.index(head) :]
    for mapping in ("clamp", "proportional", "mirror", "one_to_one", "one_to_many", "many_to_one"):
        assert f"| `{mapping}` |" in section
    assert 'Closest to "qualitatively very similar"' in section
    assert (tmp_path / "docs" / "reproduction" / "fig10_correspondence.png").stat().st_size > 0
    assert "(reproduction/fig10_correspondence.png)" in section


def test_sweeps_are_ordered_longest_first_and_reruns_follow_their_experiment():
    # reproduce hands the pool the costliest sweeps first (agent-ticks, tripled when the
    # per-tick table is written), so that the short ones fill the pool's cores at the end
    exps = reproduce.EXPERIMENTS + reproduce.STUDIES
    order = reproduce.sweep_order(exps, quick=False, directory=SCENARIOS)
    cost = {e.key: reproduce.sweep_cost(e, quick=False, directory=SCENARIOS) for e in exps}
    assert sorted(cost, key=cost.get, reverse=True)[:2] == ["s8_2_ring6", "s8_2_ring6_mixed"]
    keys = [e.key for e, _ in order]
    firsts = list(dict.fromkeys(keys))
    assert [cost[k] for k in firsts] == sorted(cost.values(), reverse=True)
    assert firsts[-1] == "fig4"  # a single short run
    # the experiments that write ticks.csv read it back in their analysis (the §7.4 grids of
    # 21 and 44 panels): not left to the end behind the short §7.1-7.3 sweeps
    assert firsts.index("s7_4_growth") < min(firsts.index(k) for k in reproduce.SEED_CHECKED)
    for key in reproduce.SEED_CHECKED:
        names = [name for e, name in order if e.key == key]
        assert names == [key] + [f"{key}-seed{s}" for s in reproduce.CHECK_SEEDS]
    assert len(order) == len(exps) + len(reproduce.SEED_CHECKED) * len(reproduce.CHECK_SEEDS)


def test_reproduce_drives_sweeps_at_once_and_analyses_each_experiment_when_its_sweeps_end(
    tmp_path, monkeypatch
):
    # Two sweeps are in flight together (the pool is never idle between sweeps): the first
    # sweep only ends once a second one has started, which a one-after-the-other driver
    # would never see (it would time out). Each analysis is submitted after the last of its
    # experiment's sweeps (the reruns under other seeds included) and the report keeps the
    # paper's order whatever order the sweeps finish in.
    import concurrent.futures as cf
    import threading

    started, ended, events = [], set(), []
    second = threading.Event()
    lock = threading.Lock()

    def fake_sweep(exp, name, seed, out, **kw):
        with lock:
            started.append(name)
            first = len(started) == 1
            if len(started) == 2:
                second.set()
        if first:
            assert second.wait(30), "the second sweep never started while the first ran"
        with lock:
            ended.add(name)
            events.append(("sweep", name))
        return type("S", (), {"ok": 1, "total": 1, "failed": 0, "failures": []})()

    def fake_analysis(key, out, fig_dir):
        with lock:
            events.append(("analysis", key))
            names = [key] + (
                [f"{key}-seed{s}" for s in reproduce.CHECK_SEEDS]
                if key in reproduce.SEED_CHECKED
                else []
            )
            assert set(names) <= ended
        return reproduce.Claim(key, f"title {key}", "paper", "rule")

    calls = []

    def pool(n):
        calls.append("pool")
        return cf.ThreadPoolExecutor(n)

    monkeypatch.setattr(reproduce, "_run_sweep", fake_sweep)
    monkeypatch.setattr(reproduce, "analyse_experiment", fake_analysis)
    monkeypatch.setattr(reproduce, "process_pool", pool)
    only = ["fig4", "s7_1", "s8_2_ring3"]
    code = reproduce.reproduce(
        out=tmp_path / "paper", docs=tmp_path / "docs", workers=2, only=only, scenarios=SCENARIOS
    )
    assert code == 0
    assert started[0] == "s8_2_ring3" and started[-1] == "fig4"
    assert calls == ["pool"]
    assert sorted(k for kind, k in events if kind == "analysis") == sorted(only)
    text = (tmp_path / "docs" / "reproduction.md").read_text()
    assert text.index("title fig4") < text.index("title s7_1") < text.index("title s8_2_ring3")


def test_a_failing_sweep_stops_the_reproduction_and_starts_no_further_sweep(tmp_path, monkeypatch):
    # an error in one driver thread (here: a results folder that is not one) must end
    # reproduce with that error, not after every other sweep has run
    import concurrent.futures as cf

    started = []

    def fake_sweep(exp, name, seed, out, **kw):
        started.append(name)
        if len(started) == 1:
            raise SystemExit(f"culture-sim reproduce: {name} is not a results folder")
        return type("S", (), {"ok": 1, "total": 1, "failed": 0, "failures": []})()

    monkeypatch.setattr(reproduce, "_run_sweep", fake_sweep)
    monkeypatch.setattr(reproduce, "analyse_experiment", lambda *a: None)
    monkeypatch.setattr(reproduce, "analyse_study", lambda *a: None)
    monkeypatch.setattr(reproduce, "process_pool", lambda n: cf.ThreadPoolExecutor(n))
    with pytest.raises(SystemExit, match="not a results folder"):
        reproduce.reproduce(
            out=tmp_path / "paper", docs=tmp_path / "docs", workers=2, scenarios=SCENARIOS
        )
    assert len(started) <= 4  # not the 22 sweeps: the other thread stops after its own
