"""Point labels and the swept columns of every table.

A label names what differs between the points of a sweep or design, shortly and uniquely,
the same text in points.csv and every figure; every table carries ``point_id`` and one column
per swept path, a swept mapping or list as its short text.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest
import yaml

from culture_sim import run_scenario
from culture_sim.batch import sweep_of
from culture_sim.scenario import load_scenario
from culture_sim.scenario.design import point_labels, point_texts

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").rglob("*.yaml"))
#: A swept mapping, a missing value of it, and a scalar: the example of the docs.
TURNOVER = [
    {"every": 2, "fraction": 0.15, "who": "oldest"},
    {"every": 2, "count": 1, "who": "random"},
    None,
]
TINY = {
    "name": "labels",
    "seed": 3,
    "replicates": 1,
    "exposures": 4,
    "engine": "reference",
    "population": {
        "size": 6,
        "embodiments": [{"lengths": [20, 20, 20], "share": 1}],
        "demonstrators": [{"node": 0, "behaviour": "paper.c"}],
    },
    "graph": {"kind": "ring"},
    "alice": {"metric": {"action": 1, "state": 0, "effect": 0}},
    "sweep": {"turnover": TURNOVER, "transmission.conformity": [1.0, 3.0]},
    "output": {"ticks": True, "figures": False},
}


def read(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_has_short_unique_readable_labels(path):
    sweep = sweep_of(load_scenario(str(path)))
    labels = [label for _, label, _ in sweep.points]
    assert len(set(labels)) == len(labels), "two points share a label"
    for label in labels:
        # no truncated JSON, no #k suffixes, no nan of a missing value
        assert not re.search(r"[{}\"\[\]#]|\.\.\.|\bnan\b|\bNone\b", label), label
        parts = label.split("; ")
        assert all(0 < len(part) <= 40 for part in parts), label
    if len(labels) > 1:  # only what differs: no part is the same in every label
        parts = [set(label.split(" (point ")[0].split("; ")) for label in labels]
        assert not set.intersection(*parts), labels


def test_labels_name_the_setting_of_a_swept_mapping():
    points = [{"turnover": t, "transmission.conformity": c} for t in TURNOVER for c in (1.0, 3.0)]
    assert point_labels(points) == [
        "turnover=every 2, 15 % oldest; conformity=1",
        "turnover=every 2, 15 % oldest; conformity=3",
        "turnover=every 2, 1 random; conformity=1",
        "turnover=every 2, 1 random; conformity=3",
        "no turnover; conformity=1",
        "no turnover; conformity=3",
    ]


def test_labels_show_only_what_differs():
    ws = {"kind": "generator", "name": "watts_strogatz_graph", "params": {"k": 4, "p": 0.1}}
    points = [
        {"graph": ws, "alice.looseness": 0.1},
        {"graph": {**ws, "params": {"k": 4, "p": 0.3}}, "alice.looseness": 0.1},
    ]
    # the topology is the same: its parameter p tells the points apart; looseness is constant
    assert point_labels(points) == ["small-world (p 0.1)", "small-world (p 0.3)"]
    demos = [[{"node": 0, "behaviour": "paper.c"}], [{"node": 16, "behaviour": "paper.c"}]]
    assert point_labels([{"population.demonstrators": d} for d in demos]) == [
        "demonstrators=node 0",
        "demonstrators=node 16",
    ]


def test_floats_get_the_digits_that_tell_them_apart():
    points = [{"transmission.noise": x} for x in (0.1, 0.10004, 0.2)]
    assert point_labels(points) == ["noise=0.1", "noise=0.10004", "noise=0.2"]


def test_identical_points_are_told_apart_by_their_id():
    points = [{"alice.proposals": 2}, {"alice.proposals": 3}, {"alice.proposals": 2}]
    assert point_labels(points) == ["proposals=2", "proposals=3", "proposals=2 (point 2)"]


def test_same_leaf_of_two_paths_is_named_by_its_path():
    points = [{"alice.noise": a, "transmission.noise": b} for a, b in ((0.0, 0.1), (0.1, 0.0))]
    assert point_labels(points) == [
        "alice.noise=0; transmission.noise=0.1",
        "alice.noise=0.1; transmission.noise=0",
    ]


@pytest.fixture(scope="module")
def tiny_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("labels")
    path = folder / "s.yaml"
    path.write_text(yaml.safe_dump(TINY, sort_keys=False))
    out = folder / "out"
    run_scenario(str(path), out, workers=1, progress=False, plots=False)
    return out


TABLES = (
    "exposures",
    "runs",
    "ticks",
    "diffusion",
    "fidelity_by_distance",
    "transmission",
    "acquisitions",
    "traditions",
)


@pytest.mark.parametrize("table", TABLES)
@pytest.mark.xdist_group("point_labels")
def test_every_table_carries_the_point_and_a_column_per_swept_path(tiny_folder, table):
    rows = read(tiny_folder / f"{table}.csv")
    assert rows, f"{table}.csv is empty"
    head = list(rows[0])
    assert head[:6] == [
        "run_id",
        "replicate",
        "seed",
        "point_id",
        "turnover",
        "transmission.conformity",
    ]
    points = {r["point_id"]: r for r in read(tiny_folder / "points.csv")}
    # the mapping's column holds its short text (the label's), "none" where it is missing
    texts = {"0": "every 2, 15 % oldest", "2": "every 2, 1 random", "4": "none"}
    texts |= {str(int(k) + 1): v for k, v in texts.items()}
    for r in rows:
        assert r["turnover"] == texts[r["point_id"]]
        assert r["transmission.conformity"] == points[r["point_id"]]["transmission.conformity"]
    assert {r["point_id"] for r in rows} == set(points)


@pytest.mark.xdist_group("point_labels")
def test_points_csv_labels_and_values(tiny_folder):
    points = read(tiny_folder / "points.csv")
    assert [r["label"] for r in points] == [
        f"{t}; conformity={c}"
        for t in ("turnover=every 2, 15 % oldest", "turnover=every 2, 1 random", "no turnover")
        for c in (1, 3)
    ]
    assert points[4]["turnover"] == ""  # the full value stays JSON (empty: None)
    assert points[0]["turnover"] == '{"every": 2, "fraction": 0.15, "who": "oldest"}'


def test_point_texts_of_a_mapping_column():
    texts = point_texts([{"turnover": t} for t in TURNOVER])
    assert [texts.text("turnover", t) for t in TURNOVER] == [
        "every 2, 15 % oldest",
        "every 2, 1 random",
        "none",
    ]
