"""Every shipped scenario gives the results it gave before (golden fixtures).

``tests/golden/<scenario>/`` holds the tables of every scenario in ``scenarios/`` as recorded by
``tests/golden/make_golden.py``, with ``provenance.json`` (the commit and versions they were
recorded at, and the replicate count where a large study was recorded with fewer).
New versions may add columns and files; the recorded columns must hold the same text, row by
row, on both engines. The reference engine is checked on the first replicate of each point
(replicate seeds do not depend on how many replicates run), the compiled one on every
recorded run.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import pandas as pd
import pytest

from culture_sim.cli import main

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = Path(__file__).resolve().parent / "golden"
SCENARIOS = sorted((ROOT / "scenarios").rglob("*.yaml"))
#: Studies are long: checked with ``pytest -m slow``.
SLOW = {
    "emergence_rings",
    "fidelity_chain",
    "topology",
    "sobol_s7",
    "karate_one_tradition",
    "karate_two_traditions",
    "two_communities",
    "traits_side_by_side",
}
#: Per-scenario timeouts (s) beyond the default 600: sobol_s7 is ~90 s of CPU on the compiled
#: engine, much more on the reference one, and longer on a loaded machine.
LONG = {"sobol_s7": 5400}
#: Populations and the longest paper scenarios take tens of seconds each on the reference
#: engine: also ``-m slow`` there. By default their fixtures are checked on the compiled engine,
#: and tests/test_kernels.py checks that both engines agree bit for bit on the same features
#: (rings, mixed joint counts, correspondences, copy noise, granularity).
SLOW_REFERENCE = {
    "small_world",
    "conformity",
    "prestige",
    "turnover",
    "inference_conformity",
    "traits_conformity",
    "traits_side_by_side",
    "noise_chain",
    "fig10_correspondence",
    "s8_2_ring6",
    "s8_2_ring6_mixed",
    "granularity",
}
#: Columns whose meaning changed on purpose since the fixtures were made (column -> why).
CHANGED: dict[str, str] = {
    # swept values that are mappings or lists are no longer repeated on every row
    # of exposures.csv and runs.csv; they are in points.csv (as JSON), joined by point_id
    "graph": "the swept graph mapping moved to points.csv (topology study)",
    "alice.metric": "the swept metric mapping moved to points.csv (fidelity_chain study)",
    "converged_tick": "an alias of stable_tick, every imitator periodic for "
    "measures.stable_for exposures (default 3) instead of one window, which a random arm can "
    "satisfy by chance",
}


def _recorded_replicates(scenario: Path) -> int | None:
    """The replicate count the fixture of ``scenario`` was recorded with, if not its own."""
    path = GOLDEN / scenario.stem / "provenance.json"
    return json.loads(path.read_text()).get("replicates") if path.exists() else None


def _read(path: Path) -> pd.DataFrame:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as fh:
        return pd.read_csv(fh, dtype=str, keep_default_na=False)


def _keys(runs: pd.DataFrame, columns: list[str]) -> list[tuple[str, ...]]:
    return list(zip(*(runs[c] for c in columns), strict=True))


def _compare(golden_dir: Path, out: Path, subset: bool) -> None:
    """Compare the recorded tables with ``out``'s; ``subset``: ``out`` ran fewer replicates."""
    run_ids = None
    if subset:  # fewer replicates: match runs by their seed (stable), translate their run_id
        want_runs, got_runs = _read(golden_dir / "runs.csv.gz"), _read(out / "runs.csv")
        # A design gives every point the same replicate seeds (common random numbers), so a
        # seed names a run only together with its point.
        key = [c for c in ("point_id", "seed") if c in want_runs.columns]
        by_key = dict(zip(_keys(want_runs, key), want_runs["run_id"], strict=True))
        assert len(by_key) == len(want_runs), f"runs.csv: {key} do not name one run each"
        run_ids = dict(zip(got_runs["run_id"], map(by_key.get, _keys(got_runs, key)), strict=True))
    for fixture in sorted(golden_dir.glob("*.csv.gz")):
        table = fixture.name.removesuffix(".gz")
        want, got = _read(fixture), _read(out / table)
        if run_ids is not None and "run_id" in want.columns:  # (points.csv has no runs)
            got = got.assign(run_id=got["run_id"].map(run_ids))
            want = want[want["run_id"].isin(set(run_ids.values()))]
        cols = [c for c in want.columns if c != "wall_s" and c not in CHANGED]
        missing = [c for c in cols if c not in got.columns]
        assert not missing, f"{table}: columns gone: {missing}"
        assert len(got) == len(want), f"{table}: {len(got)} rows, expected {len(want)}"
        want = want[cols].reset_index(drop=True)
        got = got[cols].reset_index(drop=True)
        for col in cols:
            diff = (want[col] != got[col]).to_numpy().nonzero()[0]
            assert not len(diff), (
                f"{table} column {col!r} differs at row {diff[0]}: "
                f"{got[col][diff[0]]!r}, expected {want[col][diff[0]]!r} ({len(diff)} rows)"
            )


def _run(scenario: Path, out: Path, *extra: str) -> None:
    # in this process: the results are the subject here, not the process (tests/test_cli.py
    # runs the command), and one process loads the compiled kernels once for all scenarios
    args = ["run", str(scenario), "--out", str(out), "--workers", "1", "--quiet", "--no-plots"]
    assert main([*args, *extra]) == 0


def _params(engine: str):
    for path in SCENARIOS:
        slow = path.stem in SLOW or (engine == "reference" and path.stem in SLOW_REFERENCE)
        marks = [pytest.mark.slow] if slow else []
        if path.stem in LONG:
            marks.append(pytest.mark.timeout(LONG[path.stem]))
        yield pytest.param(path, engine, marks=marks, id=f"{engine}-{path.stem}")


@pytest.mark.parametrize(("scenario", "engine"), [*_params("fast"), *_params("reference")])
def test_scenario_gives_the_recorded_results(scenario, engine, tmp_path):
    extra = ["--set", f"engine={engine}"]
    subset = engine == "reference"
    replicates = 1 if subset else _recorded_replicates(scenario)
    if replicates is not None:
        extra += ["--set", f"replicates={replicates}"]
    _run(scenario, tmp_path / "out", *extra)
    _compare(GOLDEN / scenario.stem, tmp_path / "out", subset)


def test_every_scenario_has_a_fixture():
    missing = [p.stem for p in SCENARIOS if not (GOLDEN / p.stem).is_dir()]
    assert not missing, f"no golden fixture for {missing}: run tests/golden/make_golden.py"
