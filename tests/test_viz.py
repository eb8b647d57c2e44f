"""The browser view: its history buffer, its drawing, and its Solara components.

The components are rendered with ``solara.render`` (no server, no browser) and must react to
a step; tests/test_viz_browser.py drives the served page in headless Chromium.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("SOLARA_TELEMETRY_MIXPANEL_ENABLE", "False")

from culture_sim.rabit.arm import Arm  # noqa: E402
from culture_sim.rabit.behaviour import resolve_behaviour  # noqa: E402
from culture_sim.viz.view import ViewModel, choose_sample, ranked_classes  # noqa: E402

PAPER_C = resolve_behaviour("paper.c")

# Mesa 3.3's ComponentsView trips Solara's hook checker (fixed in Mesa 3.5): not ours
pytestmark = pytest.mark.filterwarnings("ignore:.*found despite early return:UserWarning")


def chain(exposures: int = 6, synchronize: bool = True, protocol: str = "concurrent") -> dict:
    """model0 ([20,20,20], pattern c) -> imitator0 ([30,30]) -> imitator1 ([20,20,20])."""
    return {
        "name": "viz-chain",
        "seed": 5,
        "exposures": exposures,
        "protocol": protocol,
        "agents": [
            {"id": "model0", "lengths": [20, 20, 20], "behaviour": "paper.c"},
            {"id": "imitator0", "lengths": [30, 30]},
            {"id": "imitator1", "lengths": [20, 20, 20]},
        ],
        "graph": {"kind": "chain"},
        "alice": {"synchronize": synchronize},
    }


def ring(n: int = 6, exposures: int = 4) -> dict:
    """``n`` arms [15]*4 and no demonstrator, a{k-1} -> a{k} (a{n-1} -> a0)."""
    return {
        "name": "viz-ring",
        "seed": 3,
        "exposures": exposures,
        "ticks_per_exposure": 72,
        "agents": [{"id": f"a{k}", "lengths": [15, 15, 15, 15]} for k in range(n)],
        "graph": {"kind": "ring"},
        "alice": {"synchronize": False},
    }


def run_ticks(vm, k):
    for _ in range(k):
        vm.step()


# --- the history buffer (no Solara) --------------------------------------------------------
def test_demonstrator_trace_is_its_behaviour_drawn_by_its_arm():
    vm = ViewModel(chain())
    run_ticks(vm, 72)
    key, lengths, points = vm.traces[0][-1]
    assert key == (0, 0)
    expected = Arm([20, 20, 20]).trace(PAPER_C)  # the paper's Fig. 4c, start point included
    np.testing.assert_allclose(np.asarray(points), expected, atol=1e-9)


def test_lagged_imitator_trace_starts_at_rest_and_has_one_point_per_tick():
    vm = ViewModel(chain())
    run_ticks(vm, 75)
    i = 1  # imitator0, one tick behind model0
    key, lengths, points = vm.traces[i][0]
    assert key == (1, 0)
    assert len(points) == 73
    np.testing.assert_allclose(points[0], [60.0, 0.0])  # outstretched [30, 30]
    assert vm.traces[i][-1][0] == (1, 1)


@pytest.mark.parametrize(
    "make",
    [chain(exposures=2), ring(4, exposures=2)],
    ids=["synchronised-chain", "unsynchronised-ring"],
)
def test_traces_are_the_tips_of_the_models_tick_table(make):
    # the model's own per-tick record (record_ticks) is an independent path to the same tips
    vm = ViewModel(make, keep=2)
    vm.record_ticks = True  # before the first tick: the model keeps its tick table too
    run_ticks(vm, vm.total_ticks)
    ticks = vm.result().ticks
    for i in vm.sample:
        agent = vm.specs[i].id
        for key, _, points in vm.traces[i]:
            rows = [
                k
                for k, a in enumerate(ticks["agent"])
                if a == agent and ticks["exposure"][k] == key[1]
            ]
            ref = np.array([[ticks["tip_x"][k], ticks["tip_y"][k]] for k in rows])
            assert len(ref) == vm.T == len(points) - 1
            np.testing.assert_allclose(np.asarray(points)[1:], ref, atol=1e-9)


def test_traces_keep_only_the_last_exposures():
    vm = ViewModel(chain(exposures=6), keep=4)
    run_ticks(vm, vm.total_ticks)
    assert not vm.running
    keys = [k for k, _, _ in vm.traces[0]]
    assert keys == [(0, 2), (0, 3), (0, 4), (0, 5)]


def test_unsynchronised_trace_continues_from_the_last_tip():
    vm = ViewModel(ring(4), keep=3)
    run_ticks(vm, 150)
    prev, cur = vm.traces[0][0][2], vm.traces[0][1][2]
    np.testing.assert_allclose(cur[0], prev[-1])


def test_mean_error_curve_is_the_mean_of_the_exposures_table():
    vm = ViewModel(chain(exposures=3))
    run_ticks(vm, vm.total_ticks)
    rows = [r for r in vm.result().exposures if r["role"] == "imitator"]
    xs, ys = vm.mean_error_curve()[None]
    assert xs.tolist() == [0, 1, 2]
    for e, y in zip(xs, ys, strict=True):
        errs = [r["error"] for r in rows if r["exposure"] == e]
        assert len(errs) == 2
        assert y == pytest.approx(np.mean(errs))


def test_generational_error_curves_are_the_exposures_table_per_generation():
    vm = ViewModel(chain(exposures=2, protocol="generational"))
    run_ticks(vm, vm.total_ticks)
    rows = [r for r in vm.result().exposures if r["role"] == "imitator"]
    curves = vm.mean_error_curve()
    assert sorted(curves) == [1, 2]  # imitator0 learns in generation 1, imitator1 in 2
    for g, (xs, ys) in curves.items():
        expected = {r["exposure"]: r["error"] for r in rows if r["generation"] == g}
        assert xs.tolist() == sorted(expected)
        assert ys.tolist() == pytest.approx([expected[x] for x in xs.tolist()])


def test_the_error_curve_is_the_datacollector_the_page_shows():
    vm = ViewModel(chain(exposures=3))
    run_ticks(vm, 2 + 72)  # imitator1's first window ends 2 ticks after model0's
    assert vm.collected == 0  # the first exposure of the whole population is still open
    assert vm.mean_error_curve() == {}
    vm.step()
    frame = vm.datacollector.get_model_vars_dataframe()
    assert vm.collected == len(frame) == 1
    xs, ys = vm.mean_error_curve()[None]
    assert xs.tolist() == frame["exposure"].tolist() == [0]
    assert ys.tolist() == frame["mean_error"].tolist()


def test_emergence_and_classes_are_measured_as_exposures_close():
    vm = ViewModel(ring(6))
    assert vm.measurements == 0 and (vm.classes == -1).all()
    run_ticks(vm, 73)
    assert vm.measurements >= 1
    x, m = vm.emergence[-1]
    assert set(m) == {"traditions", "diversity_shannon", "diversity_simpson", "consensus"}
    assert (vm.classes >= 0).all()
    assert m["traditions"] == len(set(vm.classes.tolist()))


def test_ranked_classes_give_the_largest_class_label_zero():
    a = np.array([[10, 0, 0], [0, 10, 0]] * 3)
    b = np.array([[0, 0, 10]] * 6)
    L = (20, 20, 20)
    # a appears first but b is the larger class (np.roll(b) is b up to a cyclic shift)
    labels = ranked_classes(
        [(L, a), (L, b), (L, np.roll(b, 2, axis=0)), (L, np.roll(a, 1, axis=0)), (L, b)]
    )
    assert labels.tolist() == [1, 0, 0, 1, 0]


def test_sample_of_a_large_population_puts_demonstrators_first():
    class Fake:
        n_agents = 10_000
        demonstrators = [0, 5000]

    s = choose_sample(Fake(), 9)
    assert len(s) == 9 and {0, 5000} <= set(s)
    assert choose_sample(Fake(), 1) == [0]
    assert max(s) > 9000  # spread over the population


def test_sliders_apply_to_every_imitator_and_reset_keeps_the_scenario_seed():
    base = ViewModel(chain())
    own = chain()
    own["agents"][2]["alice"] = {"looseness": 0.5}  # an agent's own value: a slider sets it too
    vm = ViewModel(own, looseness=0.3, proposals=3, synchronize=False)
    imitators = [s for s in vm.specs if not s.is_demonstrator]
    assert {(s.alice.looseness, s.alice.proposals, s.alice.synchronize) for s in imitators} == {
        (0.3, 3, False)
    }
    assert vm.run_seed == base.run_seed  # the run's seed, whatever the sliders say
    same = ViewModel(chain(), looseness=0.1, proposals=1, synchronize=True)  # the defaults
    assert [s.alice for s in same.specs] == [s.alice for s in base.specs]
    run_ticks(same, 80)
    run_ticks(base, 80)
    np.testing.assert_array_equal(
        np.asarray(same.traces[2][-1][2]), np.asarray(base.traces[2][-1][2])
    )


def test_layout_is_computed_once_per_graph():
    a, b = ViewModel(ring(6)), ViewModel(ring(6))
    assert a.layout is b.layout
    assert set(a.layout) == set(a.graph.nodes)


# --- drawing ------------------------------------------------------------------------------
def test_draw_graph_one_arrow_per_edge():
    from matplotlib.figure import Figure

    from culture_sim.figures import draw_graph, graph_layout

    vm = ViewModel(ring(5))
    ax = Figure().subplots()
    draw_graph(ax, vm.graph, graph_layout(vm.graph))
    (quiver,) = [c for c in ax.collections if type(c).__name__ == "Quiver"]
    assert quiver.N == vm.graph.number_of_edges() == 5


def test_chain_layout_puts_generations_in_columns():
    vm = ViewModel(chain())
    xs = [vm.layout[a][0] for a in ("model0", "imitator0", "imitator1")]
    assert xs == [0.0, 1.0, 2.0]


# --- Solara components ----------------------------------------------------------------------
NO_VIZ = "the [viz] extra is not installed (pip install 'culture-sim[viz]')"


@pytest.fixture
def solara():
    if os.environ.get("CULTURE_SIM_REQUIRE_BROWSER") == "1":  # .ci/run: the extra must be there
        import ipywidgets  # noqa: F401
        import solara

        return solara
    pytest.importorskip("ipywidgets", reason=NO_VIZ)
    return pytest.importorskip("solara", reason=NO_VIZ)


def _widgets(rc):
    """Every widget under the render's root, depth first."""
    import ipywidgets

    todo = [rc.container]
    while todo:
        w = todo.pop()
        yield w
        todo.extend(
            c for c in (getattr(w, "children", None) or ()) if isinstance(c, ipywidgets.Widget)
        )


def _by_class(rc, css_class):
    found = [w for w in _widgets(rc) if css_class in (getattr(w, "class_", None) or "").split()]
    assert len(found) == 1, f"one .{css_class} expected, found {len(found)}"
    return found[0]


def _image(rc, css_class):
    """The PNG bytes of the picture inside the element with class ``css_class``."""
    import ipywidgets

    (img,) = [c for c in _by_class(rc, css_class).children if isinstance(c, ipywidgets.Image)]
    return img.value


def _status(rc):
    return str(_by_class(rc, "culture-status").children[0])


def test_arms_view_redraws_after_a_step_and_graph_view_waits_for_measures(solara):
    from mesa.visualization.utils import force_update

    from culture_sim.viz.app import ViewLayout

    vm = ViewModel(ring(6))
    _, rc = solara.render(ViewLayout(vm), handle_error=False)
    arms0, graph0 = _image(rc, "culture-arms"), _image(rc, "culture-graph")
    assert arms0[:8] == b"\x89PNG\r\n\x1a\n"
    vm.step()
    force_update()
    assert _image(rc, "culture-arms") != arms0
    assert _image(rc, "culture-graph") == graph0  # nothing new to colour yet
    run_ticks(vm, 72)
    force_update()
    assert vm.measurements >= 1
    assert _image(rc, "culture-graph") != graph0  # classes now colour the graph


def _page(source):
    import solara

    from culture_sim.viz.app import CulturePage

    return solara.render(solara.AppLayout(children=[CulturePage(source)]), handle_error=False)


def _button(rc, label):
    import ipyvuetify as v

    return rc.find(v.Btn, children=[label]).widget


def test_page_step_and_reset_buttons_drive_the_model(solara):
    _, rc = _page(chain())
    arms0 = _image(rc, "culture-arms")
    assert "tick 0 /" in _status(rc)
    _button(rc, "Step").click()
    assert "tick 1 /" in _status(rc)
    assert _image(rc, "culture-arms") != arms0
    _button(rc, "Step").click()
    assert "tick 2 /" in _status(rc)
    _button(rc, "Reset").click()
    assert "tick 0 /" in _status(rc)
    assert _image(rc, "culture-arms") == arms0  # the same run from its start


def test_page_sliders_take_effect_on_reset(solara):
    import ipyvuetify as v

    _, rc = _page(chain())
    assert "looseness 0.1," in _status(rc)
    slider = rc.find(v.Slider, label="looseness").widget
    slider.v_model = 0.35
    assert "looseness 0.1," in _status(rc)  # SolaraViz: parameters apply on Reset
    _button(rc, "Reset").click()
    assert "looseness 0.35," in _status(rc)
    box = rc.find(v.Checkbox, label="synchronize (reset pose each exposure)").widget
    box.v_model = False
    _button(rc, "Reset").click()
    assert "synchronize off" in _status(rc)


def test_model_params_are_accepted_by_mesa(solara):
    from mesa.visualization import solara_viz

    from culture_sim.viz.app import model_params

    params = model_params("x.yaml", runs=4, n_agents=3)
    assert params["sample"]["max"] == 3 and params["run"]["max"] == 3
    check = solara_viz._check_model_params
    try:  # Mesa 3.5 takes the model, 3.3 __init__
        check(ViewModel(chain()), params)
    except TypeError:
        check(ViewModel.__init__, params)


def test_view_without_the_extra_says_what_is_missing(tmp_path, monkeypatch, capsys):
    import sys

    from culture_sim import cli

    scenario = tmp_path / "s.yaml"
    scenario.write_text(
        "name: s\nseed: 1\nexposures: 1\nagents:\n"
        "  - {id: m, lengths: [20, 20, 20], behaviour: paper.c}\n"
        "  - {id: i, lengths: [20, 20, 20]}\ngraph: {kind: chain}\n"
    )
    for name in [
        m for m in sys.modules if m == "culture_sim.viz.app" or m == "culture_sim.viz.components"
    ]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "solara", None)  # as if the [viz] extra were absent
    code = cli.main(["view", str(scenario), "--port", "8765"])
    assert code == 2
    assert "solara" in capsys.readouterr().err


SCENARIO = """\
name: viz-unit
seed: 11
replicates: 2
exposures: 2
agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: imitator0, lengths: [30, 30]}
graph: {kind: chain}
"""


def test_page_of_a_scenario_runs_the_scenarios_run(tmp_path):
    from culture_sim.scenario.build import execute_run
    from culture_sim.scenario.load import load_scenario
    from culture_sim.scenario.runs import expand_runs

    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO)
    spec = expand_runs(load_scenario(path))[1]
    expected = [r["error"] for r in execute_run(spec).exposures if r["role"] == "imitator"]
    vm = ViewModel(str(path), run=1)
    run_ticks(vm, vm.total_ticks)
    assert vm.mean_error_curve()[None][1].tolist() == pytest.approx(expected)
    # overridden settings: a new model, seeded by the run, so the page is repeatable
    a, b = ViewModel(str(path), run=1, looseness=0.4), ViewModel(str(path), run=1, looseness=0.4)
    run_ticks(a, 100)
    run_ticks(b, 100)
    assert a.specs[1].alice.looseness == 0.4
    np.testing.assert_array_equal(np.asarray(a.traces[1][-1][2]), np.asarray(b.traces[1][-1][2]))
    with pytest.raises(ValueError, match="run must be in 0..1"):
        ViewModel(str(path), run=2)


# --- the page's model is the project's Mesa model ------------------------------------------
TURNOVER = """\
name: viz-turnover
seed: 4
exposures: 4
agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: imitator0, lengths: [20, 20, 20]}
  - {id: imitator1, lengths: [20, 20, 20]}
graph: {kind: chain}
turnover: {every: 2, count: 1, who: oldest}
measures: {stable_for: 2}
"""


def test_the_view_model_is_a_scenario_model_not_a_wrapper(tmp_path):
    import mesa

    from culture_sim import ScenarioModel
    from culture_sim.scenario.load import load_scenario
    from culture_sim.scenario.runs import expand_runs

    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO)
    vm = ViewModel(str(path), run=1, looseness=0.3)
    assert isinstance(vm, ScenarioModel)
    # no second Mesa model inside: what SolaraViz steps is the model that learns
    assert not [k for k, v in vars(vm).items() if isinstance(v, mesa.Model)]
    assert vm.step_by == "tick"
    assert vm.run_seed == expand_runs(load_scenario(path))[1].seed  # run 1's seed
    vm.step()
    assert vm.tick == 1 and vm.steps == 1


def test_sliders_keep_every_other_setting_of_the_scenario(tmp_path):
    # the sliders change the imitators' ALICE settings, nothing else of the run
    path = tmp_path / "t.yaml"
    path.write_text(TURNOVER)
    vm = ViewModel(str(path), looseness=0.3)
    assert vm.turnover is not None and vm.turnover.every == 2
    assert vm.stable_for == 2
    assert {s.alice.looseness for s in vm.specs if not s.is_demonstrator} == {0.3}


def test_the_page_steps_and_resets_a_scenario_model(solara, monkeypatch):
    from culture_sim import ScenarioModel
    from culture_sim.viz import app

    seen = []
    real = app.SolaraViz

    def spy(model, *args, **kwargs):  # the reactive model SolaraViz is given
        seen.append(model)
        return real(model, *args, **kwargs)

    monkeypatch.setattr(app, "SolaraViz", spy)
    _, rc = _page(chain())
    first = seen[-1].value
    assert isinstance(first, ScenarioModel)
    _button(rc, "Step").click()
    assert seen[-1].value is first and first.tick == 1 and first.steps == 1
    assert f"tick {first.tick} /" in _status(rc)
    _button(rc, "Reset").click()
    again = seen[-1].value
    assert again is not first and isinstance(again, ScenarioModel) and again.tick == 0
    assert again.run_seed == first.run_seed
