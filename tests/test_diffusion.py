"""Diffusion: who acquired a behaviour, when, from whom."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from culture_sim import CultureModel
from culture_sim.alice import AliceSettings
from culture_sim.measures.diffusion import acquisition_exposure, consensus_exposure
from culture_sim.model import AgentSpec
from culture_sim.rabit.behaviour import resolve_behaviour

ROOT = Path(__file__).resolve().parents[1]
EXACT = AliceSettings.of({"metric": {"action": 1}, "looseness": 0.0})


def path_of_six(seed: int):
    """One demonstrator on paper.c and a path of 6 identical [20,20,20] imitators."""
    arms = [AgentSpec("demo", (20, 20, 20), resolve_behaviour("paper.c"))]
    arms += [AgentSpec(f"i{k}", (20, 20, 20), alice=EXACT) for k in range(1, 7)]
    return CultureModel(arms, exposures=10, rng=seed).run()


@pytest.mark.parametrize("seed", range(3))
def test_a_path_of_six_acquires_outward(seed):
    result = path_of_six(seed)
    rows = [r for r in result.exposures if r["role"] == "imitator"]
    assert {r["agent"]: r["distance"] for r in rows} == {f"i{k}": k for k in range(1, 7)}
    acquired = np.zeros((6, 10), dtype=bool)
    for r in rows:
        acquired[int(r["agent"][1:]) - 1, r["exposure"]] = r["acquired"]
        if r["acquired"]:
            assert r["tradition"] == "demo"
            assert r["action_identity_to_origin"] >= 0.95
    first = acquisition_exposure(acquired)
    assert not np.isnan(first).any(), "every imitator acquires"
    assert np.all(np.diff(first) >= 0), f"acquisition exposure falls with distance: {first}"
    s = result.summary
    assert s["spread_share"] == 1.0
    assert s["spread_radius"] == 6
    assert s["acquisition_distance_rho"] > 0
    assert s["t50"] == int(np.sort(first)[2])  # the third of six acquirers makes one half
    curve = result.tables["diffusion"]
    assert [c["share"] for c in curve][-1] == 1.0 and {c["tradition"] for c in curve} == {"demo"}
    assert all(0.0 <= c["share"] <= 1.0 for c in curve)
    by_distance = result.tables["fidelity_by_distance"]
    assert [(r["group"], r["distance"]) for r in by_distance] == [
        (g, d) for g in ("all", "acquired") for d in range(1, 7)
    ]
    assert all(r["count"] == 1 and r["action_identity_to_origin"] == 1.0 for r in by_distance)
    assert all(r["acquired_share"] == 1.0 for r in by_distance)  # all six perform it at the end
    trans = result.tables["transmission"]
    assert len(trans) == 60 and all(
        t["model"] == f"i{int(t['agent'][1:]) - 1}" or t["model"] == "demo" for t in trans
    )
    # a learner that performs the tradition and whose model does too copies "the same class"
    last = [t for t in trans if t["exposure"] == 9]
    assert all(t["same_class"] and t["model_tradition"] == "demo" for t in last)


def _ring(n, joints, seed, exposures=15):
    alice = AliceSettings.of({"metric": {"action": 1}, "looseness": 0.1, "synchronize": False})
    arms = [AgentSpec(f"a{k}", (20.0,) * joints, alice=alice) for k in range(n)]
    g = nx.DiGraph([(f"a{k}", f"a{(k + 1) % n}") for k in range(n)])
    return CultureModel(arms, g, exposures=exposures, rng=seed).run()


def test_a_ring_that_reports_consensus_has_one_tradition():
    agreed = 0
    for seed in range(8):
        s = _ring(4, 5, seed).summary
        if s["consensus_tick"] is not None:
            agreed += 1
            assert s["traditions"] == 1, (seed, s)
            assert s["consensus"] == 1.0
    assert agreed >= 2  # else the test shows nothing


def test_stable_with_several_classes_is_no_consensus():
    # two components that each agree, on different classes: consensus holds per component
    codes = np.array([[3, 3, 3, 3], [3, 3, 3, 3], [5, 5, 5, 5]])
    assert consensus_exposure(codes, np.array([0, 0, 1]), 3) == 0
    assert consensus_exposure(codes, np.array([0, 0, 0]), 3) is None
    # agreement that changes label is not an agreement lasting stable_for exposures
    assert consensus_exposure(np.array([[1, 1, 2, 2], [1, 1, 2, 2]]), np.zeros(2), 3) is None


def test_stable_tick_needs_stable_for_exposures():
    from culture_sim.measures import ConvergenceDetector

    # one agent repeats an action for one window of 4 ticks, then changes: stable for one
    # window, not for two
    codes = np.array([[1], [1], [1], [1], [2], [3], [4], [5]])
    d = ConvergenceDetector(1, 1, 4, also=(8,))
    d.update(0, codes)
    assert d.ticks == {4: 0, 8: None}


@pytest.mark.parametrize(
    "setting", ["measures.acquired_identity=1.5", "measures.acquired_disparity=-0.1"]
)
def test_thresholds_outside_0_1_exit_2(tmp_path, setting):
    out = tmp_path / "out"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "culture_sim",
            "run",
            "embedded:quickstart",
            "--out",
            str(out),
            "--set",
            setting,
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert r.returncode == 2, r.stderr
    assert setting.split("=")[0] in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_thresholds_are_used():
    """acquired_identity = 1 and 0 bound acquisition from both sides."""
    arms = [AgentSpec("demo", (20, 20, 20), resolve_behaviour("paper.c"))]
    arms += [AgentSpec("i1", (20, 20, 20), alice=EXACT)]
    strict = CultureModel(arms, exposures=2, rng=0, acquired_identity=1.0).run()
    lax = CultureModel(arms, exposures=2, rng=0, acquired_identity=0.0).run()
    for a, b in zip(strict.exposures, lax.exposures, strict=True):
        if a["role"] == "imitator":
            assert a["acquired"] == (a["action_identity_to_origin"] == 1.0)
            assert b["acquired"] is True
    with pytest.raises(ValueError, match="acquired_identity"):
        CultureModel(arms, exposures=2, acquired_identity=2.0)
