"""Figures: the drawing primitives, the registry, and the results-folder figures."""

from __future__ import annotations

import csv
import json

import matplotlib

matplotlib.use("Agg")

import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from culture_sim import figures as plots  # noqa: E402
from culture_sim.figures import core  # noqa: E402
from culture_sim.model.model import EXPOSURE_COLUMNS  # noqa: E402

HEAD = ["run_id", "replicate", "seed"]


def write_csv(path, columns, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, columns)
        w.writeheader()
        for r in rows:
            w.writerow({c: r.get(c, "") for c in columns})


def row(run_id, agent, exposure, error, **kw):
    base = {
        "run_id": run_id,
        "replicate": run_id,
        "seed": 100 + run_id,
        "agent": agent,
        "generation": 1,
        "model": "m",
        "role": "imitator",
        "n_joints": 3,
        "lengths": "20|20|20",
        "exposure": exposure,
        "error": error,
    }
    base.update(kw)
    return base


def demo_rows(run_id, exposures):
    return [
        row(run_id, "m", e, "", generation=0, model="", role="demonstrator")
        for e in range(exposures)
    ]


def folder(tmp_path, rows, swept=(), runs=None, ticks=None, manifest=None):
    write_csv(tmp_path / "exposures.csv", [*HEAD, *swept, *EXPOSURE_COLUMNS], rows)
    run_ids = sorted({r["run_id"] for r in rows})
    write_csv(
        tmp_path / "runs.csv",
        [*HEAD, *swept, "status"],
        runs or [{"run_id": i, "replicate": i, "seed": 100 + i, "status": "ok"} for i in run_ids],
    )
    if ticks is not None:
        write_csv(
            tmp_path / "ticks.csv",
            ["run_id", "agent", "exposure", "tick", "action", "state", "tip_x", "tip_y", "error"],
            ticks,
        )
    if manifest is not None:
        (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    return plots.load_results(tmp_path)


def mean_line(ax, label_part):
    lines = [ln for ln in ax.get_lines() if label_part in str(ln.get_label())]
    assert len(lines) == 1, [ln.get_label() for ln in ax.get_lines()]
    return lines[0]


# --- primitives -----------------------------------------------------------------------------
def test_draw_arm_poses_the_arm_by_forward_kinematics():
    ax = Figure().subplots()
    plots.draw_arm(ax, [20, 20, 20], [90, 0, 0])
    xy = ax.collections[0].get_segments()[0]
    np.testing.assert_allclose(xy, [[0, 0], [0, 20], [0, 40], [0, 60]], atol=1e-9)
    ax = Figure().subplots()
    plots.draw_arm(ax, [10, 10], [0, 90], at=(5, 5))  # base drawn elsewhere: all shifted
    np.testing.assert_allclose(ax.collections[0].get_segments()[0][-1], [15, 15], atol=1e-9)


def test_draw_trace_and_traces():
    ax = Figure().subplots()
    pts = np.array([[0, 0], [1, 2], [3, 1]])
    plots.draw_trace(ax, pts, color="C1")
    np.testing.assert_array_equal(ax.collections[0].get_segments()[0], pts)
    ax = Figure().subplots()
    plots.draw_traces(ax, [pts, pts + 1, pts + 2])
    segments = ax.collections[0].get_segments()
    np.testing.assert_array_equal(segments[2], pts + 2)
    alphas = ax.collections[0].get_colors()[:, 3]
    assert alphas[0] < alphas[1] < alphas[2] == 1.0  # older traces fade


def test_draw_graph_arrows_point_from_the_observed_to_the_observer():
    g = nx.DiGraph([("u", "v")])
    ax = Figure().subplots()
    plots.draw_graph(ax, g, {"u": (0.0, 0.0), "v": (1.0, 0.0)})
    (q,) = ax.collections[:1]
    assert q.N == 1
    assert q.U[0] > 0 and abs(q.V[0]) < 1e-12  # from u (left) towards v (right)
    big = nx.gnm_random_graph(200, 600, seed=1, directed=True)
    ax = Figure().subplots()
    plots.draw_graph(ax, big, plots.graph_layout(big))
    assert sum(c.N for c in ax.collections if hasattr(c, "U")) == 600


def test_graph_layout_by_generation():
    g = nx.DiGraph([("a", "b"), ("b", "c")])
    pos = plots.graph_layout(g, {"a": 0, "b": 1, "c": 2})
    assert [pos[v][0] for v in "abc"] == [0.0, 1.0, 2.0]
    ring = nx.cycle_graph(500, create_using=nx.DiGraph)
    assert len(plots.graph_layout(ring)) == 500


# --- registry ---------------------------------------------------------------------------------
def test_registry_draws_applicable_figures_and_survives_a_broken_one(tmp_path, monkeypatch, capsys):
    folder(tmp_path, demo_rows(0, 2) + [row(0, "i", 0, 1.0), row(0, "i", 1, 0.5)])
    plots.plot_results(tmp_path, names=[])  # import the registered modules first
    monkeypatch.setattr(core, "FIGURES", {})
    monkeypatch.setattr(core, "FIGURE_MODULES", [])
    seen = {}

    @plots.figure("mine")
    def mine(results):
        seen["n"] = len(results.exposures)
        fig, ax = plots.new_figure()
        ax.plot([0, 1], [0, 1])
        return fig

    @plots.figure("not_applicable")
    def na(results):
        return None

    @plots.figure("broken")
    def broken(results):
        raise RuntimeError("boom")

    @plots.figure("after")
    def after(results):
        return plots.new_figure()[0]

    written = plots.plot_results(tmp_path)
    assert sorted(p.name for p in written) == ["after.png", "mine.png"]
    assert seen["n"] == 4
    assert (tmp_path / "figures" / "mine.png").read_bytes()[:4] == b"\x89PNG"
    assert "broken" in capsys.readouterr().err
    with pytest.raises(ValueError):
        plots.figure("../escape")


# --- the built-in figures ---------------------------------------------------------------------
def test_learning_curves_mean_and_std_over_replicates(tmp_path):
    rows = demo_rows(0, 2) + demo_rows(1, 2)
    rows += [row(0, "i", 0, 1.0), row(0, "i", 1, 2.0), row(1, "i", 0, 3.0), row(1, "i", 1, 2.0)]
    res = folder(tmp_path, rows)
    fig = plots.learning_curves(res)
    ax = fig.axes[0]
    line = mean_line(ax, "(n=2)")
    np.testing.assert_allclose(line.get_ydata(), [2.0, 2.0])
    np.testing.assert_allclose(line.get_xdata(), [0, 1])
    band = ax.collections[0].get_paths()[0].vertices
    assert band[:, 1].min() == pytest.approx(1.0) and band[:, 1].max() == pytest.approx(3.0)


def test_learning_curves_per_sweep_point_with_ratio_panel(tmp_path):
    rows = []
    for run_id, (tau, errors) in enumerate([(0.0, [4.0, 2.0]), (0.1, [2.0, 0.5])]):
        for e, err in enumerate(errors):
            rows.append(row(run_id, "i", e, err, **{"alice.looseness": tau}))
    res = folder(tmp_path, rows, swept=["alice.looseness"])
    assert res.swept == ["alice.looseness"]
    fig = plots.learning_curves(res)
    main, ratio = fig.axes[0], fig.axes[1]
    np.testing.assert_allclose(mean_line(main, "looseness=0 (").get_ydata(), [4, 2])
    np.testing.assert_allclose(mean_line(main, "looseness=0.1 (").get_ydata(), [2, 0.5])
    ratios = [
        ln for ln in ratio.get_lines() if len(ln.get_xdata()) == 2 and ln.get_linestyle() == "-"
    ]
    np.testing.assert_allclose(ratios[0].get_ydata(), [0.5, 0.25])


def test_learning_curves_leave_out_the_demonstration_exposure(tmp_path):
    rows = [row(0, "i", e, err) for e, err in enumerate([3.0, 2.0, 99.0])]
    res = folder(tmp_path, rows, manifest={"scenario": {"content": {"name": "x", "exposures": 2}}})
    line = mean_line(plots.learning_curves(res).axes[0], "(n=1)")
    np.testing.assert_allclose(line.get_ydata(), [3.0, 2.0])


def test_learning_curves_pool_large_populations(tmp_path):
    rows = [row(0, str(k), 0, float(k)) for k in range(20)]
    fig = plots.learning_curves(folder(tmp_path, rows))
    assert len([a for a in fig.axes if a.get_visible()]) == 1
    np.testing.assert_allclose(mean_line(fig.axes[0], "(n=1)").get_ydata(), [9.5])


def test_learning_curves_not_applicable_without_imitators(tmp_path):
    assert plots.learning_curves(folder(tmp_path, demo_rows(0, 2))) is None


def test_traces_from_ticks(tmp_path):
    ticks = [
        {
            "run_id": 0,
            "agent": "i",
            "exposure": e,
            "tick": 2 * e + k,
            "action": "10|0|0",
            "state": f"{10 * (2 * e + k + 1)}|0|0",
            "tip_x": float(2 * e + k),
            "tip_y": 1.0,
            "error": 0.0,
        }
        for e in range(2)
        for k in range(2)
    ]
    res = folder(
        tmp_path,
        [row(0, "i", 0, 1.0), row(0, "i", 1, 1.0)],
        ticks=ticks,
        manifest={
            "scenario": {"content": {"name": "x", "exposures": 2, "alice": {"synchronize": True}}}
        },
    )
    run_id, tr = plots.last_exposure_traces(res)
    lengths, pts, state = tr["i"]
    assert run_id == 0 and lengths == [20, 20, 20] and state == [40, 0, 0]
    # synchronised: the last exposure starts from the outstretched pose, then its ticks
    np.testing.assert_allclose(pts, [[60, 0], [2, 1], [3, 1]])
    fig = plots.traces(res)
    assert isinstance(fig, Figure)
    # not synchronised: the last exposure starts where the previous one ended
    res.manifest["scenario"]["content"]["alice"]["synchronize"] = False
    res._cache.clear()
    np.testing.assert_allclose(plots.last_exposure_traces(res)[1]["i"][1], [[1, 1], [2, 1], [3, 1]])


def test_traces_replay_the_first_run_when_ticks_were_not_written(tmp_path):
    from culture_sim.scenario.build import execute_run
    from culture_sim.scenario.runs import expand_runs
    from culture_sim.scenario.schema import Scenario

    content = {
        "name": "replay",
        "seed": 3,
        "exposures": 2,
        "ticks_per_exposure": 6,
        "agents": [
            {"id": "m", "lengths": [20, 20], "behaviour": "[10,0]^3 [0,10]^3"},
            {"id": "i", "lengths": [20, 20]},
        ],
    }
    sc = Scenario.model_validate(content)
    spec = expand_runs(sc)[0]
    rec = execute_run(spec)
    rows = [{"run_id": 0, "replicate": 0, "seed": spec.seed, **r} for r in rec.exposures]
    res = folder(tmp_path, rows, manifest={"scenario": {"content": sc.resolved()}})
    _, tr = plots.last_exposure_traces(res)
    recorded = execute_run(spec, record_ticks=True).ticks
    last = [t for t in recorded if t["agent"] == "i" and t["exposure"] == 1]
    np.testing.assert_allclose(tr["i"][1][1:], [[t["tip_x"], t["tip_y"]] for t in last])
    # the demonstrator's trace is its behaviour from the outstretched pose
    from culture_sim.rabit.arm import Arm
    from culture_sim.rabit.behaviour import parse_behaviour

    np.testing.assert_allclose(
        tr["m"][1], Arm([20, 20]).trace(parse_behaviour("[10,0]^3 [0,10]^3")), atol=1e-9
    )


def test_network_from_the_scenario_and_from_the_records(tmp_path):
    rows = demo_rows(0, 1) + [
        row(0, "i", 0, 1.0, model="m"),
        row(0, "j", 0, 1.0, model="i", generation=2),
    ]
    res = folder(tmp_path, rows)
    fig = plots.network(res)
    quivers = [c for c in fig.axes[0].collections if hasattr(c, "U")]
    assert sum(q.N for q in quivers) == 2  # m -> i and i -> j, from the attention records


def test_plot_results_on_a_real_run(tmp_path):
    from culture_sim.scenario.build import execute_run
    from culture_sim.scenario.runs import expand_runs
    from culture_sim.scenario.schema import Scenario

    sc = Scenario.model_validate(
        {
            "name": "real",
            "exposures": 2,
            "replicates": 2,
            "protocol": "generational",
            "agents": [
                {"id": "m", "lengths": [20, 20, 20], "behaviour": "([10,10,0]^3 [0,10,0]^3)"},
                {"id": "i", "lengths": [30, 30]},
                {"id": "j", "lengths": [20, 20, 20]},
            ],
        }
    )
    rows = []
    for spec in expand_runs(sc):
        rows += [
            {"run_id": spec.run_id, "replicate": spec.replicate, "seed": spec.seed, **r}
            for r in execute_run(spec).exposures
        ]
    folder(tmp_path, rows, manifest={"scenario": {"content": sc.resolved()}})
    written = plots.plot_results(tmp_path)
    assert {"learning_curves.png", "traces.png", "network.png"} <= {p.name for p in written}


# --- large populations: a seeded sample of arms -----------------------------------------------
def population_folder(tmp_path, imitators, output=None, exposures=2):
    """Two demonstrators and ``imitators`` arms in a chain of attention; error = k + exposure."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    rows = demo_rows(0, exposures) + [
        row(0, "m2", e, "", generation=0, model="", role="demonstrator") for e in range(exposures)
    ]
    for k in range(imitators):
        model = "m" if k == 0 else ("m2" if k == 1 else f"a{k - 2}")
        rows += [row(0, f"a{k}", e, float(k + e), model=model) for e in range(exposures)]
    content = {"name": "pop", "exposures": exposures}
    if output is not None:
        content["output"] = output
    return folder(tmp_path, rows, manifest={"scenario": {"content": content}})


def test_large_population_figures_draw_a_seeded_sample_and_say_so(tmp_path):
    res = population_folder(tmp_path, 3000, {"figure_arms": 100, "figure_seed": 7})
    assert res.sample == {"arms": 100, "of": 3002, "seed": 7}
    agents = set(res.exposures["agent"])
    assert len(agents) == 100 and {"m", "m2"} <= agents
    assert len(res.exposures) == 200  # every exposure of each sampled arm, nothing else
    # the same seed draws the same arms; another seed others
    again = plots.load_results(tmp_path)
    assert set(again.exposures["agent"]) == agents
    imitators = sorted(a for a in agents if a.startswith("a"))
    # the pooled curve is the mean over the sampled imitators (error = k + exposure)
    ks = np.array([int(a[1:]) for a in imitators], dtype=float)
    fig = plots.learning_curves(res)
    line = mean_line(fig.axes[0], "(n=1)")
    np.testing.assert_allclose(line.get_ydata(), [ks.mean(), ks.mean() + 1])
    assert "100 of 3,002 arms (random sample, seed 7)" in fig._suptitle.get_text()
    # the network: the arms nearest the demonstrators, at most MAX_NETWORK_NODES of them
    net = plots.network(res)
    title = net.axes[0].get_title()
    assert f"the {plots.MAX_NETWORK_NODES} arms nearest the demonstrators (of 3,002)" in title
    assert "random sample" not in title  # not the random sample: the figure says what it drew
    near = set(res.neighbourhood["agent"])
    assert {"m", "m2", "a0", "a1", "a2", "a3"} <= near  # breadth first from the demonstrators
    assert len(near) == plots.MAX_NETWORK_NODES
    # no replay of a sampled population (it would cost the run's time)
    assert plots.last_exposure_traces(res) is None


def test_sample_seed_and_default_size(tmp_path):
    a = population_folder(tmp_path / "a", 300, {"figure_arms": 50, "figure_seed": 1})
    b = population_folder(tmp_path / "b", 300, {"figure_arms": 50, "figure_seed": 2})
    assert set(a.exposures["agent"]) != set(b.exposures["agent"])
    small = population_folder(tmp_path / "c", plots.FIGURE_ARMS - 2)
    assert small.sample is None and small.exposures["agent"].nunique() == plots.FIGURE_ARMS
    big = population_folder(tmp_path / "d", plots.FIGURE_ARMS + 10, exposures=1)
    assert big.sample == {"arms": plots.FIGURE_ARMS, "of": plots.FIGURE_ARMS + 12, "seed": 0}


# --- what the figures cost: shared set-up, nothing computed twice ------------------------------
def test_graph_figures_share_the_graph_and_its_layout(tmp_path, monkeypatch):
    """network and diffusion_graph draw the same graph: it is built and laid out once."""
    from culture_sim.figures import diffusion as diffusion_plots
    from culture_sim.figures import replay

    rows = [
        row(0, "m", e, "", generation=0, model="", role="demonstrator", tradition="t0")
        for e in range(2)
    ]
    rows += [
        row(0, a, e, 1.0, model=m, acquired=str(e == 1), tradition="t0")
        for a, m in (("i", "m"), ("j", "i"))
        for e in range(2)
    ]
    content = {
        "name": "share",
        "exposures": 2,
        "agents": [
            {"id": "m", "lengths": [20, 20, 20], "behaviour": "paper.c"},
            {"id": "i", "lengths": [20, 20, 20]},
            {"id": "j", "lengths": [20, 20, 20]},
        ],
        "graph": {"kind": "edges", "edges": [["m", "i"], ["i", "j"], ["j", "m"]]},
    }
    res = folder(tmp_path, rows, manifest={"scenario": {"content": content}})
    builds, layouts = [], []
    real_build, real_spring = replay.build_parts, nx.spring_layout
    monkeypatch.setattr(
        replay, "build_parts", lambda *a, **k: builds.append(1) or real_build(*a, **k)
    )
    monkeypatch.setattr(
        nx, "spring_layout", lambda *a, **k: layouts.append(1) or real_spring(*a, **k)
    )
    net = plots.network(res)
    graph = diffusion_plots.diffusion_graph(res)
    assert net is not None and graph is not None
    assert len(builds) == 1 and len(layouts) == 1
    # the same positions in both figures: the nodes are where the network figure put them
    net_xy = np.vstack([c.get_offsets() for c in net.axes[0].collections if not hasattr(c, "U")])
    graph_xy = graph.axes[0].collections[-2].get_offsets()  # the nodes (before the rings)
    np.testing.assert_allclose(np.sort(graph_xy, axis=0), np.sort(net_xy[:3], axis=0))


def test_fidelity_bands_are_those_of_each_generation_alone(tmp_path):
    """The bands of all generations are bootstrapped together: the same as one at a time."""
    import pandas as pd

    from culture_sim.figures import Results
    from culture_sim.figures import study as study_plots

    rng = np.random.default_rng(3)
    rows = []
    for run in range(5):
        for gen in (1, 2, 3, 4):
            for k in range(1 + gen % 2):  # generations of 5 and of 10 samples
                rows.append(
                    {
                        "run_id": run,
                        "replicate": run,
                        "seed": run,
                        "agent": f"a{gen}_{k}",
                        "role": "imitator",
                        "generation": gen,
                        "exposure": 0,
                        **{col: rng.uniform(0, 1) for col, _ in study_plots.FIDELITY_PANELS},
                    }
                )
    df = pd.DataFrame(rows)
    table = study_plots.fidelity_by_generation(Results(tmp_path, df, pd.DataFrame()))
    assert len(table) == 4 * len(study_plots.FIDELITY_PANELS)
    for r in table.itertuples():
        values = df.loc[df["generation"] == r.generation, r.measure]
        alone = study_plots.mean_ci(values, bounds=study_plots.BOUNDS[r.measure])
        # (numpy sums a row of a 2-d resample in another order: the last bits may differ)
        assert (r.mean, r.lo, r.hi) == pytest.approx(alone, rel=1e-12, abs=0), r
        assert r.n == len(values)


def test_figures_are_written_with_their_titles(tmp_path):
    """What plot_results writes: PNG files, each figure's suptitle drawn (content unchanged)."""
    rows = demo_rows(0, 2) + demo_rows(1, 2)
    rows += [row(r, "i", e, 1.0 + e + r) for r in (0, 1) for e in range(2)]
    folder(tmp_path, rows, manifest={"scenario": {"content": {"name": "titled", "exposures": 2}}})
    drawn = {}
    real = core.save_figure

    def spy(fig, path):
        drawn[path.name] = fig._suptitle.get_text() if fig._suptitle else ""
        real(fig, path)

    core.save_figure = spy
    try:
        written = plots.plot_results(tmp_path)
    finally:
        core.save_figure = real
    assert {p.name for p in written} == set(drawn) and "learning_curves.png" in drawn
    assert drawn["learning_curves.png"].startswith("titled: learning curves")
    for path in written:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_figure_is_drawn_once_when_written(tmp_path, monkeypatch):
    """savefig draws a laid-out figure twice; the figures are drawn once, same pixels."""
    import io

    from PIL import Image

    rows = demo_rows(0, 2) + demo_rows(1, 2)
    rows += [row(r, "i", e, 1.0 + e + r) for r in (0, 1) for e in range(2)]
    res = folder(
        tmp_path, rows, manifest={"scenario": {"content": {"name": "once", "exposures": 2}}}
    )
    draws = []
    real = Figure.draw
    monkeypatch.setattr(Figure, "draw", lambda self, r: draws.append(1) or real(self, r))
    plots.save_figure(plots.learning_curves(res), tmp_path / "a.png")
    assert len(draws) == 1
    ref = io.BytesIO()
    plots.learning_curves(res).savefig(ref, dpi=plots.FIGURE_DPI)
    ours = np.asarray(Image.open(tmp_path / "a.png"))
    np.testing.assert_array_equal(ours, np.asarray(Image.open(io.BytesIO(ref.getvalue()))))


def test_a_figure_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    """A write that fails half-way leaves the previous file (or none), and no temporary file."""
    import io

    rows = demo_rows(0, 2) + [row(0, "i", e, 1.0 + e) for e in range(2)]
    res = folder(tmp_path, rows)
    target = tmp_path / "a.png"

    import os

    class Full(io.FileIO):  # the disk fills after 10 bytes
        def write(self, data):
            super().write(bytes(data[:10]))
            raise OSError(28, "No space left on device")

    real_fdopen = os.fdopen
    monkeypatch.setattr(os, "fdopen", lambda fd, mode: Full(fd, "w"))
    with pytest.raises(OSError):
        plots.save_figure(plots.learning_curves(res), target)
    assert list(tmp_path.glob("*a.png*")) == []
    monkeypatch.setattr(os, "fdopen", real_fdopen)
    target.write_bytes(b"before")
    monkeypatch.setattr(os, "fdopen", lambda fd, mode: Full(fd, "w"))
    with pytest.raises(OSError):
        plots.save_figure(plots.learning_curves(res), target)
    assert target.read_bytes() == b"before" and list(tmp_path.glob(".*")) == []


def test_figures_drawn_over_forked_processes_are_those_drawn_in_one(tmp_path):
    """plot_results(processes=2): the same files, pixel for pixel, in the same order."""
    import shutil

    if not hasattr(__import__("os"), "fork"):
        pytest.skip("no fork here")
    rows = demo_rows(0, 3) + demo_rows(1, 3)
    rows += [row(r, "i", e, 1.0 + e + r) for r in (0, 1) for e in range(3)]
    one = tmp_path / "one"
    one.mkdir()
    folder(one, rows, manifest={"scenario": {"content": {"name": "forked", "exposures": 3}}})
    two = tmp_path / "two"
    shutil.copytree(one, two)
    a = plots.plot_results(one)
    b = plots.plot_results(two, processes=2)
    assert [p.name for p in a] == [p.name for p in b] and len(a) >= 2
    for p, q in zip(a, b, strict=True):
        np.testing.assert_array_equal(matplotlib.image.imread(p), matplotlib.image.imread(q))


def test_figures_drawn_in_one_process_are_drawn_in_their_registered_order(tmp_path, monkeypatch):
    """Their messages keep that order."""
    rows = demo_rows(0, 2) + [row(0, "i", e, 1.0 + e) for e in range(2)]
    folder(tmp_path, rows)
    calls = []
    figures = {n: (lambda res, n=n: calls.append(n)) for n in ("a", "b", "c")}
    monkeypatch.setattr(core, "FIGURES", figures)
    monkeypatch.setattr(core, "import_figure_modules", lambda: None)
    plots.plot_results(tmp_path)
    assert calls == ["a", "b", "c"]
