"""The benchmark suite's workloads still run on the model as it is.

The suite does not time anything (speed is measured by ``python -m benchmarks``), but a
benchmark that no longer runs is only found when somebody measures: this runs the smallest
engine-only workload once on each engine.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_the_engine_only_w1_workload_times_the_engine_inside_a_run(monkeypatch, engine):
    monkeypatch.syspath_prepend(str(ROOT))
    from benchmarks.run import _w1_once

    figure = _w1_once("loose", engine, 0)
    assert 0 < figure["engine_us"] <= figure["run_us"]
    assert 0 < figure["engine_cpu_us"] <= figure["run_cpu_us"]
