"""``culture_sim.read_results``: every table, CSV or Parquet, with the documented types."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml

import culture_sim
from culture_sim import run_scenario

ROOT = Path(__file__).resolve().parents[1]
#: Numeric agent ids (a population), a demonstrator, a swept mapping with a null, ticks.
SCENARIO = {
    "name": "types",
    "seed": 5,
    "replicates": 2,
    "exposures": 4,
    "engine": "reference",
    "population": {
        "size": 6,
        "embodiments": [{"lengths": [20, 20, 20], "share": 1}],
        "demonstrators": [{"node": 0, "behaviour": "paper.c"}],
    },
    "graph": {"kind": "ring"},
    "alice": {"metric": {"action": 1, "state": 0, "effect": 0}},
    "sweep": {
        "turnover": [{"every": 2, "count": 1, "who": "oldest"}, None],
        "transmission.conformity": [1.0, 3.0],
        "alice.proposals": [1, 2],
    },
    "output": {"ticks": True, "figures": False},
}
TABLES = {
    "acquisitions",
    "traditions",
    "exposures",
    "runs",
    "ticks",
    "points",
    "diffusion",
    "fidelity_by_distance",
    "transmission",
}
#: The swept columns' types, from their values (docs/results.md).
SWEPT = {"turnover": "string", "transmission.conformity": "float64", "alice.proposals": "Int64"}


def documented_types() -> dict[str, str]:
    """Column -> type, as the table of docs/results.md gives them."""
    text = (ROOT / "docs" / "results.md").read_text().split("## Column types", 1)[1]
    types = {}
    for line in text.splitlines():
        cells = line.split(" | ")
        if not line.startswith("| `") or len(cells) < 3:
            continue
        kind = re.match(r"`([^`]+)`", cells[1])
        for column in re.findall(r"`([^`]+)`", cells[0]):
            types[column] = kind.group(1)
    return types


def run(tmp: Path, name: str, **output) -> Path:
    scenario = {**SCENARIO, "output": {**SCENARIO["output"], **output}}
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    out = tmp / name
    run_scenario(str(path), out, workers=1, progress=False, plots=False)
    return out


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("types")
    return run(tmp, "csv"), run(tmp, "parquet", format="parquet")


def test_the_documented_types_are_the_code_s():
    from culture_sim.batch.read import COLUMN_TYPES

    documented = documented_types()
    assert documented, "docs/results.md has no table of column types"
    assert documented == {c: t for c, t in COLUMN_TYPES.items()}


@pytest.mark.xdist_group("read_results")
def test_every_table_of_both_formats_reads_with_the_documented_types(folders):
    csv_folder, parquet_folder = folders
    documented = documented_types()
    a, b = culture_sim.read_results(csv_folder), culture_sim.read_results(parquet_folder)
    assert set(a) == set(b) == TABLES
    assert {p.suffix for p in a.paths.values()} == {".csv"}
    assert {p.suffix for p in b.paths.values()} == {".parquet"}
    for name in TABLES:
        left, right = a[name], b[name]
        if name == "runs":  # the one column that is not the same in two runs of a scenario
            left, right = left.drop(columns="wall_s"), right.drop(columns="wall_s")
            assert str(b[name]["wall_s"].dtype) == "float64"
        pd.testing.assert_frame_equal(left, right, obj=name)
        for column in left.columns:
            want = SWEPT.get(column) or documented[column]
            assert str(left[column].dtype) == want, (name, column, left[column].dtype)


@pytest.mark.xdist_group("read_results")
def test_acquired_is_boolean_with_na_for_demonstrators(folders):
    ex = culture_sim.read_results(folders[0]).exposures
    assert str(ex["acquired"].dtype) == "boolean"
    demonstrators = ex["role"] == "demonstrator"
    assert demonstrators.any() and ex.loc[demonstrators, "acquired"].isna().all()
    assert ex.loc[~demonstrators, "acquired"].notna().all()
    # pandas' defaults read the same column as objects (booleans mixed with NaN)
    assert pd.read_csv(folders[0] / "exposures.csv")["acquired"].dtype == object


@pytest.mark.xdist_group("read_results")
def test_ids_stay_text_when_they_are_numbers(folders):
    results = culture_sim.read_results(folders[0])
    ex = results.exposures
    assert set(ex["agent"]) == {str(k) for k in range(6)}
    imitators = ex[ex["role"] == "imitator"]
    assert str(ex["model"].dtype) == "string" and imitators["model"].isin(set(ex["agent"])).all()
    assert str(results.transmission["model"].dtype) == "string"
    assert str(results.diffusion["tradition"].dtype) == "string"
    assert ex["generation"].isna().sum() == 0 and str(ex["generation"].dtype) == "Int64"


@pytest.mark.xdist_group("read_results")
def test_points_parquet_stores_each_parameter_with_its_type(folders):
    schema = pq.read_schema(folders[1] / "points.parquet")
    assert str(schema.field("transmission.conformity").type) == "double"
    assert str(schema.field("alice.proposals").type) == "int64"
    assert str(schema.field("turnover").type) in ("string", "large_string")
    points = culture_sim.read_results(folders[1]).points
    assert points["turnover"].isna().sum() == 4  # null in points: missing, not "None"


@pytest.mark.xdist_group("read_results")
def test_tables_are_read_when_asked_for_and_named_with_their_paths(folders, tmp_path):
    folder = tmp_path / "copy"
    shutil.copytree(folders[0], folder)
    # a table this version does not know is read too, with pandas' defaults
    (folder / "extra.csv").write_text("run_id,x\n0,1.5\n")
    results = culture_sim.read_results(folder)
    assert results.paths["extra"] == folder / "extra.csv"
    assert results["extra"]["x"].tolist() == [1.5]
    assert str(results["extra"]["run_id"].dtype) == "Int64"  # a known column: its type
    with pytest.raises(KeyError, match="no table 'nope'"):
        results["nope"]
    with pytest.raises(FileNotFoundError):
        culture_sim.read_results(tmp_path / "missing")
