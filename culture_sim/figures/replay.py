"""The first run of a results folder again: its last traces and its observation graph.

Traces are drawn from ``ticks.csv`` when the run wrote it (``output.ticks: true``); otherwise
the first run is *replayed* from the manifest's resolved scenario with its seed (runs are
deterministic, so the replay is that run) and only its last exposures are drawn
(:func:`last_exposure_traces`). The graph figures share :func:`graph_records`. A manifest
whose scenario is not the tables' one raises :class:`ManifestMismatch`.
"""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import numpy as np
import pandas as pd

from ..batch.manifest import content_sha256
from ..scenario.load import check_limits
from ..scenario.parts import build_parts
from ..scenario.runs import expand_runs
from ..scenario.schema import Scenario
from ..scenario.validate import validate_data
from .results import Results

__all__ = ["MAX_REPLAY_AGENT_TICKS", "ManifestMismatch", "last_exposure_traces", "graph_records"]

#: Largest run replayed to draw its traces when ticks.csv was not written (agents x ticks).
MAX_REPLAY_AGENT_TICKS = 500_000


class ManifestMismatch(ValueError):
    """The manifest's scenario is not the one the tables were written from (edited)."""


def _first_run_spec(res: Results):
    """The first run of the folder's scenario, re-derived from its manifest and checked.

    The manifest may have been edited: its scenario must pass the limits
    (:func:`~culture_sim.scenario.load.check_limits`). In a manifest a run wrote (one that
    records ``content_sha256``) it must also have that hash and give the first run the seed
    the tables hold; a replay must give their agents (:func:`last_exposure_traces`).

    Raises:
        ManifestMismatch: The manifest's scenario is not the tables' one.
        ScenarioError: It is invalid or beyond the limits.
    """
    c = res.content
    if not c:
        return None
    scen = res.manifest.get("scenario") or {}
    written = scen.get("content_sha256") is not None  # by a run (not a folder made by hand)
    if written and scen["content_sha256"] != content_sha256(c):
        raise ManifestMismatch(
            "the scenario in manifest.json does not have the content_sha256 it records "
            "(the manifest was edited): the runs are not re-derived from it"
        )
    run_id = int(res.exposures["run_id"].min())
    spec = _run_spec(c, scen.get("path"), run_id)
    if spec is None:
        return None
    rows = res.exposures[res.exposures["run_id"] == run_id]
    seeds = {int(x) for x in rows["seed"].dropna()} if "seed" in rows else set()
    if written and seeds and seeds != {int(spec.seed)}:
        raise ManifestMismatch(
            f"the scenario in manifest.json gives run {run_id} the seed {spec.seed}, the "
            f"tables hold seed {sorted(seeds)[0]}: they were not written from it"
        )
    return spec


def _run_spec(content: dict, source: str | None, run_id: int | None):
    """The run ``run_id`` of the resolved scenario ``content`` (``None``: its lowest id).

    The content is validated and its limits checked before any run is derived.
    """
    sc = validate_data(content, file="manifest.json")
    check_limits(sc)
    if source:
        sc.set_origin(str(Path(source).resolve()))
    if run_id is None:
        return min(expand_runs(sc), key=lambda s: s.run_id, default=None)
    return next((s for s in expand_runs(sc) if s.run_id == run_id), None)


def _replay(spec):
    """``(run_id, model result, ticks)``: the run ``spec`` again, its ticks recorded.

    The ticks are the model's tick table as it is (columns), not the records' rows of plain
    values that ``execute_run`` would make of it.
    """
    from ..scenario.build import build_model  # the model and Mesa: only to replay a run

    result = build_model(spec, record_ticks=True, collect=False).run()
    ticks = pd.DataFrame(result.ticks)
    ticks["run_id"] = spec.run_id
    return spec.run_id, result, ticks


def last_exposure_traces(res: Results) -> tuple[int, dict] | None:
    """The first run's last recorded exposure of each agent.

    Returns ``(run_id, {agent: (lengths, tips (k, 2), final state)})``, from ticks.csv or by
    replaying the run. Made once per :class:`Results` (:meth:`Results.kept`).
    """
    return res.kept("traces", lambda: _last_exposure_traces(res))


def _last_exposure_traces(res: Results) -> tuple[int, dict] | None:
    """:func:`last_exposure_traces`, made."""
    ticks, run_id = res.ticks, int(res.exposures["run_id"].min())
    if ticks is None or ticks.empty:
        if not _replayable(res):
            return None
        spec = _first_run_spec(res)
        if spec is None:
            return None
        run_id, _, ticks = _replay(spec)
    ticks = ticks[ticks["run_id"] == run_id]
    meta = res.exposures[res.exposures["run_id"] == run_id].drop_duplicates("agent")
    if set(ticks["agent"]) != set(meta["agent"]):
        raise ManifestMismatch(
            f"run {run_id} replayed from manifest.json has other agents than the tables "
            "hold: the manifest's scenario is not the one they were written from"
        )
    lengths = {
        a: [float(x) for x in str(ln).split("|")]
        for a, ln in zip(meta["agent"], meta["lengths"], strict=True)
    }
    out = {}
    for agent, rows in ticks.groupby("agent", sort=False):
        rows = rows.sort_values("tick")
        last = rows[rows["exposure"] == rows["exposure"].max()]
        before = rows[rows["tick"] < last["tick"].min()]
        ln = lengths.get(agent)
        if ln is None:
            continue
        start = np.array([[sum(ln), 0.0]])  # outstretched: reset at the exposure's start
        if len(before) and not _resets(res.content, agent, meta):
            start = np.array([[before["tip_x"].iloc[-1], before["tip_y"].iloc[-1]]])
        pts = np.vstack([start, last[["tip_x", "tip_y"]].to_numpy(float)])
        state = [int(x) for x in str(last["state"].iloc[-1]).split("|")]
        out[agent] = (ln, pts, state)
    return run_id, out


def _replayable(res: Results) -> bool:
    """Whether replaying the first run is cheap (figures must not cost a run's time).

    Not for a sampled population, nor beyond :data:`MAX_REPLAY_AGENT_TICKS` agents x ticks.
    """
    if res.sample is not None:
        return False
    ex = res.exposures
    rows = int((ex["run_id"] == ex["run_id"].min()).sum())  # agents x exposures
    per_exposure = int((res.content or {}).get("ticks_per_exposure") or 72)
    return rows * per_exposure <= MAX_REPLAY_AGENT_TICKS


def graph_records(res: Results):
    """``(rows, graph)`` of the graph figures: the first run's rows and who observes whom.

    The graph is the scenario's (rebuilt from the manifest) when the folder is small; for a
    sampled population it is the :attr:`Results.neighbourhood` with the edges of who
    attended to whom among it (rebuilding a large population would cost a run's time).
    Computed once per :class:`Results` (the graph figures share it; do not modify it).
    """
    return res.kept("graph_records", lambda: _graph_records(res))


def _graph_records(res: Results):
    df = res.exposures
    if res.sample is not None:
        rows = res.neighbourhood
        graph = nx.DiGraph()
        graph.add_nodes_from(_unique(rows["agent"]))
        links = rows[rows["model"].isin(set(rows["agent"]))]
        graph.add_edges_from(zip(links["model"], links["agent"], strict=True))
        return rows, graph
    rows = df[df["run_id"] == int(df["run_id"].min())]
    graph = None
    try:
        spec = _first_run_spec(res)
    except Exception:  # noqa: BLE001 - fall back on the attention records
        spec = None
    if spec is not None:
        graph = build_parts(Scenario.model_validate(spec.scenario), spec.seed).graph
    return rows, graph


def _unique(values) -> list:
    """The distinct values in order of first appearance."""
    return pd.unique(values).tolist()


def _resets(content: dict | None, agent: str, meta) -> bool:
    """Whether ``agent``'s last exposure starts outstretched, not where the previous ended.

    Demonstrators, synchronised imitators and the generational demonstration exposure do.
    """
    role = meta.loc[meta["agent"] == agent, "role"]
    if len(role) and role.iloc[0] == "demonstrator":
        return True
    if not content or content.get("protocol") == "generational":
        return True
    sync = (content.get("alice") or {}).get("synchronize", True)
    for entry in content.get("agents") or []:
        if entry.get("id") == agent and (entry.get("alice") or {}).get("synchronize") is not None:
            sync = entry["alice"]["synchronize"]
    pop = content.get("population") or {}
    if pop and (pop.get("alice") or {}).get("synchronize") is not None:
        sync = pop["alice"]["synchronize"]
    return bool(sync)
