"""Measures of replication, variation and emergence: hand-made behaviours with known answers,
properties against independent implementations, and the §8 chains and rings through the model."""

import doctest
import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import procrustes

from culture_sim import measures as m
from culture_sim.alice.settings import AliceSettings
from culture_sim.measures import classes, convergence, diversity, fidelity, metrics, periods
from culture_sim.model import AgentSpec, CultureModel
from culture_sim.rabit.arm import Arm
from culture_sim.rabit.behaviour import parse_behaviour, resolve_behaviour

L3 = (20, 20, 20)


def is_positive_zero(x):
    return x == 0.0 and math.copysign(1.0, x) == 1.0


def test_doctests():
    results = [
        doctest.testmod(module)
        for module in (metrics, fidelity, convergence, periods, classes, diversity)
    ]
    assert sum(r.attempted for r in results) > 30
    assert all(r.failed == 0 for r in results)


# --- identical behaviours -------------------------------------------------------------------
def test_identical_behaviours_are_a_perfect_replication():
    a = resolve_behaviour("paper.c")
    row = fidelity.fidelity(a, L3, a, L3, a, L3)
    assert row == {
        "trace_distance_to_model": 0.0,
        "shape_disparity_to_model": 0.0,
        "action_identity_to_model": 1.0,
        "trace_distance_to_origin": 0.0,
        "shape_disparity_to_origin": 0.0,
        "action_identity_to_origin": 1.0,
        "action_edit_distance_to_origin": 0.0,
    }
    assert all(is_positive_zero(v) for v in row.values() if v == 0)


def test_no_reference_leaves_the_columns_empty():
    a = resolve_behaviour("paper.a")
    row = fidelity.fidelity(a, L3, None, None, None, None)
    assert set(row) == set(m.FIDELITY_COLUMNS) and all(v is None for v in row.values())


# --- a shifted cycle ------------------------------------------------------------------------
def test_shifted_cycle():
    a = resolve_behaviour("paper.a")  # [10,0,0] [0,10,0] alternating, 72 ticks
    shifted = np.roll(a, 1, axis=0)  # every tick differs from a's
    assert m.action_identity(a, shifted) == 0.0
    # delete the first action, append it at the end: 2 edits over 72 ticks
    assert m.action_edit_distance(a, shifted) == pytest.approx(2 / 72)
    assert m.cyclic_key(a) == m.cyclic_key(shifted)
    assert m.emergence([(L3, a), (L3, shifted)])["traditions"] == 1
    # shifting by half a period of pattern (d) swaps its two phases
    d = resolve_behaviour("paper.d")
    half = np.roll(d, 9, axis=0)
    assert m.action_identity(d, half) == 0.0
    assert m.action_edit_distance(d, half) == pytest.approx(18 / 72)  # 9 deleted + 9 inserted


# --- a mirrored trace -----------------------------------------------------------------------
def test_mirrored_trace_same_shape_other_place():
    # one joint of length 10 turning 10 degrees a tick: tip at angles 10..90; mirrored: -10..-90
    a = np.full((9, 1), 10)
    ta, tb = m.trace([10], a), m.trace([10], -a)
    np.testing.assert_allclose(tb, ta * [1, -1], atol=1e-12)
    expected = np.mean([20 * math.sin(math.radians(10 * k)) for k in range(1, 10)])
    assert m.trace_distance(ta, tb) == pytest.approx(expected)
    assert m.shape_disparity(ta, tb) == pytest.approx(0.0, abs=1e-12)  # reflections allowed
    assert m.action_identity(a, -a) == 0.0
    assert m.action_edit_distance(a, -a) == 1.0


def test_a_line_against_a_square():
    # hand computation: centred, unit-norm square and line give M = [[0, 0], [2/sqrt(10), 0]]
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    line = np.array([[0, 0], [1, 0], [2, 0], [3, 0]], dtype=float)
    assert m.shape_disparity(square, line) == pytest.approx(1 - 4 / 10)
    assert m.procrustes_disparity_2d(square, line) == pytest.approx(0.6)


# --- arms of different joint counts ---------------------------------------------------------
def test_different_joint_counts_same_drawing():
    three = parse_behaviour("([10,0,0] [0,10,0])^36")
    six = parse_behaviour("([10,0,0,0,0,0] [0,0,10,0,0,0])^36")  # freezes alternate joints
    row = fidelity.fidelity(six, (10,) * 6, three, L3, three, L3)
    assert row["action_identity_to_model"] is None and row["action_identity_to_origin"] is None
    assert row["trace_distance_to_origin"] == pytest.approx(0.0, abs=1e-9)
    assert row["shape_disparity_to_origin"] == pytest.approx(0.0, abs=1e-12)
    assert row["action_edit_distance_to_origin"] == 0.0
    # moving the non-corresponding joint 2 instead of joint 3 is another posture
    other = parse_behaviour("([10,0,0,0,0,0] [0,10,0,0,0,0])^36")
    assert m.action_edit_distance(other, three) == pytest.approx(0.5)
    # 2 vs 3 joints: joints 1, 2 of the 2-joint arm correspond to joints 2, 3, whose
    # absolute angles are (10, 10) for both [0, 10, 0] and [10, 0, 0], (0, 10) for [0, 0, 10]
    two = np.array([[10, 0]])
    assert m.action_edit_distance(two, np.array([[0, 10, 0]])) == 0.0
    assert m.action_edit_distance(two, np.array([[10, 0, 0]])) == 0.0
    assert m.action_edit_distance(two, np.array([[0, 0, 10]])) == 1.0


def test_fidelity_columns_of_a_batch_are_the_rows_fidelity():
    """Mixed joint counts, rows without a model or an origin, origins of other lengths."""
    rng = np.random.default_rng(11)
    A, T, nmax = 30, 20, 5
    nj = rng.integers(2, nmax + 1, A)
    beh = rng.integers(-1, 2, (A, T, nmax)) * 10
    beh[3] = 0  # a still arm
    lengths = rng.uniform(5, 30, (A, nmax))
    mj = np.where(rng.random(A) < 0.2, 0, rng.integers(2, nmax + 1, A))
    seen = rng.integers(-1, 2, (A, T, nmax)) * 10
    seen[5], mj[5] = beh[5], nj[5]  # a perfect copy
    mlen = rng.uniform(5, 30, (A, nmax))
    mlen[5] = lengths[5]
    origins = [((20, 20, 20), resolve_behaviour("paper.c")), ((12,) * 4, seen[0, :7, :4])]
    origin_of = rng.integers(-1, 2, A)
    cols = m.fidelity_columns(beh, nj, lengths, seen, mj, mlen, origin_of, origins)
    for a in range(A):
        n, k, o = nj[a], mj[a], origin_of[a]
        row = fidelity.fidelity(
            beh[a, :, :n],
            lengths[a, :n],
            seen[a, :, :k] if k else None,
            mlen[a, :k] if k else None,
            origins[o][1] if o >= 0 else None,
            origins[o][0] if o >= 0 else None,
        )
        assert {c: cols[c][a] for c in m.FIDELITY_COLUMNS} == row
    assert cols["action_identity_to_model"][5] == 1.0
    assert cols["shape_disparity_to_model"][5] == 0.0


def test_still_arms():
    still, moving = np.zeros((72, 3), dtype=int), resolve_behaviour("paper.b")
    ts, tm = m.trace(L3, still), m.trace(L3, moving)
    assert m.shape_disparity(ts, ts) == 0.0 and m.procrustes_disparity_2d(ts, ts) == 0.0
    assert m.shape_disparity(ts, tm) == 1.0 and m.procrustes_disparity_2d(tm, ts) == 1.0
    assert m.trace_distance(ts, m.trace((10,) * 6, np.zeros((72, 6), dtype=int))) == 0.0
    row = fidelity.fidelity(still, L3, still, L3, moving, L3)
    assert row["shape_disparity_to_model"] == 0.0 and row["shape_disparity_to_origin"] == 1.0
    assert m.distinct_actions(still) == 1 and m.dof_in_use(still) == 0
    assert m.dof_in_use(moving) == 2 and m.distinct_actions(moving) == 2


# --- the fast paths against the definitions -------------------------------------------------
def plain_levenshtein(a, b):
    prev = list(range(len(b) + 1))
    for i, x in enumerate(a, 1):
        cur = [i]
        for j, y in enumerate(b, 1):
            cur.append(min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (x != y)))
        prev = cur
    return prev[-1]


@given(st.lists(st.integers(0, 3), max_size=90), st.lists(st.integers(0, 3), max_size=90))
@settings(max_examples=300, deadline=None)
def test_bit_parallel_levenshtein_equals_the_textbook_one(a, b):
    compiled = fidelity.levenshtein_nb(np.array(a, dtype=np.int64), np.array(b, dtype=np.int64))
    assert m.levenshtein(a, b) == plain_levenshtein(a, b) == compiled


@pytest.mark.parametrize("m_len", [1, 63, 64, 65, 127, 128, 129, 200])
def test_compiled_levenshtein_across_word_boundaries(m_len):
    # the compiled distance holds len(a) bits in 64-bit words: lengths on and beside the
    # words' edges, any integer codes (negative, large, absent from the other sequence)
    rng = np.random.default_rng(m_len)
    for n_len in (0, 1, m_len - 1, m_len, m_len + 70):
        for alphabet in (2, 9):
            a = rng.integers(-alphabet, alphabet, m_len) * 1_000_003
            b = rng.integers(-alphabet, alphabet + 2, max(n_len, 0)) * 1_000_003
            assert fidelity.levenshtein_nb(a, b) == plain_levenshtein(a.tolist(), b.tolist())


@given(st.integers(0, 2**31))
@settings(max_examples=100, deadline=None)
def test_fidelity_fast_path_equals_the_definitions(seed):
    rng = np.random.default_rng(seed)
    n, k, o = rng.integers(1, 7, size=3)
    T = int(rng.integers(1, 80))
    step = 10
    b, s, g = (rng.integers(-1, 2, (T, j)) * step for j in (n, k, o))
    if rng.random() < 0.2:
        b[:] = 0
    La, Ls, Lo = (tuple(rng.uniform(5, 30, j)) for j in (n, k, o))
    row = fidelity.fidelity(b, La, s, Ls, g, Lo)
    ta, ts, to = (Arm(L).trace(x) for L, x in ((La, b), (Ls, s), (Lo, g)))
    ref = {
        "trace_distance_to_model": m.trace_distance(ta, ts),
        "shape_disparity_to_model": m.shape_disparity(ta, ts),
        "action_identity_to_model": m.action_identity(b, s),
        "trace_distance_to_origin": m.trace_distance(ta, to),
        "shape_disparity_to_origin": m.shape_disparity(ta, to),
        "action_identity_to_origin": m.action_identity(b, g),
        "action_edit_distance_to_origin": m.action_edit_distance(b, g),
    }
    for c, v in ref.items():
        assert (v is None) == (row[c] is None), c
        if v is not None:
            assert row[c] == pytest.approx(v, abs=1e-9), c


@given(st.integers(0, 2**31))
@settings(max_examples=100, deadline=None)
def test_closed_form_disparity_equals_scipy(seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(2, int(rng.integers(3, 80)), 2))
    assert m.procrustes_disparity_2d(a, b) == pytest.approx(procrustes(a, b)[2], abs=1e-12)
    assert metrics.disparity_many(metrics.standardise(a)[None], metrics.standardise(b)[None])[
        0, 0
    ] == pytest.approx(procrustes(a, b)[2], abs=1e-12)


# --- convergence ----------------------------------------------------------------------------
def brute_converged_tick(x, P, W):
    """First c such that every agent is periodic (some p <= P) on [c, c + W - 1]."""
    T, n = x.shape
    for c in range(0, T - W + 1):
        if all(
            any(all(x[u, i] == x[u - p, i] for u in range(c + p, c + W)) for p in range(1, P + 1))
            for i in range(n)
        ):
            return c
    return None


@given(st.integers(0, 2**31), st.integers(1, 3), st.integers(1, 6), st.integers(1, 3))
@settings(max_examples=300, deadline=None)
def test_convergence_detector_equals_brute_force_whatever_the_blocks(seed, P, W, n):
    rng = np.random.default_rng(seed)
    T = int(rng.integers(1, 30))
    # mostly periodic tails after random heads
    x = rng.integers(0, 3, (T, n))
    for i in range(n):
        head, p = int(rng.integers(0, T + 1)), int(rng.integers(1, 4))
        x[head:, i] = np.resize(rng.integers(0, 3, p), T - head)
    expected = brute_converged_tick(x, P, W)
    assert m.converged_tick(x, P, W) == expected
    d = m.ConvergenceDetector(n, P, W)
    cuts = sorted(set(rng.integers(0, T + 1, 4).tolist()) | {0, T})
    for lo, hi in zip(cuts, cuts[1:], strict=False):
        d.update(lo, x[lo:hi])
    assert d.converged_tick == expected


def test_convergence_hand_cases():
    constant = np.full((10, 2), 4)
    assert m.converged_tick(constant, 1, 5) == 0
    alternating = np.tile([[1], [2]], (6, 1))
    assert m.converged_tick(alternating, max_period=1, window=4) is None  # period 2 > 1
    assert m.converged_tick(alternating, max_period=2, window=4) == 0
    late = np.concatenate([[[0], [1], [2]], np.full((8, 1), 7)])
    assert m.converged_tick(late, 1, 8) == 3
    assert m.converged_tick(late, 1, 9) is None  # not stable long enough in this run
    with pytest.raises(ValueError):
        d = m.ConvergenceDetector(1, 1, 20)
        d.update(0, np.zeros((2, 1)))
        d.update(5, np.zeros((2, 1)))  # a gap in the ticks


# --- traditions and diversity ---------------------------------------------------------------
def test_traditions_and_diversity_on_known_classes():
    a = resolve_behaviour("paper.a")
    d = resolve_behaviour("paper.d")
    beh = [(L3, a), (L3, np.roll(a, 3, axis=0)), (L3, d), (L3, np.roll(d, 5, axis=0))]
    out = m.emergence(beh)
    assert out["traditions"] == 2
    assert out["consensus"] == 0.5
    assert out["diversity_simpson"] == pytest.approx(0.5)
    assert out["diversity_shannon"] == pytest.approx(math.log(2))
    same = m.emergence([(L3, a)] * 5)
    assert same == {
        "traditions": 1,
        "diversity_shannon": 0.0,
        "diversity_simpson": 0.0,
        "consensus": 1.0,
    }
    assert is_positive_zero(same["diversity_shannon"]) and is_positive_zero(
        same["diversity_simpson"]
    )
    assert m.emergence([]) == dict.fromkeys(m.EMERGENCE_COLUMNS)


def test_traditions_across_joint_counts_join_by_shape_and_do_not_depend_on_order():
    rng = np.random.default_rng(3)
    circle3 = (L3, np.tile([10, 0, 0], (72, 1)))
    circle5 = ((12,) * 5, np.tile([10, 0, 0, 0, 0], (72, 1)))  # the same circle on 5 joints
    wiggle5 = ((12,) * 5, rng.integers(-1, 2, (72, 5)) * 10)
    other3 = (L3, np.tile([0, 0, 10], (72, 1)))  # same circle, other actions
    beh = [circle3, wiggle5, circle5, other3]
    labels = m.behaviour_classes(beh)
    # circle3 ~ circle5 (shape) and circle5 ~ other3 (shape): one class by transitivity
    assert labels.tolist() == [0, 1, 0, 0]
    for perm in ([3, 2, 1, 0], [1, 3, 0, 2]):
        lab = m.behaviour_classes([beh[i] for i in perm])
        assert len(set(lab.tolist())) == 2
    # equal joint counts never join by shape alone
    assert m.behaviour_classes([circle3, other3]).tolist() == [0, 1]


def _brute_classes(beh, threshold=m.TRADITION_THRESHOLD):
    """behaviour_classes' relation pair by pair: cyclic/cycle keys, scipy's disparity of the
    cyclic classes' first members."""
    n = len(beh)
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            i = parent[i]
        return i

    def link(i, j):
        a, b = find(i), find(j)
        parent[max(a, b)] = min(a, b)

    P = min(len(a) for _, a in beh) + 1
    first: dict = {}  # shapes are compared on the first member of each cyclic class
    rep = [first.setdefault(m.cyclic_key(a), i) for i, (_, a) in enumerate(beh)]
    for i in range(n):
        for j in range(i):
            ai, aj = beh[i][1], beh[j][1]
            same = m.cyclic_key(ai) == m.cyclic_key(aj)
            ci, cj = m.cycle_key(ai), m.cycle_key(aj)
            same = same or (ci is not None and ci == cj)
            if ai.shape[1] != aj.shape[1]:
                ti, tj = (m.trace(*beh[rep[k]])[:P] for k in (i, j))
                same = same or m.shape_disparity(ti, tj) < threshold
            if same:
                link(i, j)
    roots = [find(i) for i in range(n)]
    order = {r: k for k, r in enumerate(dict.fromkeys(roots))}
    return [order[r] for r in roots]


@pytest.mark.parametrize("seed", range(6))
def test_behaviour_classes_across_joint_counts_match_all_pairs(seed):
    """Mixed 3/4/5-joint populations with near-copies, still arms and cycles: the classes are
    those of comparing every pair (the pivot pruning of behaviour_classes loses no pair)."""
    rng = np.random.default_rng(seed)
    arms = {3: L3, 4: (15,) * 4, 5: (12,) * 5}
    beh = []
    for _ in range(40):
        n = int(rng.choice([3, 4, 5]))
        kind = rng.integers(4)
        if kind == 0:
            a = np.zeros((12, n), dtype=int)
        elif kind == 1:  # a short cycle on the first joint at a random phase: one circle
            a = np.zeros((12, n), dtype=int)
            a[:, 0] = np.roll(np.tile([10, 10, 0], 4), int(rng.integers(12)))
        else:  # sparse wiggles: some are similar shapes across joint counts
            a = rng.integers(-1, 2, (12, n)) * 10 * (rng.random((12, n)) < 0.25)
        beh.append((arms[n], a))
    for threshold in (0.05, 0.3):
        assert m.behaviour_classes(beh, threshold).tolist() == _brute_classes(beh, threshold)


def _tradition_population(rng, n):
    """Behaviours on 3-, 4- and 5-joint arms: near-copies of a few base drawings (some
    mirrored: every angle negated), of every joint count, with a few ticks changed."""
    arms = {3: L3, 4: (15,) * 4, 5: (12,) * 5}
    base = [rng.integers(-1, 2, 12) * 10 for _ in range(3)]
    beh = []
    for _ in range(n):
        k = int(rng.choice([3, 4, 5]))
        a = np.zeros((12, k), dtype=int)
        a[:, int(rng.integers(k))] = base[int(rng.integers(3))] * (1 if rng.random() < 0.7 else -1)
        changed = rng.random(12) < 0.15
        a[changed] = rng.integers(-1, 2, (int(changed.sum()), k)) * 10
        beh.append((arms[k], a))
    return beh


@pytest.mark.parametrize("seed", range(2))
def test_behaviour_classes_of_many_similar_shapes_match_all_pairs(seed, monkeypatch):
    """Over 200 behaviours (k-d trees of several leaves), in traditions of near-copies and
    their mirror images: the classes are those of comparing every pair, with the shape
    features at their default size and with one feature of three pivots (a weak bound that
    lets nearly every pair through: the features only decide what is compared)."""
    beh = _tradition_population(np.random.default_rng(seed), 200)
    threshold = 0.1
    expected = _brute_classes(beh, threshold)
    assert 1 < len(set(expected)) < 150  # traditions form, yet not everything is alike
    assert m.behaviour_classes(beh, threshold).tolist() == expected
    monkeypatch.setattr(classes, "PIVOTS", 3)
    monkeypatch.setattr(classes, "DIMS", 1)
    assert m.behaviour_classes(beh, threshold).tolist() == expected


def test_exact_keys_of_int16_actions_are_those_of_the_same_values_in_int64():
    """The model keeps behaviours in int16; their keys are the generic ones (not copies)."""
    a = np.array([[10, 0, -10], [0, 0, 10]], dtype=np.int16)
    for other in (a.astype(np.int64), a.tolist(), np.asfortranarray(a)):
        assert classes.exact_key(a) == classes.exact_key(other)
    assert classes.exact_key(a) != classes.exact_key(a.T) != classes.exact_key(a[:1])
    assert classes.exact_key(a[:0]) == classes.exact_key(np.zeros((0, 3), dtype=np.int64))


def test_diversity_over_runs():
    a, d = resolve_behaviour("paper.a"), resolve_behaviour("paper.d")
    runs = [[(L3, a)] * 4, [(L3, np.roll(a, 1, axis=0))] * 3 + [(L3, d)], [(L3, d)] * 2, []]
    out = m.diversity_over_runs(runs)
    assert out["runs"] == 3 and out["behaviours"] == 2
    assert out["consensus"] == pytest.approx(2 / 3)
    assert out["diversity_simpson"] == pytest.approx(1 - (2 / 3) ** 2 - (1 / 3) ** 2)
    assert m.diversity_over_runs([[], []])["behaviours"] is None


def test_replication_outcome_names():
    assert m.replication_outcome(1.0, 0.0) == "faithful"
    assert m.replication_outcome(0.0, 0.02) == "variation"
    assert m.replication_outcome(None, 0.0, distinct_origin=2, distinct_last=1) == "simplification"
    assert m.replication_outcome(0.0, 0.5) == "divergence"


# --- the §8 chains and rings through the model ----------------------------------------------
def chain(middle, pattern, seed, protocol="concurrent", exposures=20, proposals=10):
    alice = AliceSettings.of({"metric": {"action": 1}, "looseness": 0.1, "proposals": proposals})
    arms = [
        AgentSpec("model0", L3, resolve_behaviour(pattern)),
        AgentSpec("imitator0", middle, alice=alice),
        AgentSpec("imitator1", L3, alice=alice),
    ]
    # the reference engine is the specification (the compiled one must equal it bit for bit)
    result = CultureModel(
        arms, exposures=exposures, protocol=protocol, rng=seed, engine="reference"
    ).run()
    return [r for r in result.exposures if r["agent"] == "imitator1"][-1], result


@pytest.mark.parametrize("protocol", ["concurrent", "generational"])
def test_chain_3_6_3_replicates_faithfully(protocol):
    # 20 exposures x 36 ticks x 10 proposals = 7200 draws per key among 3^6 = 729 actions:
    # the chance of missing the exact correspondence is exp(-9.9) per key (1 proposal and 30
    # exposures misses it with ~1 chance in 10, which seed 1 of 10 showed).
    for seed in range(3):
        last, result = chain((10,) * 6, "paper.a", seed, protocol)
        assert last["action_identity_to_origin"] == 1.0, f"seed {seed}"
        assert last["action_edit_distance_to_origin"] == 0.0
        assert last["shape_disparity_to_origin"] == 0.0
        middle = [r for r in result.exposures if r["agent"] == "imitator0"][-1]
        assert middle["action_identity_to_origin"] is None  # 6 vs 3 joints
        assert middle["action_edit_distance_to_origin"] == 0.0  # same postures at corr. joints


def test_chain_3_2_3_varies():
    for seed in range(3):
        last, result = chain((30, 30), "paper.b", seed)
        assert last["action_identity_to_origin"] < 1.0, f"seed {seed}"
        assert last["action_edit_distance_to_origin"] > 0.0
        assert last["distinct_actions"] == 2  # "only two different actions" (Fig. 10)
        assert 0.0 <= last["shape_disparity_to_model"] <= 1.0


def ring(n, seed, exposures=30, lengths=(15, 15, 15, 15)):
    alice = AliceSettings.of({"metric": {"action": 1}, "synchronize": False})
    arms = [AgentSpec(f"a{i}", lengths, alice=alice) for i in range(n)]
    graph = nx.DiGraph([(f"a{i - 1 if i else n - 1}", f"a{i}") for i in range(n)])
    return CultureModel(arms, graph, exposures=exposures, rng=seed, engine="reference").run()


@pytest.mark.parametrize("n", [3, 6])
def test_rings_of_identical_arms_form_one_tradition(n):
    converged = 0
    for seed in range(4):
        result = ring(n, seed)
        tick = result.summary["converged_tick"]
        if tick is None or tick > (30 - 1) * 72:  # not settled before the last exposure
            continue
        converged += 1
        assert result.summary["traditions"] == 1, f"seed {seed}"
        assert result.summary["consensus"] == 1.0
        assert result.summary["diversity_shannon"] == 0.0
    assert converged >= 2


def test_mixed_ring_forms_one_tradition_across_joint_counts():  # Fig. 14
    alice = AliceSettings.of({"metric": {"action": 1}, "synchronize": False})
    lengths = [(20, 20, 20), (10,) * 5] * 3
    arms = [AgentSpec(f"a{i}", L, alice=alice) for i, L in enumerate(lengths)]
    graph = nx.DiGraph([(f"a{i - 1 if i else 5}", f"a{i}") for i in range(6)])
    converged = 0
    for seed in range(3):
        result = CultureModel(arms, graph, exposures=15, rng=seed, engine="reference").run()
        tick = result.summary["converged_tick"]
        if tick is None or tick > 14 * 72:
            continue
        converged += 1
        # the 3-joint and the 5-joint arms perform different actions (no cyclic class
        # joins them) but draw the same figure: one tradition through the shape threshold
        beh = list(result.behaviours.values())
        assert m.cyclic_key(beh[0][1]) != m.cyclic_key(beh[1][1])
        assert result.summary["traditions"] == 1, f"seed {seed}"
        assert result.summary["consensus"] == 1.0
    assert converged >= 2


def test_behaviour_classes_in_key_chunks_and_compact_exact_keys_change_no_label(monkeypatch):
    # the cyclic keys of one shape are computed a chunk at a time and identical behaviours
    # are keyed by int16 bytes where their values fit: the same classes as all at once
    rng = np.random.default_rng(11)
    base = [rng.choice([-10, 0, 10], size=(12, n)) for n in (3, 3, 5)]
    behaviours = []
    for k in range(60):
        b = base[k % 3]
        shifted = np.roll(b, int(rng.integers(12)), axis=0)
        if k % 7 == 0:
            shifted = rng.choice([-10, 0, 10], size=b.shape)
        lengths = (20.0,) * b.shape[1]
        behaviours.append((lengths, shifted.astype(np.int16 if k % 2 else np.int64)))
    whole = m.behaviour_classes(behaviours)
    monkeypatch.setattr(classes, "KEY_CHUNK", 4)
    assert m.behaviour_classes(behaviours).tolist() == whole.tolist()
    assert len(set(whole.tolist())) > 1
    # exact keys: equal iff equal as integers, whether or not the values fit 16 bits
    a = np.array([[10, 0, -10]])
    for x, y, same in [
        (a, a.astype(np.int16), True),
        (a, a.astype(float), True),
        (a * 4000, (a * 4000).astype(float), True),
        (a * 4000, a, False),
        (a, a.T, False),
        (np.zeros((0, 3), int), np.zeros((0, 3), np.int16), True),
        (np.array([[2**15]]), np.array([[2**15 - 2**16]]), False),
    ]:
        assert (classes.exact_key(x) == classes.exact_key(y)) is same, (x, y)


def test_behaviour_classes_widen_and_key_their_rows_a_chunk_at_a_time(monkeypatch):
    # across joint counts every class's first behaviour is traced: its actions are widened
    # to int64 (2.9 KB a 72-tick, five-joint behaviour) a chunk at a time, not all at once,
    # and its cyclic keys hold a byte per code where the codes fit one (an eighth of int64)
    import tracemalloc

    monkeypatch.setattr(classes, "KEY_CHUNK", 512)
    rng = np.random.default_rng(3)
    T, n = 72, 4000
    unit = np.array([-10, 0, 10], np.int16)
    behaviours = [
        ((20.0,) * 3, rng.choice(unit, (T, 3)))
        if k % 2
        else ((12.0,) * 5, rng.choice(unit, (T, 5)))
        for k in range(n)
    ]
    m.behaviour_classes(behaviours[:10])  # kernels loaded
    tracemalloc.start()
    try:
        labels = m.behaviour_classes(behaviours)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert labels.max() + 1 == n  # random behaviours: all different
    # the traces (73 x 2 floats, 1.2 KB each) and the exact keys (up to 0.7 KB) are held for
    # all; 18.6 MB when the 2,000 five-joint ones were widened at once and keyed as int64
    assert peak < 3.5e3 * n, peak / 1e6


def test_code_bytes_are_equal_iff_the_codes_are():
    codes = np.array([[1, 2, 3, 9], [1, 2, 3, 7], [1, 2, 300, 0], [1, 2, 300, 5], [-1, 0, 0, 0]])
    got = classes.code_bytes(codes, np.array([3, 3, 3, 3, 1]))
    assert got[0] == got[1]  # the first three codes
    assert got[2] == got[3] != got[0]  # int64 (300 does not fit a byte)
    assert got[4] not in got[:4]
    # a narrow row never equals a wide row of the same bytes (257 as int64: 1, 1, 0, ...)
    wide = classes.code_bytes(np.array([[256 + 1]]), np.array([1]))[0]
    narrow = classes.code_bytes(np.array([[1, 1, 0, 0, 0, 0, 0, 0]]), np.array([8]))[0]
    assert wide[1:] == narrow[1:] and wide != narrow
