"""A stand-in for the scenario layer, for the batch tests (test-only).

``fake_run`` runs the real :class:`culture_sim.model.CultureModel` on a tiny chain (3 arms, a few
exposures), so the records are real model output. Test-only hooks, chosen per run through
``spec.scenario["hook"]``:

``fail``      raise ``RuntimeError`` (a run that fails);
``die``       ``os._exit(3)``: the worker process dies, every time;
``die-once``  the worker dies the first time only (a marker file remembers it);
``sleep``     sleep ``spec.scenario["sleep"]`` seconds first (to interrupt a sweep midway).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from culture_sim.batch import Sweep


@dataclass(frozen=True)
class FakeSpec:
    run_id: int
    replicate: int
    seed: int
    point: dict
    scenario: dict = field(default_factory=dict)


@dataclass
class FakeRecords:
    exposures: list
    run: dict
    ticks: list | None = None


BEHAVIOUR = "([10,10,0]^3 [0,10,0]^3)^2"


def fake_run(spec: FakeSpec) -> FakeRecords:
    from culture_sim.alice.settings import AliceSettings
    from culture_sim.model import AgentSpec, CultureModel
    from culture_sim.rabit.behaviour import parse_behaviour

    hook = spec.scenario.get("hook")
    if spec.scenario.get("sleep"):
        time.sleep(spec.scenario["sleep"])
    if hook == "fail":
        raise RuntimeError(f"run {spec.run_id} was told to fail,\nwith a two-line message")
    if hook == "die":
        os._exit(3)
    if hook == "die-once":
        marker = Path(spec.scenario["marker"])
        if not marker.exists():
            marker.write_text("died once")
            os._exit(3)
    looseness = spec.point.get("alice.looseness", 0.1)
    alice = AliceSettings.of({"looseness": looseness})
    specs = [
        AgentSpec("model0", (20, 20, 20), np.asarray(parse_behaviour(BEHAVIOUR))),
        AgentSpec("imitator0", (30, 30), alice=alice),
        AgentSpec("imitator1", (20, 20, 20), alice=alice),
    ]
    ticks = bool(spec.scenario.get("ticks"))
    result = CultureModel(
        specs, exposures=spec.scenario.get("exposures", 3), rng=spec.seed, record_ticks=ticks
    ).run()
    tick_rows = None
    if result.ticks is not None:
        cols = list(result.ticks)
        tick_rows = [
            dict(zip(cols, vals, strict=True)) for vals in zip(*result.ticks.values(), strict=True)
        ]
    return FakeRecords(result.exposures, result.summary, tick_rows)


def make_sweep(
    points=(0.0, 0.2),
    replicates=3,
    *,
    ticks=False,
    exposures=3,
    hooks=None,
    sleep=0.0,
    marker_dir=None,
    name="fake",
) -> Sweep:
    """A sweep over ``alice.looseness`` x replicates; ``hooks`` maps run_id -> hook name."""
    hooks = {int(k): v for k, v in (hooks or {}).items()}
    runs = []
    for i, (p, r) in enumerate((p, r) for p in points for r in range(replicates)):
        scen = {"ticks": ticks, "exposures": exposures, "sleep": sleep}
        if i in hooks:
            scen["hook"] = hooks[i]
            scen["marker"] = str(Path(marker_dir or ".") / f"died-{i}")
        runs.append(FakeSpec(i, r, 1000 + 7 * i, {"alice.looseness": p}, scen))
    content = {
        "name": name,
        "points": list(points),
        "replicates": replicates,
        "ticks": ticks,
        "exposures": exposures,
    }
    return Sweep(
        name=name,
        runs=runs,
        run_fn=fake_run,
        swept=["alice.looseness"],
        ticks=ticks,
        content=content,
        n_runs=len(runs),
    )


def env_sweep() -> Sweep:
    """``make_sweep(**json.loads($CULTURE_SIM_TEST_SWEEP))``, for ``--sweep`` in a subprocess."""
    return make_sweep(**json.loads(os.environ.get("CULTURE_SIM_TEST_SWEEP", "{}")))


# --- helpers for the tests ----------------------------------------------------------------------
def read_rows(path) -> list[list[str]]:
    """A CSV file as lists of cells (header first)."""
    import csv

    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def without_wall(path) -> list[list[str]]:
    """runs.csv without its wall_s column (the only column allowed to differ)."""
    rows = read_rows(path)
    k = rows[0].index("wall_s")
    return [r[:k] + r[k + 1 :] for r in rows]


def same_results(a, b, ticks=False) -> None:
    """Assert two results folders hold the same bytes (runs.csv: but for wall_s)."""
    a, b = Path(a), Path(b)
    assert (a / "exposures.csv").read_bytes() == (b / "exposures.csv").read_bytes()
    assert without_wall(a / "runs.csv") == without_wall(b / "runs.csv")
    if ticks:
        assert (a / "ticks.csv").read_bytes() == (b / "ticks.csv").read_bytes()


SMALL_SCENARIO = """\
name: batch-small
seed: 11
replicates: {replicates}
exposures: 2
protocol: concurrent
agents:
  - {{id: model0, lengths: [20, 20, 20], behaviour: "([10,10,0]^3 [0,10,0]^3)^2"}}
  - {{id: imitator0, lengths: [30, 30]}}
  - {{id: imitator1, lengths: [20, 20, 20]}}
graph: {{kind: chain}}
sweep:
  alice.looseness: [0.0, 0.2]
output: {{ticks: {ticks}, figures: false}}
"""


def small_scenario(path, replicates=2, ticks=True) -> Path:
    """Write a small real scenario file (2 points x ``replicates``) and return its path."""
    path = Path(path)
    path.write_text(
        SMALL_SCENARIO.format(replicates=replicates, ticks="true" if ticks else "false")
    )
    return path


def stop_run(spec: FakeSpec) -> FakeRecords:
    """``fake_run``, except that run 0 stops its own worker with SIGSTOP (a stuck run)."""
    import signal

    if spec.run_id == 0:
        os.kill(os.getpid(), signal.SIGSTOP)
    return fake_run(spec)


def hang_run(spec: FakeSpec) -> FakeRecords:
    """``fake_run``, except that run 0 never ends (a stuck run: it sleeps for an hour)."""
    if spec.run_id == 0:
        time.sleep(3600)
    return fake_run(spec)
