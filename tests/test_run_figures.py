"""``run_scenario`` writes the tables, then draws the figures in its own process."""

from __future__ import annotations

import shutil

import matplotlib.image
import numpy as np
import pytest

from culture_sim import run_scenario
from culture_sim.figures import core as figures

SCENARIO = """
name: figs
seed: 3
replicates: 2
exposures: 3
agents:
  - {id: m, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: i, lengths: [20, 20, 20]}
graph: {kind: chain}
"""


@pytest.fixture()
def scenario(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO)
    return path


def test_the_figures_are_those_plot_draws_from_the_written_tables(tmp_path, scenario):
    out = tmp_path / "r"
    summary = run_scenario(scenario, out, workers=1, progress=False)
    assert summary.plot_error is None and summary.files["figures"] == out / "figures"
    again = tmp_path / "again"
    shutil.copytree(out, again, ignore=shutil.ignore_patterns("figures"))
    expected = sorted(p.name for p in figures.plot_results(again))
    assert sorted(p.name for p in (out / "figures").iterdir()) == expected
    assert "traces.png" in expected and "learning_curves.png" in expected
    for name in expected:
        a = matplotlib.image.imread(out / "figures" / name)
        b = matplotlib.image.imread(again / "figures" / name)
        assert np.array_equal(a, b), name


def test_a_figure_that_fails_is_reported_and_the_others_drawn(
    tmp_path, scenario, monkeypatch, capsys
):
    def broken(res):
        raise ValueError("boom")

    monkeypatch.setitem(figures.FIGURES, "broken", broken)
    summary = run_scenario(scenario, tmp_path / "r", workers=1, progress=False)
    assert "culture-sim: figure 'broken' failed: ValueError: boom" in capsys.readouterr().err
    assert summary.plot_error is None
    names = {p.name for p in (tmp_path / "r" / "figures").iterdir()}
    assert "learning_curves.png" in names and "broken.png" not in names


def test_without_plots_no_figure_is_drawn(tmp_path, scenario):
    out = tmp_path / "r"
    summary = run_scenario(scenario, out, workers=1, progress=False, plots=False)
    assert not (out / "figures").exists() and "figures" not in summary.files
    assert (out / "exposures.csv").is_file()


def test_figures_that_cannot_be_drawn_leave_the_tables_and_say_why(
    tmp_path, scenario, monkeypatch, capsys
):
    def fail(*args, **kwargs):
        raise OSError("no room")

    monkeypatch.setattr("culture_sim.run.plot_results", fail)
    out = tmp_path / "r"
    summary = run_scenario(scenario, out, workers=1, progress=False)
    assert summary.plot_error == "OSError: no room"
    assert f"the figures of {out} could not be drawn: OSError: no room" in capsys.readouterr().err
    assert (out / "exposures.csv").is_file() and (out / "runs.csv").is_file()
