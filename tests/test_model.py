"""The paper's qualitative results and the model's guarantees, on seeded runs."""

import networkx as nx
import numpy as np
import pytest
from held import freed_by_dropping

from culture_sim import CultureModel
from culture_sim.alice import AliceSettings
from culture_sim.model import AgentSpec, ArmAgent
from culture_sim.model.results import Results
from culture_sim.rabit.behaviour import resolve_behaviour

PAPER_METRIC = {"action": 1, "state": 1}  # §7: 1/2 action + 1/2 state


def section7_curve(engine="auto", **settings):
    """Mean error per exposure over 10 runs of the §7 setting (docs/alice.md §9)."""
    alice = AliceSettings.of({"metric": PAPER_METRIC, "looseness": 0.1, **settings})
    curves = []
    for seed in range(10):
        arms = [
            AgentSpec("model0", (20, 20, 20), resolve_behaviour("paper.c")),
            AgentSpec("imitator0", (20, 20, 20), alice=alice),
        ]
        result = CultureModel(arms, exposures=10, rng=seed, engine=engine).run()
        curves.append([r["error"] for r in result.exposures if r["agent"] == "imitator0"])
    return np.mean(curves, axis=0)


@pytest.fixture(scope="module")
def loose_sync():
    return section7_curve()


@pytest.mark.xdist_group("model")
def test_loose_matching_beats_exact(loose_sync):  # §7.1
    ratio = loose_sync / section7_curve(looseness=0.0)
    assert np.all(ratio < 1)
    assert ratio[-3:].mean() < ratio[:3].mean()  # the ratio trends down


@pytest.mark.xdist_group("model")
def test_synchronisation_beats_none(loose_sync):  # §7.2
    ratio = loose_sync / section7_curve(synchronize=False)
    assert ratio[0] == pytest.approx(1.0)  # same seed, no reset yet
    assert np.all(ratio[1:] < 1)
    assert ratio[-3:].mean() < ratio[1:4].mean()


@pytest.mark.xdist_group("model")
def test_proprioceptive_keys_are_slower_early(loose_sync):  # §7.3
    ratio = section7_curve(proprioception=True) / loose_sync
    assert np.all(ratio[:3] > 1)


def chain(lengths, behaviour, exposures, seed, protocol="concurrent", proposals=1):
    alice = AliceSettings.of({"metric": {"action": 1}, "looseness": 0.1, "proposals": proposals})
    arms = [AgentSpec("model0", lengths[0], resolve_behaviour(behaviour))]
    arms += [AgentSpec(f"imitator{k}", L, alice=alice) for k, L in enumerate(lengths[1:])]
    return CultureModel(arms, exposures=exposures, rng=seed, protocol=protocol).run()


@pytest.mark.parametrize("protocol", ["concurrent", "generational"])
def test_chain_3_6_3_transmits_the_original_actions(protocol):  # §8.1, Fig. 11
    # 10 proposals x 20 exposures give each key 7,200 draws among the 6-joint arm's 729
    # actions: missing the exact correspondence has a chance of about 5e-5 per key, so the
    # test does not depend on lucky seeds (with 1 proposal x 30 exposures, 1 seed in 10 fails).
    for seed in range(3):
        result = chain(
            [(20, 20, 20), (10,) * 6, (20, 20, 20)], "paper.a", 20, seed, protocol, proposals=10
        )
        lengths, actions = result.behaviours["imitator1"]
        origin = resolve_behaviour("paper.a")
        assert np.array_equal(actions, origin), f"seed {seed}"


def ring(n, lengths, seed, exposures=40):
    alice = AliceSettings.of({"metric": {"action": 1}, "synchronize": False})
    arms = [AgentSpec(f"a{i}", lengths, alice=alice) for i in range(n)]
    ids = [a.id for a in arms]
    graph = nx.DiGraph([(ids[i - 1], ids[i]) for i in range(n)])  # each observes the one before
    return CultureModel(arms, graph, exposures=exposures, rng=seed).run()


def test_ring_of_six_converges_to_one_shared_repeated_action():  # §8.2, Fig. 13
    converged = 0
    for seed in range(6):
        result = ring(6, (15, 15, 15, 15), seed)
        if result.summary["converged_tick"] is None:
            continue
        converged += 1
        last = {tuple(actions[-1]) for _, actions in result.behaviours.values()}
        assert len(last) == 1, f"seed {seed}: arms repeat different actions {last}"
        for _, actions in result.behaviours.values():
            assert len(np.unique(actions[-10:], axis=0)) == 1
    assert converged >= 3


def test_same_seed_same_bits_other_seed_other_run():
    a = chain([(20, 20, 20), (30, 30), (20, 20, 20)], "paper.b", 3, seed=11)
    b = chain([(20, 20, 20), (30, 30), (20, 20, 20)], "paper.b", 3, seed=11)
    c = chain([(20, 20, 20), (30, 30), (20, 20, 20)], "paper.b", 3, seed=12)
    assert a.exposures == b.exposures
    assert a.exposures != c.exposures


def test_results_do_not_depend_on_the_order_agents_are_stepped():
    def run(reverse):
        alice = AliceSettings.of({"metric": PAPER_METRIC})
        arms = [AgentSpec("model0", (20, 20, 20), resolve_behaviour("paper.c"))]
        arms += [AgentSpec(f"i{k}", (20, 20, 20), alice=alice) for k in range(4)]
        model = CultureModel(arms, exposures=2, rng=5, engine="reference")
        if reverse:
            model.engine.order.reverse()
        return model.run().exposures

    assert run(False) == run(True)


def test_agents_are_mesa_agents_and_exposures_are_collected():
    result_model = CultureModel(
        [
            AgentSpec("m", (20, 20, 20), resolve_behaviour("paper.d")),
            AgentSpec("i", (10, 10, 10), alice=AliceSettings()),
        ],
        exposures=2,
        rng=0,
    )
    assert all(isinstance(a, ArmAgent) for a in result_model.agents)
    assert [a.role for a in result_model.arms] == ["demonstrator", "imitator"]
    result_model.run()
    df = result_model.datacollector.get_table_dataframe("exposures")
    assert len(df) == 4 and set(df["exposure"]) == {0, 1}
    assert result_model.arms[1].library_size[0] >= 1


def test_chain_depth_lags_and_generations():
    result = chain([(20, 20, 20), (20, 20, 20), (20, 20, 20)], "paper.a", 2, seed=0)
    gens = {r["agent"]: r["generation"] for r in result.exposures}
    assert gens == {"model0": 0, "imitator0": 1, "imitator1": 2}
    models = {r["agent"]: r["model"] for r in result.exposures}
    assert models["imitator1"] == "imitator0"


def test_embodiment_schedule_changes_lengths_at_exposure_boundaries():
    from culture_sim.model import EmbodimentSchedule

    arms = [
        AgentSpec("m", (20, 20, 20), resolve_behaviour("paper.d")),
        AgentSpec(
            "i",
            (10, 10, 10),
            alice=AliceSettings(),
            schedule=EmbodimentSchedule(every=2, add=1, until=(20, 20, 20)),
        ),
    ]
    rows = CultureModel(arms, exposures=6, rng=0).run().exposures
    seen = [r["lengths"] for r in rows if r["agent"] == "i"]
    assert seen == ["10|10|10", "10|10|10", "11|11|11", "11|11|11", "12|12|12", "12|12|12"]


def test_invalid_populations_are_refused():
    alice = AliceSettings()
    with pytest.raises(ValueError, match="duplicate"):
        CultureModel([AgentSpec("a", (1,), np.array([[10]])), AgentSpec("a", (1,))])
    with pytest.raises(ValueError, match="observes nobody"):
        CultureModel(
            [AgentSpec("a", (1,), np.array([[10]])), AgentSpec("b", (1,), alice=alice)],
            nx.DiGraph([("b", "a")]),
        )
    cyc = nx.DiGraph([("m", "a"), ("a", "b"), ("b", "a")])
    with pytest.raises(ValueError, match="cycle"):
        CultureModel(
            [AgentSpec("m", (1,), np.array([[10]])), AgentSpec("a", (1,)), AgentSpec("b", (1,))],
            cyc,
            protocol="generational",
        )
    with pytest.raises(ValueError, match="joint changes"):
        CultureModel([AgentSpec("m", (1, 1), np.array([[10]])), AgentSpec("a", (1,))])


def _batched_and_one_by_one(arms, graph=None, **kw):
    """The same run twice: windows written in batches (default) and each as it closes."""
    runs = []
    for every_window in (False, True):
        model = CultureModel(arms, graph, rng=0, **kw)
        if every_window:
            model.max_closed_cells = 0
        runs.append(model.run())
    return runs


@pytest.mark.parametrize("case", ["one joint count", "two joint counts", "conformist"])
def test_windows_written_in_batches_give_the_rows_of_each_window_written_at_once(case):
    from test_kernels import same

    from culture_sim.model.transmission import TransmissionSettings

    alice = AliceSettings.of({"metric": {"action": 1}, "looseness": 0.1})
    # with two joint counts the labeller's classes depend on its batches: they must not merge
    lengths = [(20, 20, 20), (30, 30)] * 3 if case == "two joint counts" else [(20, 20, 20)] * 6
    bias = {"choice": "conformist", "conformity": 5.0} if case == "conformist" else {}
    arms = [AgentSpec("m0", (20, 20, 20), resolve_behaviour("paper.b"))]
    arms += [AgentSpec("m1", (20, 20, 20), resolve_behaviour("paper.c"))]
    arms += [
        AgentSpec(f"i{k}", L, alice=alice, transmission=TransmissionSettings(**bias))
        for k, L in enumerate(lengths)
    ]
    # a ring of imitators watched by both demonstrators: windows close at several ticks
    ids = [a.id for a in arms[2:]]
    graph = nx.DiGraph([("m0", ids[0]), ("m1", ids[0]), ("m1", ids[2])])
    graph.add_edges_from(zip(ids, ids[1:] + ids[:1], strict=True))
    graph.add_edges_from((j, ids[0]) for j in ids[2:])  # the conformist rule: classes to count
    batched, each = _batched_and_one_by_one(arms, graph, exposures=8)
    assert same(batched.exposures, each.exposures)
    assert same(batched.summary, each.summary)
    assert same(batched.tables, each.tables)
    assert same(batched.behaviours, each.behaviours)
    assert len({r["tradition"] for r in batched.exposures}) > 2  # emergent classes too


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_the_largest_step_is_recorded_exactly(engine):
    """Actions of the largest step (180 degrees) come back whole from the window buffers."""
    script = np.array([[180, 0, -180], [0, 180, 0], [-180, -180, 180]] * 4)
    arms = [
        AgentSpec("model0", (20, 20, 20), script),
        AgentSpec("imitator0", (20, 20, 20), alice=AliceSettings.of({"metric": PAPER_METRIC})),
    ]
    model = CultureModel(arms, exposures=2, step=180, rng=3, engine=engine)
    result = model.run()
    lengths, actions = result.behaviours["model0"]
    assert actions.tolist() == script.tolist()
    _, learned = result.behaviours["imitator0"]
    assert set(np.unique(learned).tolist()) <= {-180, 0, 180}
    assert any(r["action_identity_to_model"] is not None for r in result.exposures)


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_last_behaviours_are_the_last_exposures_actions_kept_in_int16(engine):
    # one small array per agent for the whole run (10^6 agents): degrees fit 16 bits
    alice = AliceSettings.of({"metric": PAPER_METRIC, "looseness": 0.1})
    arms = [AgentSpec("model0", (20, 20, 20), resolve_behaviour("paper.c"))]
    arms += [
        AgentSpec(f"imitator{k}", L, alice=alice) for k, L in enumerate([(20,) * 3, (12,) * 5])
    ]
    graph = nx.DiGraph([("model0", "imitator0"), ("imitator0", "imitator1")])
    result = CultureModel(arms, graph, exposures=2, rng=4, engine=engine, record_ticks=True).run()
    ticks = result.ticks
    for agent, (lengths, actions) in result.behaviours.items():
        last = [
            [int(x) for x in a.split("|")]
            for a, who, e in zip(ticks["action"], ticks["agent"], ticks["exposure"], strict=True)
            if who == agent and e == 1
        ]
        assert actions.dtype == np.int16 and actions.tolist() == last, agent
        assert len(lengths) == actions.shape[1]


def _in_kernel_and_per_window(arms, graph=None, **kw):
    """The same run on the fast engine twice: window boundaries inside the kernel, and not.

    Returns both results and how many kernel calls each made.
    """
    out = []
    for in_kernel in (True, False):
        model = CultureModel(arms, graph, rng=5, engine="fast", **kw)
        model.windows_in_kernel = in_kernel
        calls = []

        def counted(*args, run=model.engine.run, calls=calls, **kw):
            calls.append(args[:2])
            return run(*args, **kw)

        model.engine.run = counted
        out.append((model.run(), len(calls)))
    return out


_L3 = (20, 20, 20)


def _w1(alice, n=1, lengths=_L3):
    """A demonstrator watched by a chain of ``n`` imitators."""
    arms = [AgentSpec("model0", _L3, resolve_behaviour("paper.c"))]
    arms += [AgentSpec(f"imitator{k}", lengths, alice=alice) for k in range(n)]
    return arms


@pytest.mark.parametrize(
    "case",
    [
        "section 7.1 loose",
        "proprioceptive",
        "chain, no synchronisation",
        "two joint counts",
        "granularity",
        "history and noise",
        "collect and ticks",
        "generational chain",
        "two models: per window",
    ],
)
def test_window_boundaries_inside_the_kernel_give_the_rows_of_the_per_window_path(case):
    """Many windows per kernel call (resets and window ends compiled) change no number.

    Where the schedule needs a decision between windows (a draw between two models), the
    model falls back to one kernel call per window.
    """
    from test_kernels import same

    from culture_sim.model.transmission import TransmissionSettings

    loose = {"metric": PAPER_METRIC, "looseness": 0.1, "synchronize": True}
    graph, kw = None, {"collect": False}
    if case == "section 7.1 loose":
        arms = _w1(AliceSettings.of(loose))
    elif case == "proprioceptive":
        arms = _w1(AliceSettings.of({**loose, "proprioception": True}))
    elif case == "chain, no synchronisation":
        arms = _w1(AliceSettings.of({**loose, "synchronize": False, "proposals": 2}), n=3)
    elif case == "two joint counts":
        arms = _w1(AliceSettings.of(loose), n=2)
        arms += [AgentSpec("imitator2", (30, 30), alice=AliceSettings.of(loose))]
        graph = nx.DiGraph([("model0", "imitator0"), ("imitator0", "imitator1")])
        graph.add_edge("model0", "imitator2")
    elif case == "granularity":
        arms = _w1(AliceSettings.of({**loose, "granularity": 5}), n=2)
    elif case == "history and noise":
        noisy = TransmissionSettings(noise=0.1)
        arms = [AgentSpec("model0", _L3, resolve_behaviour("paper.c"))]
        arms += [
            AgentSpec(f"imitator{k}", _L3, alice=AliceSettings.of({**loose, "history": 2}),
                      transmission=noisy)
            for k in range(2)
        ]  # fmt: skip
    elif case == "collect and ticks":
        arms = _w1(AliceSettings.of(loose), n=2)
        kw = {"collect": True, "record_ticks": True}
    elif case == "generational chain":  # up to each generation's demonstration exposure
        arms = _w1(AliceSettings.of(loose), n=2, lengths=(30, 30))
        kw = {"collect": False, "protocol": "generational"}
    else:  # an imitator watching two demonstrators draws one per window
        arms = _w1(AliceSettings.of(loose))
        arms += [AgentSpec("model1", _L3, resolve_behaviour("paper.b"))]
        graph = nx.DiGraph([("model0", "imitator0"), ("model1", "imitator0")])
    (fused, calls), (each, per_window) = _in_kernel_and_per_window(arms, graph, exposures=6, **kw)
    assert same(fused.exposures, each.exposures)
    assert same(fused.summary, each.summary)
    assert same(fused.tables, each.tables)
    assert same(fused.behaviours, each.behaviours)
    assert same(fused.ticks, each.ticks)
    assert len({r["error"] for r in fused.exposures if r["error"] is not None}) > 3
    assert per_window >= 2 * 6  # demonstrators' and imitators' windows start apart
    if case == "two models: per window":
        assert calls == per_window
    elif case == "collect and ticks":  # one call per exposure: the collections cut the blocks
        assert calls <= 6 + 3
    elif case == "generational chain":  # the exploit window's boundaries are the model's
        assert calls <= 2 * 5 < per_window
    else:  # the first windows open one tick after the other, then one call
        assert calls <= len(arms) + 1


def test_the_emergence_measures_read_the_last_behaviours_as_they_are_held(monkeypatch):
    # result() hands measures.emergence the agents' last behaviours as the model holds them
    # (one byte an action), each made when read, not a list of int16 copies of all of them
    # (about 0.75 KB an arm of the benchmarks' populations, at the end of a run's peak), and
    # once the run is over it no longer copies them for the RunResult (nothing changes them)
    import tracemalloc

    from culture_sim import measures

    marks = {}
    diffusion, emergence = Results.diffusion, measures.emergence

    def after_diffusion(self, summary):
        out = diffusion(self, summary)
        marks["diffusion"] = tracemalloc.get_traced_memory()[0]
        return out

    def at_emergence(behaviours, *args, **kwargs):
        marks["emergence"] = tracemalloc.get_traced_memory()[0]
        marks["measured"] = len(behaviours)
        return emergence(behaviours, *args, **kwargs)

    monkeypatch.setattr(Results, "diffusion", after_diffusion)
    monkeypatch.setattr(measures, "emergence", at_emergence)
    alice = AliceSettings.of({"metric": PAPER_METRIC, "looseness": 0.1})
    n = 400
    arms = [AgentSpec("model0", (20, 20, 20), resolve_behaviour("paper.c"))]
    arms += [AgentSpec(f"i{k}", (20,) * 3 if k % 2 else (12,) * 5, alice=alice) for k in range(n)]
    ring = [("model0", "i0")] + [(f"i{k}", f"i{(k + 1) % n}") for k in range(n)]
    model = CultureModel(arms, nx.DiGraph(ring), exposures=2, rng=4, engine="fast")
    model._advance(model.total_ticks)
    tracemalloc.start()
    result = model.result()
    tracemalloc.stop()
    assert marks["measured"] == n and result.summary["traditions"] >= 1
    assert list(result.behaviours) == list(model.last_behaviours)
    assert np.array_equal(result.behaviours["i7"][1], model.last_behaviours["i7"][1])
    assert (marks["emergence"] - marks["diffusion"]) / n <= 16  # bytes per arm: a reference


def test_last_behaviours_hold_about_one_byte_per_action():
    # every agent's last behaviour is held for the whole run (10^6 agents): one array of the
    # window buffers' narrow dtype for all of them, not an array, a tuple and a dict entry each
    import tracemalloc

    alice = AliceSettings.of({"metric": PAPER_METRIC, "looseness": 0.1})
    n = 400
    arms = [AgentSpec("model0", (20, 20, 20), resolve_behaviour("paper.c"))]
    arms += [AgentSpec(f"i{k}", (20,) * 3 if k % 2 else (12,) * 5, alice=alice) for k in range(n)]
    ring = [("model0", "i0")] + [(f"i{k}", f"i{(k + 1) % n}") for k in range(n)]
    tracemalloc.start()
    model = CultureModel(arms, nx.DiGraph(ring), exposures=2, rng=4, engine="fast")
    model._advance(model.total_ticks)
    last = model.last_behaviours
    assert len(last) == n + 1 and list(last)[:2] == ["model0", "i0"]
    lengths, actions = last["i1"]
    assert lengths == (20.0,) * 3 and actions.dtype == np.int16 and actions.shape == (model.T, 3)
    del lengths, actions, last
    freed = freed_by_dropping(model, "last_behaviours")
    assert freed / (n + 1) <= model.T * model.n_max + 32  # bytes per agent
