"""The compiled engine against the readable reference on seeded runs: equal bit for bit.

Every case builds the same population twice, once with ``engine="reference"`` and once with
``engine="fast"``, and compares the exposures rows, the per-tick table, library sizes and final
states exactly (floats with ``==``, NaN equal to NaN).
"""

import math
from collections.abc import Mapping
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from culture_sim.alice import AliceSettings
from culture_sim.alice.imitator import Imitator, make_percept
from culture_sim.model.agents import AgentSpec, EmbodimentSchedule
from culture_sim.model.model import CultureModel
from culture_sim.model.recorder import Recorder
from culture_sim.rabit.arm import Arm, angle_table
from culture_sim.rabit.behaviour import resolve_behaviour
from culture_sim.rabit.metrics import metric_spans

pytest.importorskip("numba")

L3 = (20.0, 20.0, 20.0)
PAT = {k: resolve_behaviour(f"paper.{k}") for k in "abcd"}


def same(a, b) -> bool:
    """Exact equality of records, NaN equal to NaN."""
    if isinstance(a, float) or isinstance(b, float):
        return (
            isinstance(a, float)
            and isinstance(b, float)
            and (a == b or (math.isnan(a) and math.isnan(b)))
        )
    if isinstance(a, Mapping) and isinstance(b, Mapping):  # RunResult.behaviours: a Mapping
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
    return bool(a == b)


def both(specs, graph=None, **kw):
    kw.setdefault("rng", 11)
    out = []
    for engine in ("reference", "fast"):
        m = CultureModel(specs, graph, engine=engine, record_ticks=True, **kw)
        assert m.engine.name == engine
        out.append((m, m.run()))
    return out


def check(specs, graph=None, **kw):
    (mr, rr), (mf, rf) = both(specs, graph, **kw)
    assert len(rr.exposures) == len(rf.exposures) > 0
    for a, b in zip(rr.exposures, rf.exposures, strict=True):
        assert same(a, b), {k: (a[k], b[k]) for k in a if not same(a[k], b[k])}
    assert rr.ticks.keys() == rf.ticks.keys()
    for col in rr.ticks:
        assert same(rr.ticks[col], rf.ticks[col]), col
    idx = np.arange(mr.n_agents)
    kr, ar = mr.engine.library_counts(idx)
    kf, af = mf.engine.library_counts(idx)
    assert kr.tolist() == kf.tolist() and ar.tolist() == af.tolist()
    for i in idx:
        assert mr.engine.state_of(i).tolist() == mf.engine.state_of(i).tolist()
    # the comparison is not vacuous: imitators learned and made errors
    imitators = [i for i, s in enumerate(specs) if not s.is_demonstrator]
    assert kr[imitators].min() > 0
    errors = [r["error"] for r in rr.exposures if r["role"] == "imitator"]
    assert all(e is not None and e >= 0 for e in errors)
    return rr, rf


def imit(lengths=L3, **alice):
    return dict(lengths=tuple(float(x) for x in lengths), alice=AliceSettings.of(alice))


def chain(demo_lengths, behaviour, *arms):
    specs = [AgentSpec("d", tuple(map(float, demo_lengths)), behaviour=behaviour)]
    for k, a in enumerate(arms):
        specs.append(AgentSpec(f"x{k}", **a))
    return specs


AS = {"action": 1, "state": 1}


@pytest.mark.parametrize(
    "alice",
    [
        dict(metric=AS, looseness=0.1),  # §7.1 loose
        dict(metric=AS, looseness=0.0),  # §7.1 exact
        dict(metric=AS, looseness=0.1, proprioception=True),  # §7.3
        dict(metric=AS, looseness=0.0, proprioception=True),
        dict(metric=AS, looseness=0.1, synchronize=False),  # §7.2
        dict(metric={"state": 1, "effect": 1}, looseness=0.1),
        dict(metric={"state": 1, "effect": 1}, looseness=0.0),
        dict(metric={"action": 1, "state": 1, "effect": 2}, looseness=0.2, proposals=3),
        dict(metric={"effect": 1}, looseness=0.05, proposals=2),
        dict(metric=AS, looseness=0.1, proposals=4),
        dict(metric=AS, looseness=0.1, generator="exhaustive"),
        dict(metric={"action": 1}, looseness=0.0, generator="exhaustive"),
    ],
)
def test_single_imitator_settings(alice):
    check(chain(L3, PAT["c"], imit(**alice)), exposures=3)


def test_seed_changes_the_run():
    # guards against comparing two constant outputs
    specs = chain(L3, PAT["c"], imit(metric=AS, looseness=0.1))
    (_, a), _ = both(specs, exposures=2, rng=1)
    (_, b), _ = both(specs, exposures=2, rng=2)
    assert a.ticks["action"] != b.ticks["action"]


@pytest.mark.parametrize(
    "middle,pattern,alice",
    [
        ((10.0,) * 6, "a", dict(metric={"action": 1}, looseness=0.1)),  # 3 -> 6 -> 3
        ((30.0, 30.0), "b", dict(metric={"action": 1}, looseness=0.1)),  # 3 -> 2 -> 3
        ((30.0, 30.0), "b", dict(metric=AS, looseness=0.0)),
        ((10.0,) * 6, "d", dict(metric={"state": 1, "effect": 1}, looseness=0.1, proposals=2)),
    ],
)
def test_chains_of_mixed_joint_counts(middle, pattern, alice):
    check(chain(L3, PAT[pattern], imit(middle, **alice), imit(L3, **alice)), exposures=3)


def test_six_joint_demonstrator_chain():
    fig12 = resolve_behaviour("paper.fig12")
    a = dict(metric={"action": 1}, looseness=0.1)
    check(chain((10.0,) * 6, fig12, imit(L3, **a), imit((10.0,) * 6, **a)), exposures=2)


@pytest.mark.parametrize(
    "lengths",
    [
        [(15.0,) * 4] * 6,
        [(15.0,) * 4] * 3,
        [L3, (10.0,) * 5] * 3,  # Fig. 14: alternating embodiments
    ],
)
def test_rings(lengths):
    a = dict(metric={"action": 1}, looseness=0.1, synchronize=False)
    specs = [AgentSpec(f"r{k}", **imit(ls, **a)) for k, ls in enumerate(lengths)]
    ids = [s.id for s in specs]
    g = nx.DiGraph(list(zip(ids, ids[1:] + ids[:1], strict=True)))
    check(specs, g, exposures=3, ticks_per_exposure=40)


def test_several_in_neighbours_weighted():
    a = dict(metric=AS, looseness=0.1)
    specs = [
        AgentSpec("d1", L3, behaviour=PAT["c"]),
        AgentSpec("d2", L3, behaviour=PAT["a"]),
        AgentSpec("x", **imit((10.0,) * 5, **a)),
        AgentSpec("y", **imit(L3, **a)),
    ]
    g = nx.DiGraph()
    g.add_edge("d1", "x", weight=1.0)
    g.add_edge("d2", "x", weight=3.0)
    g.add_edge("x", "y")
    g.add_edge("d1", "y")
    rr, _ = check(specs, g, exposures=6, rng=5)
    models = {r["model"] for r in rr.exposures if r["agent"] == "x"}
    assert models == {"d1", "d2"}  # attention really switched between models


def test_small_world_population():
    ws = nx.watts_strogatz_graph(40, 4, 0.1, seed=3)
    a = dict(metric={"action": 1}, looseness=0.1)
    embodiments = [L3, (15.0,) * 4, (12.0,) * 5]
    specs = []
    for v in range(40):
        if v in (0, 20):
            specs.append(AgentSpec(f"a{v}", L3, behaviour=PAT["c"]))
        else:
            specs.append(AgentSpec(f"a{v}", **imit(embodiments[v % 3], **a)))
    g = nx.DiGraph()
    for u, v in ws.edges():
        g.add_edge(f"a{u}", f"a{v}")
        g.add_edge(f"a{v}", f"a{u}")
    check(specs, g, exposures=2)


@pytest.mark.parametrize(
    "alice",
    [
        dict(metric={"action": 1}, looseness=0.1),
        dict(metric=AS, looseness=0.1, proprioception=True),
        dict(metric=AS, looseness=0.0, proprioception=True),
        dict(metric={"state": 1, "effect": 1}, looseness=0.0),
    ],
)
def test_embodiment_schedules(alice):
    grow = EmbodimentSchedule(every=1, add=2, until=L3)
    shrink = EmbodimentSchedule(changes=((1, (14.0, 14.0, 14.0)), (3, (20.0, 20.0, 20.0))))
    specs = chain(L3, PAT["d"], imit((14.0,) * 3, **alice), imit(L3, **alice))
    specs[1] = AgentSpec(specs[1].id, specs[1].lengths, alice=specs[1].alice, schedule=grow)
    specs[2] = AgentSpec(specs[2].id, specs[2].lengths, alice=specs[2].alice, schedule=shrink)
    rr, _ = check(specs, exposures=5)
    assert len({r["lengths"] for r in rr.exposures if r["agent"] == "x0"}) > 1


@pytest.mark.parametrize(
    "alice",
    [
        dict(metric={"action": 1}, looseness=0.1),
        dict(metric=AS, looseness=0.0),
        dict(metric=AS, looseness=0.1, proprioception=True),
        dict(metric={"action": 1}, looseness=0.1, generator="exhaustive"),
    ],
)
def test_generational_chain_with_demonstration_exposures(alice):
    specs = chain(
        L3, PAT["b"], imit((30.0, 30.0), **alice), imit(L3, **alice), imit((10.0,) * 6, **alice)
    )
    rr, _ = check(specs, exposures=2, protocol="generational")
    assert max(r["exposure"] for r in rr.exposures) == 2  # the demonstration exposure


def test_generational_tree():
    a = dict(metric={"action": 1}, looseness=0.1)
    specs = [
        AgentSpec("d", L3, behaviour=PAT["a"]),
        AgentSpec("x", **imit(L3, **a)),
        AgentSpec("y", **imit((10.0,) * 6, **a)),
        AgentSpec("z", **imit((30.0, 30.0), **a)),
    ]
    g = nx.DiGraph([("d", "x"), ("x", "y"), ("x", "z")])
    check(specs, g, exposures=2, protocol="generational")


def test_registered_generators_fall_back_to_reference():
    from culture_sim.alice import register_generator
    from culture_sim.alice.generators import GENERATORS, ExhaustiveMechanism

    register_generator("test_kernels_copy", ExhaustiveMechanism())
    try:
        specs = chain(L3, PAT["c"], imit(generator="test_kernels_copy"))
        assert CultureModel(specs, engine="auto").engine.name == "reference"
        with pytest.raises(ValueError):
            CultureModel(specs, engine="fast")
    finally:
        GENERATORS.pop("test_kernels_copy")


def test_reference_reposes_own_states_when_lengths_change():
    # docs/alice.md §4: the own-state distance is mu_state(Li, Si; Li, k_own), both posed with the
    # imitator's current lengths Li.
    cos, sin = angle_table(10)
    imi = Imitator(
        AliceSettings.of(metric=AS, looseness=0.1, proprioception=True), (10.0, 10.0, 10.0)
    )
    imi.state = (30, 340, 0)
    p = make_percept(L3, (10, 0, 0), (10, 0, 0), (0.0, 0.0), metric_spans(L3), cos, sin, 10)
    imi.step(p, [(10, 0, 0)])
    imi.set_lengths((15.0, 12.0, 11.0))
    k = imi.library.keys[0]
    want = Arm((15.0, 12.0, 11.0)).joint_positions((30, 340, 0))
    assert np.allclose(np.array(k.own_pose), want, atol=1e-12)


def _small_world(n=30, seed=4):
    ws = nx.watts_strogatz_graph(n, 4, 0.1, seed=seed)
    a = dict(metric={"action": 1}, looseness=0.1)
    specs = [
        AgentSpec(f"a{v}", L3, behaviour=PAT["c"])
        if v == 0
        else AgentSpec(f"a{v}", **imit([L3, (15.0,) * 4][v % 2], **a))
        for v in range(n)
    ]
    g = nx.DiGraph()
    for u, v in ws.edges():
        g.add_edge(f"a{u}", f"a{v}", weight=1.0 + (u + v) % 3)
        g.add_edge(f"a{v}", f"a{u}")
    return specs, g


@pytest.mark.parametrize("engine", ["reference", "fast"])
def test_results_do_not_depend_on_block_size(engine, monkeypatch):
    # blocks split at any tick give the same run: same draws, same window sums
    specs, g = _small_world()
    whole = CultureModel(specs, g, exposures=2, engine=engine, rng=3, record_ticks=True).run()
    monkeypatch.setattr(CultureModel, "max_block_cells", 7 * len(specs))
    split = CultureModel(specs, g, exposures=2, engine=engine, rng=3, record_ticks=True).run()
    assert same(whole.exposures, split.exposures)
    assert same(whole.ticks, split.ticks)


def test_measures_off_leaves_only_the_fidelity_columns_empty():
    from culture_sim.model.model import EXPOSURE_COLUMNS

    specs, g = _small_world()
    on = CultureModel(specs, g, exposures=2, rng=3).run()
    off = CultureModel(specs, g, exposures=2, rng=3, measures=False).run()
    from culture_sim.measures import FIDELITY_COLUMNS

    fidelity = [*FIDELITY_COLUMNS, "phase_identity_to_origin"]  # the per-window measures
    assert any(r["trace_distance_to_model"] is not None for r in on.exposures)
    rest = [c for c in EXPOSURE_COLUMNS if c not in fidelity]
    for a, b in zip(on.exposures, off.exposures, strict=True):
        assert all(b[c] is None for c in fidelity)
        assert same({c: a[c] for c in rest}, {c: b[c] for c in rest})
    assert off.summary["traditions"] is None and on.summary["traditions"] is not None


# --- transmission rules, copy noise and turnover ---------------------------------------------
@pytest.mark.parametrize(
    "transmission,turnover",
    [
        (dict(choice="uniform"), None),
        (dict(choice="conformist", conformity=3.0), None),
        (dict(choice="conformist", conformity=0.5, noise=0.05), None),
        (dict(choice="prestige", prestige_exponent=2.0), None),
        (dict(choice="success", selectivity=5.0), None),
        (dict(noise=0.2), None),
        (dict(choice="conformist", conformity=2.0), dict(every=1, fraction=0.3)),
        (dict(noise=0.1), dict(every=1, count=5, who="random", embodiment="population")),
    ],
)
def test_transmission_rules_noise_and_turnover(transmission, turnover):
    from culture_sim.model.transmission import TransmissionSettings, TurnoverSettings

    ws = nx.watts_strogatz_graph(30, 4, 0.2, seed=5)
    a = dict(metric={"action": 1}, looseness=0.1)
    embodiments = [L3, (15.0,) * 4, (12.0,) * 5]
    t = TransmissionSettings(**transmission)
    specs = []
    for v in range(30):
        if v in (0, 15):
            specs.append(AgentSpec(f"a{v}", L3, behaviour=PAT["b" if v else "c"]))
        else:
            specs.append(AgentSpec(f"a{v}", **imit(embodiments[v % 3], **a), transmission=t))
    g = nx.DiGraph()
    for u, v in ws.edges():
        g.add_edge(f"a{u}", f"a{v}")
        g.add_edge(f"a{v}", f"a{u}")
    tv = None
    if turnover is not None:
        tv = TurnoverSettings(**turnover, embodiments=tuple((e, 1.0) for e in embodiments))
    rr, _ = check(specs, g, exposures=3, turnover=tv)
    if turnover is not None:
        assert any(r["birth"] > 0 for r in rr.exposures)


# --- beyond the 2004 paper: correspondence mappings and the history mechanism ---------------
BEYOND = [
    dict(metric=AS, looseness=0.1, correspondence="mirror"),
    dict(metric={"action": 1, "state": 1, "effect": 1}, looseness=0.1, correspondence="mirror"),
    dict(metric=AS, looseness=0.0, correspondence={"matrix": [[1, 2, 0], [0, 1, 0], [0, 1, 3]]}),
    dict(metric={"state": 1, "effect": 1}, looseness=0.1, correspondence={"partial": [1, 3]}),
    dict(metric=AS, looseness=0.1, history=1),
    dict(metric={"action": 1, "state": 1, "effect": 1}, looseness=0.1, history=3, proposals=3),
    dict(metric={"effect": 1}, looseness=0.05, history=2, proposals=2, synchronize=False),
    dict(metric=AS, looseness=0.1, history=2, correspondence="mirror", proprioception=True),
]


@pytest.mark.parametrize("alice", BEYOND)
def test_beyond_single_imitator(alice):
    check(chain(L3, PAT["c"], imit(**alice)), exposures=3)


@pytest.mark.parametrize(
    "corr", ["proportional", "one_to_one", "one_to_many", "many_to_one", "mirror"]
)
def test_beyond_chain_of_mixed_joint_counts(corr):
    a = dict(metric={"action": 1, "effect": 1}, looseness=0.1, correspondence=corr, history=1)
    check(chain(L3, PAT["b"], imit((30.0, 30.0), **a), imit(L3, **a)), exposures=3)
    check(
        chain(L3, PAT["a"], imit((10.0,) * 6, **a), imit(L3, **a)),
        exposures=2,
        protocol="generational",
    )


@pytest.mark.parametrize("granularity", [1, 2])
def test_history_with_copy_noise(granularity):
    # the memory holds the chosen actions (Imitator.step records them before the engine's copy
    # noise); the compiled engine used to remember the noisy ones
    from culture_sim.model.transmission import TransmissionSettings

    a = imit(metric=AS, looseness=0.1, history=2, granularity=granularity)
    specs = chain(L3, PAT["c"], {**a, "transmission": TransmissionSettings(noise=0.3)})
    check(specs, exposures=3)


def test_beyond_embodiment_schedule_restarts_the_history():
    grow = EmbodimentSchedule(every=1, add=2, until=(20.0, 20.0, 20.0))
    a = imit((10.0, 10.0, 10.0), metric=AS, looseness=0.1, history=2)
    check(chain(L3, PAT["d"], {**a, "schedule": grow}), exposures=4)


# --- granularity: segments of model actions answered by sequences ----------------------------
GRANULARITY = [
    dict(metric=AS, looseness=0.1, granularity=2),
    dict(metric=AS, looseness=0.0, granularity=2),
    dict(metric=AS, looseness=0.1, granularity=5),  # 72 = 14 x 5 + a segment of 2
    dict(metric=AS, looseness=0.1, granularity={"model": 4, "match": "end"}, proposals=3),
    dict(metric={"action": 1}, looseness=0.0, granularity={"model": 2, "imitator": 3}),
    dict(
        metric={"action": 1, "state": 1, "effect": 1},
        looseness=0.1,
        granularity={"model": 3, "imitator": 2, "match": "end"},
        proposals=3,
    ),
    dict(metric={"state": 1, "effect": 1}, looseness=0.0, granularity={"model": 1, "imitator": 3}),
    dict(metric={"effect": 1}, looseness=0.05, granularity=7, proposals=2, synchronize=False),
    dict(metric=AS, looseness=0.1, granularity=5, proprioception=True),
    dict(metric=AS, looseness=0.0, granularity=3, proprioception=True),
    dict(
        metric=AS, looseness=0.1, granularity={"model": 2, "imitator": 4}, correspondence="mirror"
    ),
    dict(metric={"action": 1}, looseness=0.0, generator="exhaustive", granularity=2),
    dict(
        metric={"action": 1},
        looseness=0.0,
        generator="exhaustive",
        granularity={"model": 1, "imitator": 2, "match": "end"},
    ),
    # the history mechanism over segments
    dict(metric=AS, looseness=0.1, granularity=2, history=1, proposals=2),
    dict(
        metric={"action": 1, "state": 1, "effect": 1},
        looseness=0.1,
        granularity={"model": 3, "imitator": 2, "match": "end"},
        history=2,
        proposals=3,
    ),
    dict(
        metric={"action": 1, "effect": 1},
        looseness=0.0,
        granularity={"model": 2, "imitator": 4},
        correspondence="mirror",
        history=3,
        synchronize=False,
    ),
]


@pytest.mark.parametrize("alice", GRANULARITY)
def test_granularity_single_imitator(alice):
    check(chain(L3, PAT["c"], imit(**alice)), exposures=3)


@pytest.mark.parametrize(
    "first,second",
    [
        ({"model": 2, "imitator": 3}, 1),  # the last arm reads sums of several actions a tick
        ({"model": 1, "imitator": 4, "match": "end"}, 3),
        (3, {"model": 5, "imitator": 2}),
    ],
)
def test_granularity_chains_of_mixed_joint_counts(first, second):
    a = dict(metric={"action": 1, "state": 1}, looseness=0.1, proposals=2)
    specs = chain(
        L3,
        PAT["b"],
        imit((30.0, 30.0), **a, granularity=first),
        imit(L3, **a, granularity=second, history=2),
    )
    check(specs, exposures=3)
    check(specs, exposures=2, protocol="generational")  # demonstration exposures too


def test_granularity_ring_with_windows_not_a_multiple_of_k():
    a = dict(metric={"action": 1}, looseness=0.1, synchronize=False, granularity=3)
    specs = [AgentSpec(f"r{k}", **imit(ls, **a)) for k, ls in enumerate([L3, (15.0,) * 4] * 2)]
    ids = [s.id for s in specs]
    g = nx.DiGraph(list(zip(ids, ids[1:] + ids[:1], strict=True)))
    check(specs, g, exposures=3, ticks_per_exposure=40)


def test_granularity_embodiment_schedule_noise_and_turnover():
    from culture_sim.model.transmission import TransmissionSettings, TurnoverSettings

    grow = EmbodimentSchedule(every=1, add=2, until=L3)
    a = dict(
        metric=AS,
        looseness=0.1,
        proprioception=True,
        granularity={"model": 2, "imitator": 3},
        history=1,
    )
    specs = chain(L3, PAT["d"], imit((14.0,) * 3, **a), imit(L3, **a))
    specs[1] = AgentSpec(specs[1].id, specs[1].lengths, alice=specs[1].alice, schedule=grow)
    t = TransmissionSettings(noise=0.2)
    specs[2] = AgentSpec(specs[2].id, specs[2].lengths, alice=specs[2].alice, transmission=t)
    rr, _ = check(specs, exposures=4)
    assert len({r["lengths"] for r in rr.exposures if r["agent"] == "x0"}) > 1
    # turnover: naive learners take over, mixed with single-action imitators
    ws = nx.watts_strogatz_graph(16, 4, 0.2, seed=5)
    specs = [AgentSpec("a0", L3, behaviour=PAT["c"])]
    for v in range(1, 16):
        g = 2 if v % 2 else 1
        specs.append(
            AgentSpec(f"a{v}", **imit(L3, metric={"action": 1}, looseness=0.1, granularity=g))
        )
    graph = nx.DiGraph()
    for u, v in ws.edges():
        graph.add_edge(f"a{u}", f"a{v}")
        graph.add_edge(f"a{v}", f"a{u}")
    tv = TurnoverSettings(every=1, fraction=0.3, embodiments=((L3, 1.0),))
    rr, _ = check(specs, graph, exposures=3, turnover=tv)
    assert any(r["birth"] > 0 for r in rr.exposures)


def test_action_distance_table_holds_the_reference_distances():
    # each entry is the reference's posed_distance of two unit actions posed from the
    # outstretched state with its pose(), rows by embodiment in the order they were met; the
    # unit actions' poses are pose()'s
    from culture_sim.alice.library import pose, posed_distance

    a = dict(metric={"action": 1}, looseness=0.1)
    specs = chain(L3, PAT["a"], imit((30.0, 30.0), **a), imit((12.0,) * 5, **a))
    m = CultureModel(specs, None, engine="fast", exposures=1, rng=1)
    m.run()
    geo, step = m.engine.geometry, m.engine.step
    cos, sin = angle_table(step)
    embodiments = list(m.engine._emb_ids)
    assert [len(x) for x in embodiments] == [3, 2, 5]
    assert geo.eoff.tolist() == [0, 27, 36] and geo.dtab.shape == (279, 279)
    rng = np.random.default_rng(0)

    def posed(lengths):  # the poses of some unit actions (all of them for up to 3 joints)
        n = len(lengths)
        codes = range(3**n) if n <= 3 else rng.choice(3**n, 40, replace=False)
        digits = {c: [((c // 3**q) % 3 - 1) * step for q in range(n)] for c in codes}
        return {c: pose(lengths, d, cos, sin, step) for c, d in digits.items()}

    poses = [posed(x) for x in embodiments]
    for e, pe in enumerate(poses):
        for c, p in pe.items():  # what a key of that action would hold, in the kernel's layout
            row = geo.upose[geo.eoff[e] + c]
            assert (
                row[: 2 * len(p)].tolist() == [v for xy in p for v in xy]
                and not row[2 * len(p) :].any()
            )
        for f, pf in enumerate(poses):
            for ca, pa in pe.items():
                for cb, pb in pf.items():
                    got = geo.dtab[geo.eoff[e] + ca, geo.eoff[f] + cb]
                    assert got == posed_distance(pa, pb), (e, ca, f, cb)


@pytest.mark.parametrize("limit", [None, 0, 63])
def test_action_terms_without_the_table(limit, monkeypatch):
    # the kernel poses and measures an action term itself where the table has no row: a
    # model that sums several actions a tick (granularity), a table off from the start
    # (limit 0) or outgrown by an embodiment change (63 rows: the first three embodiments)
    from culture_sim.engine.fast import FastEngine

    sizes = []
    tabulate = FastEngine._tabulate

    def spy(self):
        tabulate(self)
        sizes.append(self.geometry.dtab.shape[0])

    monkeypatch.setattr(FastEngine, "_tabulate", spy)
    if limit is not None:
        monkeypatch.setattr(FastEngine, "max_table_rows", limit)
    a = dict(metric=AS, looseness=0.1, proposals=2)
    grow = EmbodimentSchedule(every=1, add=2, until=L3)
    specs = chain(
        L3,
        PAT["b"],
        imit((30.0, 30.0), **a, granularity={"model": 2, "imitator": 3}),
        imit((14.0,) * 3, **a),
    )
    specs[2] = AgentSpec(specs[2].id, specs[2].lengths, alice=specs[2].alice, schedule=grow)
    check(specs, exposures=4)
    assert sizes == {None: [63, 90, 117], 0: [0, 0, 0], 63: [63, 0, 0]}[limit]


def test_full_key_pools_are_packed_before_they_grow():
    # segments moved to the top (doubled) leave their old rows behind: a full pool packs the
    # held segments down over them, each agent's rows unchanged and in order
    from culture_sim.engine.kernels.library import key_room

    rng = np.random.default_rng(2)
    kcap = np.array([8, 0, 16, 8, 32], dtype=np.int64)
    kbase = np.array([40, 0, 8, 120, 64], dtype=np.int64)  # rows 0-7, 24-39, 48-63 unused
    top = np.array([128, 0], dtype=np.int64)
    ki = np.zeros((128, 5), np.int32)
    kf = np.zeros((128, 10))
    ki[:128] = rng.integers(1, 99, (128, 5))
    kf[:128] = rng.random((128, 10))
    held = {
        a: (ki[kbase[a] : kbase[a] + kcap[a]].copy(), kf[kbase[a] : kbase[a] + kcap[a]].copy())
        for a in range(5)
        if kcap[a]
    }
    ki2, kf2 = key_room(ki, kf, kbase, kcap, top, 16)
    assert top[0] == kcap.sum() == 64 and ki2.shape[0] >= 64 + 16
    order = [a for a in np.argsort([40, 0, 8, 120, 64], kind="stable") if kcap[a]]
    assert [kbase[a] for a in order] == [0, 16, 24, 56]  # pool order kept
    for a, (rows_i, rows_f) in held.items():
        assert np.array_equal(ki2[kbase[a] : kbase[a] + kcap[a]], rows_i)
        assert np.array_equal(kf2[kbase[a] : kbase[a] + kcap[a]], rows_f)
    assert not ki2[64:].any() and not kf2[64:].any()
    # few rows left behind: the pools grow instead, nothing moves
    kbase2 = kbase.copy()
    top[0] = ki2.shape[0]
    kcap[4] = ki2.shape[0] - 32
    ki3, _ = key_room(ki2, kf2, kbase, kcap, top, 8)
    assert ki3.shape[0] >= top[0] + 8 and np.array_equal(kbase, kbase2)


def _population_run(tmp_path, monkeypatch, n=400, ticks=12, spy_fold=None):
    """The benchmarks' Watts-Strogatz population (two embodiments) at ``n`` arms, as
    ``culture-sim run`` builds it, run in blocks of ``ticks``; each kernel call's pools noted.
    """
    import culture_sim.engine.fast as fast

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1]))  # benchmarks/
    from benchmarks.cli import population_scenario
    from culture_sim.scenario.build import build_model
    from culture_sim.scenario.load import load_scenario
    from culture_sim.scenario.runs import expand_runs

    moved, kernel = [], fast.run_block

    def spy(*args):
        lib = args[6]  # run_block(ticks, uniforms, out, ar, mo, st, lib, ...)
        ki, kf, ap = kernel(*args)
        moved.append((ki is not lib.ki, kf is not lib.kf, ap is not lib.ap))
        return ki, kf, ap

    monkeypatch.setattr(fast, "run_block", spy)
    path = tmp_path / "population.yaml"
    path.write_text(population_scenario(n, [[20, 20, 20], [12, 12, 12, 12, 12]], 3))
    monkeypatch.setattr(CultureModel, "max_block_cells", ticks * n)
    model = build_model(expand_runs(load_scenario(str(path)))[0], collect=False)
    model.run()
    return model, moved


def test_library_pools_do_not_grow_inside_a_block(tmp_path, monkeypatch):
    # growing a pool inside the kernel copies it (the old and the new pool at once, the new
    # one written in full): a large population's largest passing peak. The pools are
    # reserved and, if need be, grown between blocks instead
    _, moved = _population_run(tmp_path, monkeypatch)
    assert len(moved) > 5
    assert not any(any(m) for m in moved)


def test_key_pools_are_packed_between_blocks(tmp_path, monkeypatch):
    # the rows moved segments leave behind are packed away between blocks, not only when a
    # pool is full (reserved pools seldom are): the rows in use stay within a third above
    # the rows held, plus what one block adds
    model, _ = _population_run(tmp_path, monkeypatch)
    lib = model.engine.library
    held = int(lib.kcap.sum())
    assert held > 0
    assert lib.top[0] <= held * 4 / 3 + 12 * len(lib.kcap)


def test_tabulated_keys_hold_no_action_pose(tmp_path, monkeypatch):
    # a key whose model action has a row of the action distance table needs only its
    # integer columns (embodiment, joints, action segment, table row: K_FIXED int32): the
    # action's pose is the same for every key of that row, so it is held once per table
    # row, not in every key row (it was 10 float64 for 5-joint arms, 80 bytes a row: with
    # about 20 key rows per arm, 1.6 KB per arm of the benchmarks' 10^5-arm population)
    from culture_sim.engine.kernels.layout import K_AIDX, K_FIXED

    model, _ = _population_run(tmp_path, monkeypatch)
    lib = model.engine.library
    rows = np.concatenate(
        [np.arange(b, b + c) for b, c in zip(lib.kbase, lib.kcount, strict=True) if c]
    )
    assert len(rows) > len(lib.kbase) and (lib.ki[rows, K_AIDX] >= 0).all()
    per_row = lib.ki.itemsize * lib.ki.shape[1] + lib.kf.itemsize * lib.kf.shape[1]
    assert per_row <= K_FIXED * 4


def test_arm_state_without_the_history_mechanism_holds_no_history():
    # per arm the engine's motion needs its state, the previous tick's action, state and
    # effect, and the history's count and embodiment (int64 / float64 each); the history's
    # remembered ticks only with alice.history (they took 112 bytes an arm of 5 joints)
    from culture_sim.engine.fast import FastEngine

    specs = chain(L3, PAT["a"], imit((12.0,) * 5, metric=AS, looseness=0.1))
    m = CultureModel(specs, None, engine="fast", exposures=1, rng=1)
    assert isinstance(m.engine, FastEngine)
    nmax = m.n_max
    per_arm = sum(a.nbytes for a in m.engine.motion) / m.n_agents
    assert per_arm <= (3 * nmax + 2 + 2) * 8


def test_closed_windows_keep_the_buffers_dtype(tmp_path, monkeypatch):
    # the windows closed between blocks or inside one (by the kernel's fold) wait to be
    # written in the window buffers' narrow dtype (int8 for a 10-degree step), not widened
    # to int64 (eight times the memory of a batch)
    got = []
    queue = Recorder._queue

    def spy(self, batches):
        batches = list(batches)
        got.extend((self.windows.beh.dtype, b["beh"].dtype, len(b["beh"])) for b in batches)
        return queue(self, batches)

    monkeypatch.setattr(Recorder, "_queue", spy)
    _population_run(tmp_path, monkeypatch, n=100, ticks=30)
    assert sum(k for _, _, k in got) >= 3 * 95  # every imitator's 3 windows
    assert all(out == buf == np.int8 for buf, out, _ in got)


def test_rows_and_last_behaviours_share_each_embodiments_lengths(tmp_path, monkeypatch):
    # a population has few embodiments and many windows: each embodiment's lengths are held
    # as one tuple (the last behaviours) and one text (the rows), not one per window
    model, _ = _population_run(tmp_path, monkeypatch, n=100, ticks=30)
    last = model.last_behaviours.values()
    assert len({id(lengths) for lengths, _ in last}) == len({lengths for lengths, _ in last}) == 2
    texts = model.datacollector.tables["exposures"]["lengths"]
    assert len(texts) > 200 and len({id(t) for t in texts}) == len(set(texts)) == 2


# --- learners that start knowing a behaviour (AgentSpec.initial of an ALICE learner) --------
KNOWN = [
    dict(metric=AS, looseness=0.0),
    dict(metric=AS, looseness=0.1),
    dict(metric=AS, looseness=0.1, proprioception=True),
    dict(metric=AS, looseness=0.0, proprioception=True),
    dict(metric={"state": 1, "effect": 1}, looseness=0.0),
    dict(metric={"action": 1, "state": 1, "effect": 1}, looseness=0.2, proposals=3),
    dict(metric=AS, looseness=0.1, history=2, correspondence="mirror"),
    dict(metric=AS, looseness=0.1, granularity=2),
    dict(metric=AS, looseness=0.0, granularity={"model": 4, "imitator": 4, "match": "end"}),
    dict(metric=AS, looseness=0.1, granularity=5, proprioception=True),
]


def knowing(behaviour, label, lengths=L3, **alice):
    return AgentSpec("k", **imit(lengths, **alice), initial=behaviour, initial_label=label)


@pytest.mark.parametrize("alice", KNOWN)
def test_learners_knowing_a_behaviour(alice):
    # one learner knows (c) and watches a demonstrator of (b); another watches it
    specs = chain(L3, PAT["b"], imit(**alice)) + [knowing(PAT["c"], "paper.c", **alice)]
    g = nx.DiGraph([("d", "x0"), ("d", "k"), ("k", "x0")])
    rr, _ = check(specs, g, exposures=3)
    first = next(r for r in rr.exposures if r["agent"] == "k" and r["exposure"] == 0)
    assert first["library_keys"] > 0


def test_knowing_learners_of_several_embodiments_in_a_generational_chain():
    a = dict(metric=AS, looseness=0.1, proposals=2)
    four = resolve_behaviour("[10,0,0,10]^6 [0,-10,0,0]^6")
    specs = [
        AgentSpec("d", L3, behaviour=PAT["a"][:12]),
        knowing(four, "four", (15.0,) * 4, **a),
        AgentSpec("x", **imit((30.0, 30.0), **a), initial=four[:, :2], initial_label="two"),
    ]
    g = nx.DiGraph([("d", "k"), ("k", "x")])
    check(specs, g, exposures=2, ticks_per_exposure=12)
    check(specs, g, exposures=2, ticks_per_exposure=12, protocol="generational")
