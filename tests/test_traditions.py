"""Known answers for the tradition labels (culture_sim.measures.traditions)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from culture_sim.measures import behaviour_classes, shape_disparity, trace
from culture_sim.measures.traditions import TraditionLabeller, cyclic_identity, tradition_labels

ARM3 = (20.0, 20.0, 20.0)
ARM6 = (10.0,) * 6


def _random_behaviour(rng, T=72, n=3):
    return rng.choice([-10, 0, 10], size=(T, n))


def test_a_cyclic_shift_is_the_same_class():
    rng = np.random.default_rng(1)
    a, b = _random_behaviour(rng), _random_behaviour(rng)
    labels, acquired = tradition_labels(
        [(ARM3, a), (ARM3, np.roll(a, 5, axis=0)), (ARM3, b), (ARM3, np.roll(b, 71, axis=0))]
    )
    assert labels[0] == labels[1] != labels[2] == labels[3]
    assert labels[0].startswith("e") and not any(acquired)


def test_a_cyclic_shift_of_a_demonstrator_acquires_its_tradition():
    rng = np.random.default_rng(2)
    demo = _random_behaviour(rng)
    labels, acquired = tradition_labels(
        [(ARM3, np.roll(demo, 13, axis=0)), (ARM3, _random_behaviour(rng))],
        seeds=[("33", ARM3, demo)],
    )
    assert labels[0] == "33" and acquired == [True, False]
    assert labels[1] != "33"


def test_the_identity_threshold_decides():
    rng = np.random.default_rng(3)
    demo = _random_behaviour(rng)
    close = demo.copy()
    close[[0, 1, 2], 0] = np.where(demo[[0, 1, 2], 0] == 10, -10, 10)  # 69 of 72 ticks equal
    share = 69 / 72
    for need, expect in ((0.95, True), (0.97, False), (share, True)):
        _, acquired = tradition_labels(
            [(ARM3, close)], seeds=[("d", ARM3, demo)], acquired_identity=need
        )
        assert acquired == [expect], need


def test_different_joint_counts_are_compared_by_disparity():
    circle3 = np.array([[10, 0, 0]] * 36)
    circle6 = np.array([[10, 0, 0, 0, 0, 0]] * 36)  # the whole arm turns: a circle too
    swing6 = np.array([[10, 0, 0, 0, 0, 0], [0, 0, 0, -10, 0, 0]] * 18)
    d_same = shape_disparity(trace(ARM3, circle3), trace(ARM6, circle6))
    d_other = shape_disparity(trace(ARM3, circle3), trace(ARM6, swing6))
    assert d_same < 1e-9 and d_other > 0.1
    labels, acquired = tradition_labels(
        [(ARM6, circle6), (ARM6, swing6)], seeds=[("c", ARM3, circle3)]
    )
    assert labels[0] == "c" and acquired == [True, False]
    # the threshold is the disparity's: below d_other the swing does not acquire, above it does
    _, acquired = tradition_labels(
        [(ARM6, swing6)], seeds=[("c", ARM3, circle3)], acquired_disparity=d_other + 1e-6
    )
    assert acquired == [True]


def test_two_traditions_each_agent_gets_its_own():
    rng = np.random.default_rng(4)
    d0, d33 = _random_behaviour(rng), _random_behaviour(rng)
    labels, acquired = tradition_labels(
        [(ARM3, d33), (ARM3, d0), (ARM3, np.roll(d0, 2, axis=0))],
        seeds=[("0", ARM3, d0), ("33", ARM3, d33)],
    )
    assert labels == ["33", "0", "0"] and all(acquired)


def test_demonstrators_with_one_behaviour_seed_one_tradition():
    a = _random_behaviour(np.random.default_rng(5))
    lab = TraditionLabeller([("x", ARM3, a), ("y", ARM3, a.copy())])
    assert lab.seed_label == ["x", "x"] and lab.traditions == ["x"]


def test_emergent_labels_are_stable_through_the_run_and_avoid_agent_ids():
    rng = np.random.default_rng(6)
    a, b = _random_behaviour(rng), _random_behaviour(rng)
    lab = TraditionLabeller([("e1", ARM3, _random_behaviour(rng))])
    L = np.array([ARM3, ARM3])
    first, _ = lab.label(np.stack([a, b]), np.array([3, 3]), L)
    second, _ = lab.label(np.stack([np.roll(b, 3, axis=0), a]), np.array([3, 3]), L)
    assert "e1" not in first  # the demonstrator's id is taken
    assert second == [first[1], first[0]]


def test_one_cycle_seen_at_two_phases_is_one_class():
    cycle = np.array([[10, 0, 0], [0, 10, 0], [0, 0, 0], [0, -10, 0], [-10, 0, 0]] * 20)
    labels, _ = tradition_labels([(ARM3, cycle[:72]), (ARM3, cycle[3:75])])
    assert labels[0] == labels[1]


@pytest.mark.parametrize("seed", range(5))
def test_the_classes_are_those_of_behaviour_classes(seed):
    """Same joint count: the same partition as measures.behaviour_classes (independent code)."""
    rng = np.random.default_rng(seed)
    base = [_random_behaviour(rng, T=24) for _ in range(4)]
    cyc = np.array([[10, 0, 0], [0, 0, 10], [0, 0, 0]] * 9)
    behaviours = [np.roll(base[rng.integers(4)], int(rng.integers(24)), axis=0) for _ in range(12)]
    behaviours += [cyc[:24], cyc[1:25], cyc[2:26]]
    labels, _ = tradition_labels([(ARM3, b) for b in behaviours])
    want = behaviour_classes([(ARM3, b) for b in behaviours])

    def pairs(lab):
        return {(i, j) for i in range(len(lab)) for j in range(len(lab)) if lab[i] == lab[j]}

    assert pairs(labels) == pairs(list(want))


def test_cyclic_identity_is_the_best_share_over_every_shift():
    rng = np.random.default_rng(7)
    ref = rng.integers(0, 3, 72)
    rows = np.array([np.roll(ref, k) for k in range(0, 72, 7)] + list(rng.integers(0, 3, (5, 72))))
    rows[3, :10] = (rows[3, :10] + 1) % 3  # a shifted copy with ten ticks changed
    want = [max((row == np.roll(ref, -s)).mean() for s in range(72)) for row in rows]
    got = cyclic_identity(rows, ref)
    assert got.tolist() == want
    assert (got[:11] >= 0.85).all() and got[3] == 62 / 72


def test_labels_of_one_joint_count_do_not_depend_on_the_batches():
    # the model labels the windows of many exposures in one call when every imitator has
    # one joint count (Recorder._labels_of): the codes must be those of one call per batch
    rng = np.random.default_rng(11)
    seed = _random_behaviour(rng)
    pool = [_random_behaviour(rng) for _ in range(4)]
    behs = [
        np.roll(seed, k, axis=0) if k % 4 == 0 else np.roll(pool[k % 3], k, axis=0)
        for k in range(14)
    ]
    behs += [_random_behaviour(rng), behs[1], behs[2]]
    beh = np.array(behs)
    nj = np.full(len(beh), 3)
    lengths = np.tile(ARM3, (len(beh), 1))
    whole = TraditionLabeller([("demo", ARM3, seed)]).label_codes(beh, nj, lengths)
    parts = TraditionLabeller([("demo", ARM3, seed)])
    got = [
        parts.label_codes(beh[a:b], nj[a:b], lengths[a:b])
        for a, b in ((0, 1), (1, 6), (6, 7), (7, 17))
    ]
    assert np.concatenate([c for c, _ in got]).tolist() == whole[0].tolist()
    assert np.concatenate([a for _, a in got]).tolist() == whole[1].tolist()
    assert len(set(whole[0].tolist())) >= 4  # the seed and several emergent classes


# --- the minimal period of the class keys, linear in the exposure length ---------------------
def _brute_period(row) -> int:
    """The smallest ``q <= T // 2`` with ``c[t] = c[t - q]`` for every ``t >= q``, else ``T``."""
    T = len(row)
    for q in range(1, T // 2 + 1):
        if all(row[t] == row[t - q] for t in range(q, T)):
            return q
    return T


@given(
    rows=st.integers(1, 4).flatmap(
        lambda T: st.lists(
            st.lists(st.integers(0, 2), min_size=T, max_size=T) | st.just([0] * (T - 1) + [1]),
            min_size=1,
            max_size=4,
        )
    )
    | st.integers(1, 40).flatmap(
        lambda T: st.lists(
            st.lists(st.integers(0, 2), min_size=T, max_size=T)
            | st.lists(st.integers(0, 1), min_size=1, max_size=5).map(lambda c: (c * T)[:T]),
            min_size=1,
            max_size=4,
        )
    )
)
@settings(max_examples=200, deadline=None)
def test_class_key_periods_agree_with_the_definition(rows):
    from culture_sim.measures.emergent import _class_keys_nb
    from culture_sim.measures.tick_codes import HASH_BASE

    periods, _ = _class_keys_nb(np.array(rows, dtype=np.int64), HASH_BASE)
    assert periods.tolist() == [_brute_period(r) for r in rows]


@pytest.mark.timeout(120)  # a hang guard, not a benchmark: the quadratic search took minutes
def test_class_keys_of_long_aperiodic_rows():
    from culture_sim.measures.emergent import _class_keys_nb
    from culture_sim.measures.tick_codes import HASH_BASE

    T = 100_000
    rows = np.zeros((40, T), dtype=np.int64)
    rows[:, -1] = 1  # 0...01: every shift q matches until the last tick (worst case)
    rows[1::2] = np.tile([2, 0, 1, 0], T // 4)  # and every other row has period 4
    periods, hashes = _class_keys_nb(rows, HASH_BASE)
    assert periods.tolist() == [T, 4] * 20
    assert len(set(hashes[::2].tolist())) == 1 and len(set(hashes[1::2].tolist())) == 1


def _traced_peak(f, *args):
    """``f(*args)`` and the peak of the memory Python allocated while it ran (tracemalloc)."""
    tracemalloc.start()
    try:
        got = f(*args)
        return got, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_narrow_batch_is_labelled_without_a_wide_copy():
    # a model's closed windows are int8: labelling them must not widen the whole batch to
    # int64 (eight times its memory; a large population closes ~10^5 windows at once), and
    # gives the labels of the same batch given as int64
    rng = np.random.default_rng(5)
    A, T = 20_000, 72
    seed = _random_behaviour(rng)
    beh = rng.choice(np.array([-10, 0, 10], dtype=np.int8), size=(A, T, 5))
    nj = np.where(np.arange(A) % 2 == 0, 3, 5)
    beh[nj == 3, :, 3:] = 0
    beh[:50, :, :3] = np.roll(seed, 3, axis=0)  # some acquire the seed
    lengths = np.where(nj[:, None] == 3, [20.0] * 3 + [0.0] * 2, [12.0] * 5)
    want = TraditionLabeller([("demo", ARM3, seed)]).label_codes(beh.astype(np.int64), nj, lengths)
    lab = TraditionLabeller([("demo", ARM3, seed)])
    got, peak = _traced_peak(lab.label_codes, beh, nj, lengths)
    assert got[0].tolist() == want[0].tolist() and got[1].tolist() == want[1].tolist()
    assert got[1][:50:2].all()  # the three-joint ones
    assert peak < beh.nbytes * 8, peak / 1e6  # the int64 copy alone: 57.6 MB (134 before)


def test_traces_of_many_rows_are_measures_traces_read_without_a_wide_copy():
    # traditions' traces are measures' (one trace loop): per row, the fidelity measures'
    # compiled trace of its own joints (negative actions, angles past 360, a still arm), the
    # same floats, and measures.trace's values; an int8 batch is read as it is, not through
    # an int64 copy (11.5 MB here, the batch 1.4 MB)
    from culture_sim.measures.metrics import cos_sin_by_degree, trace, trace_nb
    from culture_sim.measures.traditions import traces_many

    rng = np.random.default_rng(3)
    A, T, step = 4000, 72, 15
    beh = rng.choice(np.array([-step, 0, step], dtype=np.int8), size=(A, T, 5))
    beh[0] = 0
    beh[1, :, 0] = step  # round and round
    nj = rng.integers(1, 6, A)
    lengths = rng.uniform(5, 25, (A, 5))
    cos_sin = cos_sin_by_degree(step)
    want = np.array(
        [
            trace_nb(lengths[a, : nj[a]], beh[a, :, : nj[a]].astype(np.int64), *cos_sin)
            for a in range(A)
        ]
    )
    assert np.allclose(
        want[:50], [trace(lengths[a, : nj[a]], beh[a, :, : nj[a]], step) for a in range(50)]
    )
    traces_many(beh[:1], lengths[:1], nj[:1], step)  # compiled (or loaded) outside the tracing
    got, peak = _traced_peak(traces_many, beh, lengths, nj, step)
    assert got.tobytes() == want.tobytes()
    assert peak < got.nbytes + beh.nbytes, peak / 1e6


@pytest.mark.parametrize("nmax", [3, 5, 41])
def test_window_codes_are_each_rows_base_3_codes_and_distinct_actions(nmax):
    """The closed windows' tick codes (one per tick over each arm's own joints) and distinct
    action counts, made in one compiled pass, equal the per-row definitions: base-3 digits
    of the joint changes (wrapping like int64 beyond 39 joints) and the number of distinct
    actions."""
    from culture_sim.measures.traditions import window_codes

    rng = np.random.default_rng(nmax)
    A, T, step = 40, 25, 10
    nj = rng.integers(1, nmax + 1, A)
    nj[0] = nmax
    beh = rng.integers(-1, 2, (A, T, nmax)) * step
    beh[1] = 0  # one action throughout
    beh[2, :, :] = beh[2, :1, :]
    codes, distinct = window_codes(beh, nj, step)
    w = 3 ** np.arange(nmax, dtype=np.int64)  # (int64 powers wrap beyond 3^39)
    for a in range(A):
        n = nj[a]
        own = beh[a, :, :n]
        expected = (own // step + 1) @ w[:n]
        assert codes[a].tolist() == expected.tolist()
        assert distinct[a] == len({tuple(r) for r in own.tolist()})
    assert distinct[1] == 1 and distinct[2] == 1


def test_window_codes_read_narrow_windows_as_they_are():
    # the closed windows are int8 (int16 for a step over 127): their codes are those of the
    # int64 windows, read without a widened copy (a 4096-row chunk widened was 11.8 MB here,
    # the int8 batch itself 7.2 MB): what is made is the codes and counts
    import culture_sim.measures.traditions as tr

    rng = np.random.default_rng(8)
    A, T = 20_000, 72
    for dtype, step in ((np.int8, 10), (np.int16, 150)):
        beh = rng.choice(np.array([-step, 0, step], dtype=dtype), size=(A, T, 5))
        nj = np.where(np.arange(A) % 2 == 0, 3, 5)
        want = tr.window_codes(beh.astype(np.int64), nj, step)
        tr.window_codes(beh[:1], nj[:1], step)  # compiled (or loaded) outside the tracing
        got, peak = _traced_peak(tr.window_codes, beh, nj, step)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        assert peak < want[0].nbytes + want[1].nbytes + beh.nbytes / 2, peak / 1e6


def test_the_labeller_holds_little_per_single_member_class():
    # a large population has about one emergent class per arm, nearly all held by one arm:
    # the labeller's memory per class (its key, code and label) must stay a few words
    import gc
    import tracemalloc

    rng = np.random.default_rng(3)
    A = 4000
    beh = rng.integers(-1, 2, size=(A, 12, 3)).astype(np.int8) * 10
    nj = np.full(A, 3)
    lengths = np.tile(ARM3, (A, 1))
    lab = TraditionLabeller()
    lab.label_codes(beh[:10], nj[:10], lengths[:10])  # compiled, warm
    gc.collect()
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    codes, _ = lab.label_codes(beh, nj, lengths)
    del _
    gc.collect()
    held = tracemalloc.get_traced_memory()[0] - before - codes.nbytes
    tracemalloc.stop()
    classes = len(set(codes.tolist()))
    assert classes > A * 0.9  # random rows: (nearly) every one its own class
    assert held / classes < 64  # bytes per class (a dict entry and a text: about 180)
    # labels read back as before: e<k> in order of first holder, again when seen again
    again, _ = lab.label_codes(beh[::-1], nj, lengths)
    assert [lab.names[c] for c in again[::-1].tolist()] == [lab.names[c] for c in codes.tolist()]
    assert lab.names[codes[0]] == "e1" and lab.names[-1] == f"e{len(lab.names)}"


def test_the_labels_of_codes_are_the_names_read_one_by_one():
    rng = np.random.default_rng(5)
    a = np.array([[10, 0, 0], [0, 10, 0], [0, 0, 10]] * 4)
    labeller = TraditionLabeller([("demo", ARM3, a)])
    others = (rng.integers(-1, 2, (2, 12, 3)) * 10).astype(np.int64)
    labeller.label(np.concatenate([others, a[None]]), np.full(3, 3), np.full((3, 3), 20.0))
    names = labeller.names
    codes = [2, 0, -1, 1, 2]
    assert len(names) == 3
    assert names.take(codes) == [names[2], "demo", None, names[1], names[2]]
    assert names[1] != names[2] and names[2].startswith("e")
