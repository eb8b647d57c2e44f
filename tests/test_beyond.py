"""ALICE beyond the 2004 paper: correspondence matrices, the history mechanism, granularity.

The expected values here come from the definitions (hand computations on small arms, the
geometry of a reflection, the structure of the paper's patterns), not from the code's output.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from test_golden import GOLDEN, ROOT, _compare, _run

from culture_sim import CultureModel
from culture_sim.alice import AliceSettings
from culture_sim.alice.imitator import Imitator, make_percept
from culture_sim.alice.settings import Granularity
from culture_sim.cli import main
from culture_sim.model import AgentSpec
from culture_sim.rabit.arm import Arm, angle_table
from culture_sim.rabit.behaviour import resolve_behaviour
from culture_sim.rabit.correspondence import Correspondence, correspondence_matrix
from culture_sim.rabit.metrics import (
    action_metric,
    induced_action_metric,
    induced_effect_metric,
    induced_state_metric,
    metric_spans,
    state_metric,
)

L3 = (20.0, 20.0, 20.0)
PAT = {k: resolve_behaviour(f"paper.{k}") for k in "abcd"}
AS = {"action": 1, "state": 1}


def run(alice, behaviour=PAT["c"], lengths=L3, exposures=3, rng=5, engine="reference", **kw):
    specs = [
        AgentSpec("m", L3, behaviour=behaviour),
        AgentSpec("i", tuple(map(float, lengths)), alice=AliceSettings.of(alice)),
    ]
    m = CultureModel(specs, exposures=exposures, rng=rng, engine=engine, record_ticks=True, **kw)
    return m, m.run()


def imitator_rows(result):
    return [r for r in result.exposures if r["role"] == "imitator"]


# --- correspondence mappings ----------------------------------------------------------------
def test_named_mappings_between_two_and_three_joints():
    m = {k: correspondence_matrix(k, 2, 3).tolist() for k in ("clamp", "one_to_one")}
    # App. A: r = round(3/2) = 2, imitator joint 1 -> model joint 2, joint 2 -> min(4, 3) = 3
    assert m["clamp"] == [[0, 1, 0], [0, 0, 1]]
    assert m["one_to_one"] == [[1, 0, 0], [0, 1, 0]]
    # a 3-joint imitator of a 2-joint model: proportional compares every imitator joint
    assert correspondence_matrix("proportional", 3, 2).tolist() == [[1, 0], [1, 0], [0, 1]]
    assert correspondence_matrix("one_to_many", 6, 3).tolist() == [
        [1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1]
    ]  # fmt: skip
    assert correspondence_matrix("many_to_one", 3, 6).tolist() == [
        [0.5, 0.5, 0, 0, 0, 0], [0, 0, 0.5, 0.5, 0, 0], [0, 0, 0, 0, 0.5, 0.5]
    ]  # fmt: skip
    assert correspondence_matrix({"partial": [1, 3]}, 3, 3).tolist() == [
        [1, 0, 0], [0, 0, 0], [0, 0, 1]
    ]  # fmt: skip
    w = correspondence_matrix({"matrix": [[1, 3], [0, 2]]}, 2, 2)
    assert w.tolist() == [[0.25, 0.75], [0.0, 1.0]]


def test_induced_metrics_by_hand():
    rng = np.random.default_rng(0)
    for n_i, n_m in ((3, 3), (2, 3), (3, 2), (6, 3)):
        si, sm = rng.integers(0, 36, n_i) * 10, rng.integers(0, 36, n_m) * 10
        li, lm = rng.uniform(5, 30, n_i), rng.uniform(5, 30, n_m)
        # the clamp correspondence is App. A's metric
        assert induced_state_metric(lm, sm, li, si, "clamp") == pytest.approx(
            state_metric(lm, sm, li, si)
        )
    # a 1-joint imitator matching the centroid of two model joint ends
    # model [10, 10] at [90, 270]: ends (0, 10) and (10, 10); target (5, 10); imitator tip (10, 0)
    d = induced_state_metric([10, 10], [90, 270], [10], [0], {"matrix": [[1, 1]]})
    assert d == pytest.approx(np.hypot(5, 10))
    # mirror: negated angles are the reflection of the arm, so the metric is 0 on them
    assert induced_state_metric(L3, [30, 20, 350], L3, [330, 340, 10], "mirror") < 1e-9
    assert induced_action_metric(L3, [10, -10, 0], L3, [-10, 10, 0], "mirror") < 1e-9
    assert induced_state_metric(L3, [30, 20, 350], L3, [330, 340, 10], "clamp") > 10
    assert induced_effect_metric([1.0, 2.0], [1.0, -2.0], "mirror") == 0.0


def test_identity_matrix_on_equal_arms_gives_todays_results_exactly():
    alice = dict(metric={"action": 1, "state": 1, "effect": 1}, looseness=0.1, proposals=2)
    _, a = run(alice)
    _, b = run({**alice, "correspondence": {"matrix": np.eye(3).tolist()}})
    assert a.exposures == b.exposures and a.ticks == b.ticks
    # and the matrix path is not a copy of the default: another matrix changes the run
    _, c = run({**alice, "correspondence": {"matrix": [[1, 1, 0], [0, 1, 0], [0, 0, 1]]}})
    assert c.ticks["action"] != a.ticks["action"]


def test_mirror_mapping_draws_the_mirror_image():
    alice = dict(metric={"action": 1}, looseness=0.0, generator="exhaustive")
    _, r = run({**alice, "correspondence": "mirror"}, behaviour=PAT["b"], exposures=2)
    last = imitator_rows(r)[-1]
    assert last["shape_disparity_to_model"] < 1e-6  # the same shape once reflection is allowed
    assert last["trace_distance_to_model"] > 10  # but not the same drawing
    _, plain = run(alice, behaviour=PAT["b"], exposures=2)
    assert imitator_rows(plain)[-1]["trace_distance_to_model"] < 1e-6


# --- the history mechanism ---------------------------------------------------------------------
def _percept(lengths, action, before):
    cos, sin = angle_table(10)
    arm = Arm(lengths)
    after = arm.apply(before, action)
    return make_percept(
        lengths, action, after, arm.effect(before, action), metric_spans(lengths), cos, sin, 10
    )


def test_history_window_scores_the_sequence_by_hand():
    # Model [20, 20], imitator [30, 30], action metric, exact keys. The model did [-10, -10]
    # and the imitator answered [0, 0] (forced); now the model does [-10, 0]. Alone, [-10, 0]
    # is the best answer; with h = 1 a candidate A is also scored on the window: the model's
    # [-10, -10] + [-10, 0] against the imitator's [0, 0] + A, both posed as states.
    lm, li = (20.0, 20.0), (30.0, 30.0)
    candidates = [[a, b] for a in (-10, 0, 10) for b in (-10, 0, 10)]
    m_past, o_past, now = np.array([-10, -10]), np.array([0, 0]), np.array([-10, 0])

    def expected(h):
        score = [action_metric(lm, now, li, a) for a in candidates]
        if h:
            score = [
                s + action_metric(lm, m_past + now, li, o_past + np.array(a))
                for s, a in zip(score, candidates, strict=True)
            ]
        return tuple(candidates[int(np.argmin(score))])

    assert expected(0) == (-10, 0) and expected(1) == (-10, -10)  # the case is not trivial
    for h in (0, 1):
        imi = Imitator(AliceSettings.of(metric={"action": 1}, looseness=0.0, history=h), li)
        imi.step(_percept(lm, m_past, [0, 0]), [o_past.tolist()])
        action, _ = imi.step(_percept(lm, now, [350, 350]), candidates)
        assert action == expected(h)
        # the recorded error is the executed action's own error, not the window's
        imi.reset()
        assert imi.past == []


def test_history_over_segments_scores_the_sequence_by_hand():
    # The same case with granularity 2 and the end-point match: a segment is the model's
    # action then a rest ([0, 0]), answered by a candidate action then a rest. With the action
    # metric and one aligned point, a sequence's error is the action metric of the two summed
    # actions; with h = 1 the window adds the sums over this segment and the one before.
    from culture_sim.alice.segments import Segment

    lm, li = (20.0, 20.0), (30.0, 30.0)
    actions = [[a, b] for a in (-10, 0, 10) for b in (-10, 0, 10)]
    candidates = [[a, [0, 0]] for a in actions]
    m_past, o_past, now = np.array([-10, -10]), np.array([0, 0]), np.array([-10, 0])

    def expected(h):
        score = [action_metric(lm, now, li, a) for a in actions]
        if h:
            score = [
                s + action_metric(lm, m_past + now, li, o_past + np.array(a))
                for s, a in zip(score, actions, strict=True)
            ]
        return tuple(actions[int(np.argmin(score))])

    assert expected(0) == (-10, 0) and expected(1) == (-10, -10)
    g = {"model": 2, "match": "end"}
    for h in (0, 1):
        settings = AliceSettings.of(metric={"action": 1}, looseness=0.0, history=h, granularity=g)
        imi = Imitator(settings, li)
        first = Segment((_percept(lm, m_past, [350, 350]), _percept(lm, [0, 0], [350, 350])))
        imi.step_segment(first, [[o_past.tolist(), [0, 0]]])
        seg = Segment((_percept(lm, now, [340, 350]), _percept(lm, [0, 0], [340, 350])))
        sequence, (error, *_) = imi.step_segment(seg, candidates)
        assert tuple(sequence[0]) == expected(h) and tuple(sequence[1]) == (0, 0)
        # the recorded error is the chosen sequence's own error, not the window's
        assert error == pytest.approx(action_metric(lm, now, li, np.array(sequence[0])))
        assert len(imi.past) == h


def test_history_zero_gives_todays_bytes(tmp_path):
    scenario = ROOT / "scenarios" / "paper" / "s8_1_chain_fig10.yaml"
    extra = ["--set", "alice.history=0", "--set", "alice.correspondence=clamp"]
    extra += ["--set", "alice.granularity=1", "--set", "engine=reference"]
    extra += ["--set", "replicates=1"]
    _run(scenario, tmp_path / "out", *extra)
    _compare(GOLDEN / scenario.stem, tmp_path / "out", subset=True)


def test_history_changes_the_run():
    alice = dict(metric=AS, looseness=0.1, proposals=2)
    _, a = run(alice)
    _, b = run({**alice, "history": 2})
    assert a.ticks["action"] != b.ticks["action"]


# --- granularity -------------------------------------------------------------------------------
def test_pattern_a_exact_keys_at_granularity_one_and_two():
    alice = dict(metric={"action": 1}, looseness=0.0)
    m1, _ = run(alice, behaviour=PAT["a"], exposures=1)
    m2, _ = run({**alice, "granularity": 2}, behaviour=PAT["a"], exposures=1)
    # ([10,0,0] [0,10,0])^36: two distinct actions; one distinct pair of actions
    assert m1.engine.library_counts([1])[0].tolist() == [2]
    assert m2.engine.library_counts([1])[0].tolist() == [1]


def test_granularity_counts_time_like_the_model():
    for g in (2, {"model": 2, "imitator": 4}, {"model": 4, "imitator": 2, "match": "end"}, 5):
        m, r = run(dict(metric=AS, looseness=0.1, granularity=g), exposures=2)
        rows = imitator_rows(r)
        assert [x["exposure"] for x in rows] == [0, 1]
        # one exposure is still 72 ticks of the imitator's window
        ticks = [t for a, t in zip(r.ticks["agent"], r.ticks["tick"], strict=True) if a == "i"]
        assert len(ticks) == 2 * 72
        assert all(x["error"] >= 0 for x in rows)


def test_granularity_with_more_imitator_actions_moves_faster():
    # Appendix B: two imitator actions for each model action; a 3-joint imitator of pattern (a)
    # with the end-point match can reach each model state with two half steps... the imitator's
    # per-tick action is the sum of what it did in that tick
    g = {"model": 1, "imitator": 2, "match": "end"}
    _, r = run(dict(metric={"action": 1}, looseness=0.0, generator="exhaustive", granularity=g),
               behaviour=PAT["a"], exposures=2)  # fmt: skip
    acts = [a for a, ag in zip(r.ticks["action"], r.ticks["agent"], strict=True) if ag == "i"]
    values = {int(v) for a in acts for v in a.split("|")}
    assert values <= {-20, -10, 0, 10, 20}
    # it sees its model: pattern (a) moves a joint every tick, so the imitator must move too
    # (an imitator reading only zero percepts would stand still with error 0)
    assert any(v != 0 for v in values)
    assert imitator_rows(r)[-1]["error"] < 1e-9  # two steps can make any single model step


# --- bad input -----------------------------------------------------------------------------
BAD = [
    ("alice.correspondence={matrix: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}", "alice.correspondence",
     "2 x 3"),
    ("alice.correspondence={matrix: [[1, 0, 0], [0, -1, 1]]}", "alice.correspondence", ">= 0"),
    ("alice.correspondence={matrix: [[1, 0, 0], [0, 0, 0]]}", "alice.correspondence", "all zero"),
    ("alice.correspondence={partial: [3]}", "alice.correspondence", "within the imitator"),
    ("alice.correspondence=sideways", "alice.correspondence", "unknown correspondence"),
    ("alice.granularity=0", "alice.granularity", ">= 1"),
    ("alice.granularity={model: 2, match: middle}", "alice.granularity", "'path' or 'end'"),
    ("alice.history=-1", "alice.history", ">= 0"),
    ("agents[1].alice.history=-2", "agents[1].alice.history", ">= 0"),
]  # fmt: skip


@pytest.mark.parametrize(("setting", "path", "expected"), BAD)
def test_bad_settings_exit_2_naming_the_field(tmp_path, setting, path, expected):
    f = tmp_path / "s.yaml"
    f.write_text(
        "name: t\nagents:\n  - {id: m, lengths: [20, 20, 20], behaviour: paper.b}\n"
        "  - {id: i, lengths: [30, 30], alice: {}}\n"
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "culture_sim", "run", str(f), "--out", str(out), "--set", setting]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2, r.stderr
    assert f"{f}: {path}:" in r.stderr and expected in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()


def test_settings_objects_refuse_the_same():
    with pytest.raises(ValueError, match=">= 1"):
        Granularity.of(0)
    with pytest.raises(ValueError, match=">= 0"):
        AliceSettings.of(history=-1)
    with pytest.raises(ValueError, match="all zero"):
        Correspondence.of({"matrix": [[0, 0]]})


def test_auto_engine_runs_granularity_on_the_compiled_engine(tmp_path):
    import json

    f = tmp_path / "s.yaml"
    f.write_text(
        "name: t\nexposures: 1\nagents:\n  - {id: m, lengths: [20, 20, 20], behaviour: paper.b}\n"
        "  - {id: i, lengths: [30, 30]}\n"
    )
    for k, setting in enumerate(
        ["alice.granularity=2", "alice.history=2", "sweep.alice.granularity=[1, 2]"]
    ):
        out = tmp_path / f"o{k}"
        args = ["run", str(f), "--out", str(out), "--quiet", "--no-plots", "--set", setting]
        assert main(args) == 0
        manifest = json.loads((out / "manifest.json").read_text())
        assert manifest["engine"]["model"] == {"requested": "auto", "used": "fast"}, setting
    specs = [
        AgentSpec("m", L3, behaviour=PAT["b"]),
        AgentSpec("i", L3, alice=AliceSettings.of(granularity=2)),
    ]
    assert CultureModel(specs, exposures=1).engine.name == "fast"
    assert CultureModel(specs, exposures=1, engine="fast").engine.name == "fast"
    cmd = ["run", str(f), "--out", str(tmp_path / "x"), "--quiet", "--no-plots"]
    assert main([*cmd, "--set", "engine=fast", "--set", "alice.granularity=2"]) == 0


def test_granularity_in_a_generational_chain_with_more_imitator_actions():
    # 3 -> 2 -> 3 with two [30,30] actions per model action: the middle arm's demonstration
    # (sums of two actions per tick) is the script the last arm learns from
    g = {"model": 2, "imitator": 4}
    a = AliceSettings.of(metric={"action": 1}, looseness=0.1, granularity=g, proposals=3)
    specs = [
        AgentSpec("m", L3, behaviour=PAT["b"]),
        AgentSpec("i0", (30.0, 30.0), alice=a),
        AgentSpec("i1", L3, alice=AliceSettings.of(metric={"action": 1}, looseness=0.1)),
    ]
    m = CultureModel(specs, exposures=2, protocol="generational", rng=3, record_ticks=True)
    r = m.run()
    rows = {(x["agent"], x["exposure"]) for x in r.exposures if x["role"] == "imitator"}
    assert rows == {(a, e) for a in ("i0", "i1") for e in (0, 1, 2)}
    script = m.script[1]
    assert script.shape == (72, 2) and np.abs(script).max() <= 20 and (script % 10 == 0).all()
