"""The tables of a results folder, loaded once for every figure (:func:`load_results`).

A :class:`Results` holds pandas DataFrames of ``exposures.csv``, ``runs.csv``, ``ticks.csv``
if present, ``points.csv`` and ``manifest.json``, with the sweep points and their labels.
The figures of a large population are drawn from a seeded sample of its arms
(:data:`FIGURE_ARMS`), and the graph figures from the arms nearest the demonstrators
(:data:`MAX_NETWORK_NODES`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np
import pandas as pd

from ..batch.frames import read_table
from ..batch.manifest import read_manifest
from ..scenario.design import point_labels

__all__ = [
    "FIGURE_ARMS",
    "FIGURE_SEED",
    "MAX_NETWORK_NODES",
    "Results",
    "is_nan",
    "load_results",
]

#: Arms the figures of a larger population are drawn from: a seeded random sample of this
#: many (the demonstrators always among them), so that figures cost the same at any size
#: (the scenario's ``output.figure_arms`` and ``output.figure_seed`` change both).
FIGURE_ARMS = 1000
#: Seed of that sample.
FIGURE_SEED = 0
#: Nodes of the observation graph drawn at most: beyond, the demonstrators and the arms
#: nearest them (breadth first over who attended to whom).
MAX_NETWORK_NODES = 300


@dataclass
class Results:
    """The tables of a results folder, loaded once for every figure.

    Attributes:
        out_dir: The folder.
        exposures: ``exposures.csv`` (``agent`` and ``model`` as strings).
        runs: ``runs.csv``.
        ticks: ``ticks.csv`` or ``None``.
        manifest: ``manifest.json`` or ``None``.
        sample: ``{"arms", "of", "seed"}`` when ``exposures`` holds the rows of a sample of
            the arms only (a population larger than :data:`FIGURE_ARMS`), else ``None``.
        neighbourhood: With a sample, the first run's rows of the demonstrators and the arms
            nearest them (:data:`MAX_NETWORK_NODES`), for the graph figures.
    """

    out_dir: Path
    exposures: object
    runs: object
    ticks: object | None = None
    manifest: dict | None = None
    points_table: object | None = None
    sample: dict | None = None
    neighbourhood: object | None = None
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def sample_note(self) -> str:
        """What the figures were drawn from, when the population was sampled (else "")."""
        if not self.sample:
            return ""
        s = self.sample
        return f"{s['arms']:,} of {s['of']:,} arms (random sample, seed {s['seed']})"

    @property
    def content(self) -> dict | None:
        """The resolved scenario recorded in the manifest."""
        if not self.manifest:
            return None
        scen = self.manifest.get("scenario") or {}
        return scen.get("content") if isinstance(scen, dict) else None

    @property
    def swept(self) -> list[str]:
        """The swept and designed paths (points.csv's, else the columns before ``agent``)."""
        if self.points_table is not None:
            return [c for c in self.points_table.columns if c not in ("point_id", "label")]
        cols = list(self.exposures.columns)
        try:
            swept = cols[cols.index("seed") + 1 : cols.index("agent")]
        except ValueError:
            return []
        return [c for c in swept if c != "point_id"]

    @property
    def learning_exposures(self) -> int | None:
        """Learning exposures per generation (the scenario's ``exposures``), if known."""
        c = self.content
        return int(c["exposures"]) if c and "exposures" in c else None

    def points(self) -> list[tuple]:
        """The sweep points present, in run order (one ``()`` without a sweep)."""
        if not self.swept:
            return [()]
        df = self.exposures.sort_values("run_id")
        seen: list[tuple] = []
        for key in df[self.swept].itertuples(index=False, name=None):
            if key not in seen:
                seen.append(key)
        return seen

    def point_label(self, key: tuple) -> str:
        """The point's label: points.csv's, else :func:`~culture_sim.scenario.design.point_labels`.

        Args:
            key: The point's swept values, as :meth:`points` gives them.
        """
        return self.kept("labels", self._labels).get(_key(key), "all runs")

    def kept(self, name: str, make: Callable[[], Any]) -> Any:
        """What the figures derive from this folder, made once (``make()``) and kept.

        The figures of a folder share what is costly to derive (the first run's traces, the
        graph, the emergent behaviours): do not modify what this returns.
        """
        if name not in self._cache:
            self._cache[name] = make()
        return self._cache[name]

    def labels_of(self, df) -> list[str]:
        """The point label of each row of ``df`` (a table of this folder)."""
        if not self.swept:
            return [self.point_label(())] * len(df)
        keys = df[self.swept].itertuples(index=False, name=None)
        return [self.point_label(k) for k in keys]

    def _labels(self) -> dict[tuple, str]:
        """Point (its swept values, NaN as None) -> label."""
        points = self.points()
        table = self.points_table
        if table is not None and "point_id" in self.exposures and "label" in table:
            first = self.exposures.drop_duplicates("point_id")
            by_id = dict(zip(table["point_id"].astype(str), table["label"], strict=True))
            keys = first[self.swept].itertuples(index=False, name=None) if self.swept else [()]
            got = {
                _key(k): by_id.get(str(pid))
                for k, pid in zip(keys, first["point_id"], strict=False)
            }
            if all(got.get(_key(k)) is not None for k in points):
                return got
        labels = point_labels([dict(zip(self.swept, _key(k), strict=True)) for k in points])
        return dict(zip(map(_key, points), labels, strict=True))

    def spring_positions(self, graph, seed: int = 0) -> dict:
        """The seeded spring layout of ``graph`` (networkx's), kept for the next figure of it.

        The graph figures (``network``, ``diffusion_graph``) draw the same graph
        (:func:`graph_records`); its layout is the costliest part of either.
        """
        key = ("spring", seed)
        got = self._cache.get(key)
        if got is None or got[0] is not graph:
            got = (graph, nx.spring_layout(graph.to_undirected(as_view=True), seed=seed))
            self._cache[key] = got
        return got[1]

    def of_point(self, key: tuple, df=None):
        """The rows of one sweep point: of ``exposures``, or of ``df`` (a table of the folder)."""
        df = self.exposures if df is None else df
        for p, v in zip(self.swept, key, strict=True):
            df = df[df[p] == v] if not is_nan(v) else df[df[p].isna()]
        return df


def _key(values) -> tuple:
    """Swept values as a dictionary key: NaN (a missing value read from a table) as None."""
    return tuple(None if is_nan(v) else v for v in values)


def is_nan(v) -> bool:
    """Whether ``v`` is a NaN (a missing value read from a table); False for non-numbers."""
    try:
        return bool(np.isnan(v))
    except TypeError:
        return False


def load_results(out_dir: str | Path) -> Results:
    """Read the tables of a results folder (of a large population: a sample of its arms).

    When ``exposures`` holds more arms than the figures draw (:data:`FIGURE_ARMS`, or the
    scenario's ``output.figure_arms``), only the rows of a seeded sample of them are read
    (:attr:`Results.sample`), and the first run's rows of the arms nearest the demonstrators
    (:attr:`Results.neighbourhood`): a first pass reads four columns, the second parses the
    chosen rows only.
    """
    out = Path(out_dir)

    def table(name: str, **kw):
        try:
            return read_table(out, name, **kw)
        except FileNotFoundError:
            return None

    manifest = read_manifest(out)
    res = Results(out, None, None, None, manifest)
    narrow = table("exposures", columns=["run_id", "agent", "model", "role"])
    if narrow is None:
        raise FileNotFoundError(f"{out} has no exposures.csv or exposures.parquet")
    chosen = _sample_arms(res, narrow)
    exposures = table("exposures", rows=None if chosen is None else chosen[0] | chosen[1])
    if chosen is not None:
        sampled, near = (m[chosen[0] | chosen[1]] for m in chosen)
        res.neighbourhood = exposures[near].reset_index(drop=True)
        exposures = exposures[sampled].reset_index(drop=True)
    runs = table("runs")
    runs = pd.DataFrame() if runs is None else runs
    ticks = table("ticks")
    points = table("points")
    if points is not None and "point_id" in exposures:
        # parameters whose values are lists or mappings live in points.csv only: join them
        # in by point_id (as categories: one copy of each value, not one per row)
        for frame in (exposures, runs):
            if "point_id" not in frame:
                continue
            for col in points.columns:
                if col not in ("point_id", "label") and col not in frame:
                    values = dict(zip(points["point_id"], points[col], strict=True))
                    frame[col] = frame["point_id"].map(values).astype("category")
    res.exposures, res.runs, res.ticks, res.points_table = exposures, runs, ticks, points
    return res


def _figure_options(res: Results) -> tuple[int, int]:
    """``(arms, seed)`` of the figures' sample: the scenario's ``output``, else the defaults."""
    opts = (res.content or {}).get("output") or {}
    arms, seed = opts.get("figure_arms"), opts.get("figure_seed")
    return int(FIGURE_ARMS if arms is None else arms), int(FIGURE_SEED if seed is None else seed)


def _sample_arms(res: Results, narrow):
    """Choose the arms the figures draw when there are more than that; set ``res.sample``.

    The demonstrators are always in the sample; the others are drawn uniformly without
    replacement. Vectorised over ``narrow`` (``run_id, agent, model, role`` of every row),
    so that what the figures cost afterwards does not depend on the population.

    Returns:
        ``None`` (every arm is drawn), or two boolean row masks over the table: the rows of
        the sampled arms, and the first run's rows of the arms nearest the demonstrators.
    """
    arms, seed = _figure_options(res)
    agents = pd.unique(narrow["agent"])
    if len(agents) <= arms:
        return None
    demos = pd.unique(narrow.loc[narrow["role"] == "demonstrator", "agent"])
    others = np.setdiff1d(agents, demos)
    rng = np.random.default_rng(seed)
    picked = rng.choice(others, size=max(arms - len(demos), 0), replace=False)
    keep = np.concatenate([demos, picked])
    first = (narrow["run_id"] == narrow["run_id"].min()).to_numpy()
    hood = _nearest(narrow[first], demos, MAX_NETWORK_NODES)
    res.sample = {"arms": len(keep), "of": len(agents), "seed": seed}
    return narrow["agent"].isin(keep).to_numpy(), first & narrow["agent"].isin(hood).to_numpy()


def _nearest(rows, start, limit: int) -> list:
    """Up to ``limit`` arms: ``start`` then breadth first over who attended to whom.

    ``rows``: one run's exposures (``model`` attended to by ``agent``), edges taken both ways.
    """
    links = rows[["model", "agent"]].dropna().drop_duplicates()
    links = links[links["model"].astype(str) != ""]
    seen = list(dict.fromkeys(start))[:limit]
    frontier = seen
    while frontier and len(seen) < limit:
        near = links["agent"][links["model"].isin(frontier)]
        near = np.concatenate([near.to_numpy(), links["model"][links["agent"].isin(frontier)]])
        known = set(seen)
        frontier = [v for v in dict.fromkeys(near.tolist()) if v not in known][: limit - len(seen)]
        seen += frontier
    return seen
