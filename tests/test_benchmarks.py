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


#: A command whose memory is in two processes at once: it forks a child, and each holds
#: ``MB`` MB of its own (written, so resident) until ``HOLD`` seconds have passed; the child
#: writes its pid to the file given as the first argument.
_TWO_HOLDERS = """
import os, sys, time
MB, HOLD = {mb}, {hold}
r, w = os.pipe()
pid = os.fork()
if pid == 0:
    with open(sys.argv[1], "w") as f:
        f.write(str(os.getpid()))
    held = bytearray(b"\\x01") * (MB << 20)
    os.write(w, b"+")
    time.sleep(HOLD)
    os._exit(0)
held = bytearray(b"\\x01") * (MB << 20)
os.read(r, 1)  # both hold theirs now
time.sleep(HOLD)
os.waitpid(pid, 0)
"""


def _two_holders(tmp_path, mb: int, hold: float) -> list[str]:
    import sys

    script = tmp_path / "two.py"
    script.write_text(_TWO_HOLDERS.format(mb=mb, hold=hold))
    return [sys.executable, str(script), str(tmp_path / "child.pid")]


def test_a_commands_peak_memory_counts_the_processes_it_forks(monkeypatch, tmp_path):
    monkeypatch.syspath_prepend(str(ROOT))
    from benchmarks.cli import _watch

    figure = _watch(_two_holders(tmp_path, 120, 3.0), tree=True)
    # each process holds 120 MB (plus its interpreter) while the other holds its own: the
    # command holds 240 MB, the largest process about half of it. (ru_maxrss is not compared:
    # a child's starts at the resident set of the process that started it, here pytest's.)
    assert figure["tree_pss_peak_mb"] >= 230


def test_the_memory_watchdog_stops_the_whole_command_on_its_total(monkeypatch, tmp_path):
    monkeypatch.syspath_prepend(str(ROOT))
    from benchmarks.cli import MemoryLimitExceeded, _watch

    # neither process passes 200 MB; the two together do: stopped, the child too
    with pytest.raises(MemoryLimitExceeded, match="200 MB"):
        _watch(_two_holders(tmp_path, 120, 120.0), memory_mb=200)
    child = int((tmp_path / "child.pid").read_text())
    assert _gone(child)


def _gone(pid: int, wait: float = 30.0) -> bool:
    """Whether process ``pid`` is gone, or a zombie, within ``wait`` seconds."""
    import time

    end = time.monotonic() + wait
    while time.monotonic() < end:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().rpartition(")")[2].split()[0] == "Z":
                    return True
        except OSError:
            return True
        time.sleep(0.05)
    return False
