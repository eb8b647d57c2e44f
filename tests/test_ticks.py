"""The per-tick table (``output.ticks``): built from the model's blocks, written as CSV lines."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from culture_sim.paper import reproduce
from culture_sim.scenario.build import build_model
from culture_sim.scenario.runs import expand_runs

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios" / "paper"


def _tick_table_row_by_row(model) -> dict:
    """The per-tick table as the model used to build it: one row at a time (the reference)."""
    names = ("agent", "exposure", "tick", "action", "state", "tip_x", "tip_y", "error")
    cols = {k: [] for k in names}
    for t0, active, live, block, starts in model.windows.ticks_chunks:
        for k in range(block.actions.shape[0]):
            for a_pos, i in enumerate(active):
                if not live[k, a_pos]:
                    continue
                nj = int(model.n_joints[i])
                t = t0 + k
                cols["agent"].append(model.specs[i].id)
                cols["exposure"].append(int((t - starts[a_pos]) // model.T))
                cols["tick"].append(t)
                cols["action"].append("|".join(map(str, block.actions[k, i, :nj])))
                cols["state"].append("|".join(map(str, block.states[k, i, :nj])))
                cols["tip_x"].append(float(block.tips[k, i, 0]))
                cols["tip_y"].append(float(block.tips[k, i, 1]))
                e = block.errors[k, i, 0]
                cols["error"].append(None if np.isnan(e) else float(e))
    return cols


# demonstrators and imitators (fig4, a chain), a growing arm whose joint count changes
# (s7_4_growth), unsynchronised rings of equal and of mixed joint counts
@pytest.mark.parametrize(
    "key", ["fig4", "s7_4_growth", "s7_4_shrink", "s8_1_fig12", "s8_2_ring3", "s8_2_ring6_mixed"]
)
@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_tick_table_from_blocks_is_the_row_by_row_table(key, engine):
    exp = next(e for e in reproduce.EXPERIMENTS if e.key == key)
    sc = reproduce.load_paper_scenario(exp, engine=engine, directory=SCENARIOS)
    exposures = min(sc.exposures, 8)
    sc = type(sc).model_validate(dict(sc.model_dump(mode="json"), exposures=exposures))
    for spec in expand_runs(sc)[:2]:
        model = build_model(spec, collect=False)
        table = model.run().ticks
        want = _tick_table_row_by_row(model)
        assert list(table) == list(want)
        for name, values in want.items():
            got = table[name]
            assert len(got) == len(values) > 0, name
            assert [type(v) for v in got] == [type(v) for v in map(_plain, values)], name
            # floats compared by their text: the CSV writes repr, and -0.0 is not 0.0 there
            assert list(map(repr, got)) == list(map(repr, map(_plain, values))), name


def _plain(v):
    return v.item() if isinstance(v, np.generic) else v


@pytest.mark.parametrize("scale", [200, 2**40])  # rows as one integer; too wide for that
def test_vector_texts_join_each_rows_first_joints(scale):
    from culture_sim.model.ticks import vector_texts

    rng = np.random.default_rng(3)
    values = rng.integers(-scale, scale, size=(500, 6))
    values[::7] = values[3]  # repeated rows, as in a run
    nj = rng.choice([2, 3, 6], size=500)
    want = ["|".join(str(x) for x in row[:n]) for row, n in zip(values, nj, strict=True)]
    assert vector_texts(values, nj) == want


@pytest.mark.parametrize("chunk", [5, 65536])
def test_tick_lines_from_columns_are_the_old_sorted_lines(monkeypatch, chunk):
    # format_run writes the per-tick table from its columns (no dict per row), sorted by
    # agent (natural order), exposure and tick: the text must be that of one csv line per
    # row of the old sort, whether the rows come as ColumnRows, a dict of columns or dicts
    import random
    from types import SimpleNamespace

    from culture_sim.batch import formatting
    from culture_sim.batch.cells import csv_line, natural_key
    from culture_sim.batch.layout import TICK_COLUMNS, TableLayout
    from culture_sim.model.rows import ColumnRows
    from culture_sim.scenario.build import RunRecords

    monkeypatch.setattr(formatting, "LINES_CHUNK", chunk)
    rnd = random.Random(11)
    layout = TableLayout(swept=(), exposure_columns=("agent", "exposure"), ticks=True)
    spec = SimpleNamespace(run_id=3, replicate=0, seed=1, point=None)
    floats = [0.0, -0.0, 0.1 + 0.2, 1e-300, -2.5, float("nan"), 60.0]
    for n in (0, 1, 9, 60):
        agents = [rnd.choice(["m10", "m2", "i1", 'a"b', "x,y", "i10"]) for _ in range(n)]
        cols = {
            "agent": agents,
            "exposure": [rnd.randrange(3) for _ in range(n)],
            "tick": [rnd.randrange(200) for _ in range(n)],
            "action": [rnd.choice(["15|-15|0", "0|0", "-5"]) for _ in range(n)],
            "state": [rnd.choice(["15|-15|0", "30|0|0"]) for _ in range(n)],
            "tip_x": [rnd.choice(floats) for _ in range(n)],
            "tip_y": [rnd.choice(floats) for _ in range(n)],
            "error": [rnd.choice([None, *floats]) for _ in range(n)],
        }
        dicts = [dict(zip(cols, vals, strict=True)) for vals in zip(*cols.values(), strict=True)]
        key = lambda r: (natural_key(r["agent"]), r["exposure"], r["tick"])  # noqa: E731
        want = "".join(
            csv_line([3, 0, 1, None, *(r[c] for c in TICK_COLUMNS)]) for r in sorted(dicts, key=key)
        )
        for ticks in (ColumnRows(cols), cols, dicts):
            out = formatting.format_run(spec, RunRecords([], {}, ticks), layout, 0.0)
            assert out.ticks == want


def test_float_columns_are_the_cells_of_their_values():
    # each distinct float is made text once: 0.0 and -0.0 (equal keys), NaNs (never equal)
    # and None must still come out as cell() writes them one by one
    import random

    from culture_sim.batch.cells import csv_line, csv_lines

    def fields(values):  # the cells of one column of csv_lines, as it builds them
        return [line[2:] for line in csv_lines([0], [values]).splitlines()]

    rnd = random.Random(2)
    pool = [0.0, -0.0, float("nan"), float("inf"), -float("inf"), 0.1 + 0.2, 1e-300, 5.0, None]
    for n in (1, 2, 50, 500):
        values = [rnd.choice(pool) if rnd.random() < 0.7 else rnd.uniform(-9, 9) for _ in range(n)]
        want = "".join(csv_line([0, v]) for v in values)
        assert csv_lines([0], [values]) == want
    assert fields([-0.0, 0.0, -0.0]) == ["-0.0", "0.0", "-0.0"]
    assert fields([1.0, None]) == ["1.0", ""]


def test_parse_vectors_is_parse_vector_of_each_text():
    from culture_sim.figures import paper as pf

    rnd = np.random.default_rng(4)
    texts = ["|".join(map(str, rnd.integers(-30, 31, 4))) for _ in range(50)] * 3
    texts += ["15|-15|0|1.5"]
    got = pf.parse_vectors(texts)
    assert got.shape == (len(texts), 4)
    assert np.array_equal(got, np.array([pf.parse_vector(t) for t in texts]))
    assert pf.parse_vectors([]).shape == (0, 0)
    with pytest.raises(ValueError, match="lengths"):
        pf.parse_vectors(["1|2", "1|2|3"])


def test_ring_codes_from_grouped_ticks_are_those_of_each_run_and_agent(tmp_path):
    # the ring analysis reads each run's and agent's actions once (grouped) instead of
    # filtering and parsing the whole table per run and agent: the same codes, in tick order
    import pandas as pd

    from culture_sim import measures, run_scenario
    from culture_sim.figures import paper as pf
    from culture_sim.paper import rings

    exp = next(e for e in reproduce.EXPERIMENTS if e.key == "s8_2_ring6_mixed")
    sc = reproduce.load_paper_scenario(exp, directory=SCENARIOS)
    sc = type(sc).model_validate(dict(sc.model_dump(mode="json"), replicates=2, exposures=4))
    run_scenario(sc, tmp_path / "r", workers=1, plots=False, progress=False)
    ticks = pf.read_tables(tmp_path / "r")["ticks"]
    ticks = ticks.sample(frac=1.0, random_state=1)  # the analysis must not rely on the order
    agents = list(dict.fromkeys(sorted(ticks.agent)))
    groups = rings.tick_groups(ticks)
    for run in sorted(ticks.run_id.unique()):
        want = []
        for a in agents:
            r = ticks[(ticks.run_id == run) & (ticks.agent == a)].sort_values("tick")
            acts = np.array([pf.parse_vector(x) for x in r.action]).astype(np.int64)
            want.append(measures.action_codes(acts))
        n = min(map(len, want))
        got = rings.ring_codes(groups, int(run), agents)
        assert np.array_equal(got, np.stack([c[:n] for c in want], axis=1))
        assert isinstance(groups[int(run), agents[0]], pd.DataFrame)


def test_manifests_look_each_dependency_version_up_once(tmp_path, monkeypatch):
    # reproduce writes 44 manifests; each used to read every dependency's installed
    # metadata twice (about 20 ms a manifest, in the driver)
    from importlib import metadata

    from culture_sim.batch import manifest

    calls = []

    def version(name):
        calls.append(name)
        return "1.0"

    manifest._version.cache_clear()
    monkeypatch.setattr(metadata, "version", version)
    try:
        for k in range(3):
            folder = tmp_path / str(k)
            folder.mkdir()
            manifest.write_manifest(folder, scenario={}, executor={}, runs={}, started="now")
    finally:
        manifest._version.cache_clear()  # the real versions again for the other tests
    assert sorted(calls) == sorted(set(calls)) and len(calls) == len(manifest._DEPENDENCIES)
