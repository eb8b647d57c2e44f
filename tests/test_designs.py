"""Designs (``design:``): space-filling and sensitivity designs, points.csv, Parquet, resume."""

from __future__ import annotations

import copy
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from culture_sim.cli import main
from culture_sim.scenario import load_scenario
from culture_sim.scenario.runs import expand_runs

ROOT = Path(__file__).resolve().parents[1]

BASE = {
    "name": "d",
    "seed": 11,
    "exposures": 2,
    "agents": [
        {"id": "m", "lengths": [20, 20, 20], "behaviour": "([10,10,0]^3 [0,10,0]^3)^2"},
        {"id": "i", "lengths": [20, 20, 20]},
    ],
}
LHS = {
    "kind": "lhs",
    "samples": 8,
    "parameters": {
        "alice.looseness": {"low": 0.0, "high": 0.4},
        "alice.proposals": {"low": 1, "high": 4},
        "alice.proprioception": {"values": [False, True]},
    },
}


def scenario(tmp_path: Path, design=None, **changes) -> Path:
    d = copy.deepcopy(BASE)
    d.update(changes)
    if design is not None:
        d["design"] = design
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


def points_of(path: Path) -> list[dict]:
    runs = expand_runs(load_scenario(path))
    return [r.point for r in runs if r.replicate == 0]


def read(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# --- the designs ------------------------------------------------------------------------------
def test_lhs_puts_one_sample_in_each_stratum_inside_the_ranges(tmp_path):
    design = copy.deepcopy(LHS)
    design["samples"] = 16
    pts = points_of(scenario(tmp_path, design))
    assert len(pts) == 16
    loose = np.array([p["alice.looseness"] for p in pts])
    assert ((loose >= 0.0) & (loose < 0.4)).all()
    # one sample in each of the 16 equal strata of [0, 0.4)
    strata = np.floor(loose / 0.4 * 16).astype(int)
    assert sorted(strata.tolist()) == list(range(16))
    props = [p["alice.proposals"] for p in pts]
    assert all(type(v) is int and 1 <= v <= 4 for v in props)
    # 16 samples over 4 integers: each integer holds 16 / 4 strata
    assert sorted(props) == [1] * 4 + [2] * 4 + [3] * 4 + [4] * 4
    pro = [p["alice.proprioception"] for p in pts]
    assert all(type(v) is bool for v in pro) and pro.count(True) == 8


def test_same_seed_same_design_other_seed_other_design(tmp_path):
    a = points_of(scenario(tmp_path, LHS))
    b = points_of(scenario(tmp_path, LHS))
    c = points_of(scenario(tmp_path, LHS, seed=12))
    assert a == b
    assert a != c


@pytest.mark.parametrize("kind", ["random", "halton", "lhs"])
def test_space_filling_designs_stay_inside_their_ranges(tmp_path, kind):
    design = {**copy.deepcopy(LHS), "kind": kind, "samples": 32}
    pts = points_of(scenario(tmp_path, design))
    assert len(pts) == 32
    assert all(0.0 <= p["alice.looseness"] <= 0.4 for p in pts)
    assert {p["alice.proposals"] for p in pts} <= {1, 2, 3, 4}
    assert {p["alice.proposals"] for p in pts} == {1, 2, 3, 4}  # 32 samples reach every integer


def test_grid_design_is_the_full_grid(tmp_path):
    design = {
        "kind": "grid",
        "samples": 3,
        "parameters": {
            "alice.looseness": {"low": 0.0, "high": 0.2},
            "alice.proposals": {"values": [1, 3]},
        },
    }
    pts = points_of(scenario(tmp_path, design))
    assert [(p["alice.looseness"], p["alice.proposals"]) for p in pts] == [
        (0.0, 1),
        (0.0, 3),
        (0.1, 1),
        (0.1, 3),
        (0.2, 1),
        (0.2, 3),
    ]


def test_seeds_keep_the_stability_rule(tmp_path):
    """A run's seed depends on its point and replicate only: more replicates keep the seeds."""
    one = expand_runs(load_scenario(scenario(tmp_path, LHS, replicates=1)))
    three = expand_runs(load_scenario(scenario(tmp_path, LHS, replicates=3)))
    by_point = {json.dumps(r.point, sort_keys=True): r.seed for r in one}
    for r in three:
        if r.replicate == 0:
            assert by_point[json.dumps(r.point, sort_keys=True)] == r.seed
    assert [r.point_id for r in three] == [k // 3 for k in range(len(three))]


def test_a_design_beside_a_sweep_crosses_them(tmp_path):
    design = {**copy.deepcopy(LHS), "samples": 4}
    pts = points_of(scenario(tmp_path, design, sweep={"exposures": [2, 3]}))
    assert len(pts) == 8
    assert [p["exposures"] for p in pts] == [2] * 4 + [3] * 4
    assert [p["alice.looseness"] for p in pts[:4]] == [p["alice.looseness"] for p in pts[4:]]


def test_sobol_design_has_saltelli_size(tmp_path):
    pytest.importorskip("SALib")
    design = {**copy.deepcopy(LHS), "kind": "sobol", "samples": 8}
    pts = points_of(scenario(tmp_path, design))
    assert len(pts) == 8 * (3 + 2)  # N (D + 2) without second-order indices
    assert all(0.0 <= p["alice.looseness"] <= 0.4 for p in pts)


def test_morris_design_has_trajectories(tmp_path):
    pytest.importorskip("SALib")
    design = {**copy.deepcopy(LHS), "kind": "morris", "samples": 5}
    pts = points_of(scenario(tmp_path, design))
    assert len(pts) == 5 * (3 + 1)


# --- bad input --------------------------------------------------------------------------------
BAD = [
    (
        "low >= high",
        {"alice.looseness": {"low": 0.3, "high": 0.3}},
        {},
        'design.parameters["alice.looseness"]',
        "low < high",
    ),
    ("samples < 2", None, {"samples": 1}, "design.samples", "greater than or equal to 2"),
    ("unknown kind", None, {"kind": "fractal"}, "design.kind", "lhs"),
    (
        "a path that does not exist",
        {"alice.loosenes": {"low": 0.0, "high": 0.4}},
        {},
        'design.parameters["alice.loosenes"]',
        "looseness",
    ),
    (
        "a range outside the field's bounds",
        {"alice.looseness": {"low": 0.0, "high": 2.0}},
        {},
        'design.parameters["alice.looseness"].high',
        "less than or equal to 1",
    ),
    (
        "a range on a bool field",
        {"alice.proprioception": {"low": 0, "high": 1}},
        {},
        'design.parameters["alice.proprioception"]',
        "values",
    ),
    (
        "a fractional range on an integer field",
        {"alice.proposals": {"low": 1.5, "high": 4}},
        {},
        'design.parameters["alice.proposals"].low',
        "integer",
    ),
    (
        "a path both swept and designed",
        {"exposures": {"low": 1, "high": 4}},
        {},
        "design.parameters.exposures",
        "sweep",
    ),
]


@pytest.mark.parametrize(
    ("what", "params", "change", "path", "words"), BAD, ids=[b[0] for b in BAD]
)
def test_bad_design_exits_2_naming_the_field_and_writes_nothing(
    tmp_path, capsys, what, params, change, path, words
):
    design = {**copy.deepcopy(LHS), **change}
    if params is not None:
        design["parameters"] = params
    extra = {"sweep": {"exposures": [2, 3]}} if what.startswith("a path both") else {}
    p = scenario(tmp_path, design, **extra)
    out = tmp_path / "out"
    code = main(["run", str(p), "--out", str(out), "--workers", "1", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert path in err and words in err, err
    assert "Traceback" not in err
    assert not out.exists()


def test_sobol_without_salib_exits_2_with_the_install_command(tmp_path):
    shim = tmp_path / "shim"
    shim.mkdir()
    (shim / "SALib.py").write_text(
        "raise ModuleNotFoundError(\"No module named 'SALib'\", name='SALib')\n"
    )
    p = scenario(tmp_path, {**copy.deepcopy(LHS), "kind": "sobol"})
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(shim), str(ROOT)])}
    r = subprocess.run(
        [sys.executable, "-m", "culture_sim", "run", str(p), "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    assert r.returncode == 2, r.stderr
    assert "design.kind" in r.stderr and "pip install 'culture-sim[sensitivity]'" in r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()


# --- the results folder -----------------------------------------------------------------------
def run(p: Path, out: Path, *extra: str) -> None:
    code = main(["run", str(p), "--out", str(out), "--workers", "1", "--quiet", *extra])
    assert code == 0


def test_points_csv_and_point_id_and_a_short_text_for_a_blob(tmp_path):
    metrics = [{"action": 1, "state": 0, "effect": 0}, {"action": 1, "state": 1, "effect": 0}]
    p = scenario(
        tmp_path,
        sweep={"alice.metric": metrics, "alice.looseness": [0.0, 0.1]},
        replicates=2,
        output={"figures": False},
    )
    out = tmp_path / "out"
    run(p, out)
    points = read(out / "points.csv")
    assert list(points[0]) == ["point_id", "label", "alice.metric", "alice.looseness"]
    assert [int(r["point_id"]) for r in points] == [0, 1, 2, 3]
    assert [json.loads(r["alice.metric"]) for r in points] == [metrics[0]] * 2 + [metrics[1]] * 2
    assert len({r["label"] for r in points}) == 4 and all(len(r["label"]) < 60 for r in points)
    for table in ("exposures.csv", "runs.csv"):
        rows = read(out / table)
        # the blob stays in points.csv; the tables carry its short text
        assert {r["alice.metric"] for r in rows} == {"action metric", "action+state metric"}
        assert "alice.looseness" in rows[0]
        assert {int(r["run_id"]) // 2 for r in rows} == {int(r["point_id"]) for r in rows}
        for r in rows:
            assert int(r["point_id"]) == int(r["run_id"]) // 2


def test_resume_of_an_interrupted_lhs_design_is_byte_identical(tmp_path):
    p = scenario(tmp_path, LHS, replicates=2, output={"figures": False})
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    run(p, whole)
    run(p, cut)
    # interrupt: keep the header and the first runs' lines, half a line after them
    runs = (cut / "runs.csv").read_bytes().splitlines(keepends=True)
    (cut / "runs.csv").write_bytes(b"".join(runs[:6]) + runs[6][:10])
    exposures = (cut / "exposures.csv").read_bytes().splitlines(keepends=True)
    (cut / "exposures.csv").write_bytes(b"".join(exposures[: len(exposures) // 2]))
    (cut / "points.csv").unlink()
    run(p, cut, "--resume")
    for name in ("points.csv", "exposures.csv"):
        assert (cut / name).read_bytes() == (whole / name).read_bytes(), name
    want = [{k: v for k, v in r.items() if k != "wall_s"} for r in read(whole / "runs.csv")]
    got = [{k: v for k, v in r.items() if k != "wall_s"} for r in read(cut / "runs.csv")]
    assert got == want  # wall_s aside


def test_parquet_tables_equal_the_csv_tables(tmp_path):
    pytest.importorskip("pyarrow")
    import pandas as pd

    from culture_sim.batch.frames import read_table

    p = scenario(tmp_path, {**copy.deepcopy(LHS), "samples": 4}, replicates=2)
    csv_out, pq_out = tmp_path / "csv", tmp_path / "pq"
    run(p, csv_out, "--set", "output.figures=false")
    run(p, pq_out, "--set", "output.format=parquet", "--set", "output.figures=false")
    for table in ("points", "exposures", "runs"):
        assert (pq_out / f"{table}.parquet").is_file()
        assert not (pq_out / f"{table}.csv").exists()
        assert not list((pq_out).glob(f"{table}.csv"))
        pd.testing.assert_frame_equal(
            read_table(pq_out, table).drop(columns="wall_s", errors="ignore"),
            read_table(csv_out, table).drop(columns="wall_s", errors="ignore"),
        )
    typed = read_table(pq_out, "exposures")
    assert typed["error"].dtype == np.float64 and typed["run_id"].dtype == np.int64
    assert pd.api.types.is_string_dtype(typed["agent"])  # agent ids stay text
