"""The data of ``culture-sim nbda``: a CSV of acquisitions with a network file, or a results folder.

:func:`read_user_data` reads the user's data, :func:`folder_diffusions` the runs of a results
folder (each run's graph rebuilt from the manifest's scenario and seed); both return a
:class:`Dataset` of diffusions grouped for the fits, and raise
:class:`~culture_sim.scenario.errors.ScenarioError` naming the file and field that is wrong.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import networkx as nx
import numpy as np
import pandas as pd
from pydantic import ValidationError
from scipy import sparse

from ...batch.manifest import read_manifest
from ...scenario.errors import ScenarioError
from ...scenario.graphs import read_graph_file
from ...scenario.parts import build_parts
from ...scenario.runs import expand_runs
from ...scenario.schema import Scenario
from .model import Diffusion

__all__ = ["Dataset", "read_network", "read_user_data", "folder_diffusions", "TIES"]


@dataclass
class Dataset:
    """The diffusions to fit, grouped (one fit per group), and what to say about them.

    Attributes:
        groups: Group label (``""`` for one group; the ``point_id`` of each sweep point of a
            results folder when it has several) -> its diffusions, pooled.
        source: What the data are, for ``nbda.md``.
        notes: Choices made on the data, for ``nbda.md``.
        out: The default output folder.
        group_column: The column of ``nbda.csv`` naming the group (when there are several).
    """

    groups: dict[str, list[Diffusion]]
    source: str
    notes: list[str]
    out: Path
    group_column: str = "point_id"


def _bad(file, field: str, expected: str, got: str | None = None) -> ScenarioError:
    return ScenarioError(field, expected, got, file=str(file))


def read_network(path, undirected: bool = False):
    """Read an edge list or GraphML file as ``graph: {kind: file}`` does (``u v`` = v observes u).

    Raises:
        ScenarioError: Naming the file and the line or edge that is wrong.
    """
    try:
        return read_graph_file(str(path), "auto", undirected)
    except ScenarioError as e:
        where = e.path.replace("graph.path", "").strip(" ()")
        raise _bad(path, where, e.expected, e.got) from None


def _weights(graph, nodes: list[str], attention: bool = False) -> sparse.csr_matrix:
    """``[i, j] = a_ji`` over ``nodes``; ``attention``: each row divided by its sum."""
    out = sparse.csr_matrix(nx.to_scipy_sparse_array(graph, nodelist=nodes, weight="weight").T)
    if attention:
        total = np.asarray(out.sum(axis=1)).ravel()
        inverse = np.divide(1.0, total, where=total > 0, out=np.zeros_like(total))
        out = sparse.csr_matrix(sparse.diags(inverse) @ out)
    return out


def _csv_rows(path: Path):
    """``(header, [(line number, cells)])`` of a CSV file, every row the header's length."""
    if not path.is_file():
        raise _bad(path, "", "an existing CSV file")
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = [(reader_line, row) for reader_line, row in _numbered(csv.reader(fh))]
    except (UnicodeDecodeError, csv.Error, OSError) as e:
        raise _bad(path, "", "a readable UTF-8 CSV file", f"a {type(e).__name__}") from None
    if not rows:
        raise _bad(path, "", "a header line with the columns individual and time (or order)")
    header = [h.strip() for h in rows[0][1]]
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise _bad(path, f"line {line}", f"{len(header)} fields (as the header)", f"{len(row)}")
    return header, rows[1:]


def _numbered(reader):
    for row in reader:
        if any(cell.strip() for cell in row):
            yield reader.line_num, row


_TRUE, _FALSE = {"true", "yes", "1"}, {"false", "no", "0", ""}


def _number(text: str, path, field: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _bad(path, field, what, "not a number") from None
    if not math.isfinite(value) or value < 0:
        raise _bad(path, field, what, "a negative number" if value < 0 else "not finite")
    return value


def read_user_data(
    acquisitions,
    network,
    *,
    end: float | None = None,
    undirected: bool = False,
    ties: str = "apart",
) -> Dataset:
    """A diffusion from a CSV of acquisitions and a network file.

    The CSV has a column ``individual`` and a column ``time`` (or ``order``): empty = never
    seen to acquire, 0 = knowledgeable from the start; an optional ``demonstrator`` column
    (true/false) marks those knowledgeable from the start too. Individuals of the network
    that the CSV does not list never acquired. ``end`` is the end of the observation (default
    the last time recorded).

    Raises:
        ScenarioError: A missing file or column, a malformed line, a negative or non-numeric
            time, an individual not in the network or listed twice (naming file and field).
    """
    path = Path(acquisitions)
    graph = read_network(network, undirected)
    header, rows = _csv_rows(path)
    column = _time_column(path, header)
    nodes = list(graph.nodes)
    times = _acquisition_times(path, header, rows, column, set(nodes), network)
    t = np.array([times.get(v, math.inf) for v in nodes])
    acquired = t[np.isfinite(t) & (t > 0)]
    if not len(acquired):
        raise _bad(path, column, "at least one individual that acquired after the start")
    last = float(acquired.max())
    if end is not None and end < last:
        raise _bad(
            "--end",
            "",
            f"an end of the observation at or after the last {column}",
            f"{end:g} < {last:g}",
        )
    notes = _user_notes(t, len(times), column)
    d = Diffusion(
        nodes, _weights(graph, nodes), t, last if end is None else float(end), column == "time"
    )
    d.ties = ties
    notes.append(TIES[ties])
    source = f"acquisitions {path}, network {network}" + (" (undirected)" if undirected else "")
    return Dataset({"": [d]}, source, notes, path.parent)


def _time_column(path: Path, header) -> str:
    """The acquisitions CSV's column of times (``time``, else ``order``); checks its columns."""
    if "individual" not in header:
        raise _bad(path, "individual", "a column named individual")
    column = next((c for c in ("time", "order") if c in header), None)
    if column is None:
        raise _bad(path, "time", "a column named time (or order)")
    return column


def _user_notes(t: np.ndarray, listed: int, column: str) -> list[str]:
    """What a user's diffusion holds (``t``: each individual's time, ``listed`` in the CSV)."""
    acquired = int((np.isfinite(t) & (t > 0)).sum())
    notes = [
        f"individuals: {len(t)} (network), of which {int((t == 0).sum())} "
        f"knowledgeable from the start and {acquired} acquired"
    ]
    unlisted = len(t) - listed
    if unlisted:
        notes.append(f"{unlisted} individual(s) of the network not in the CSV: never acquired")
    if column == "order":
        notes.append("an order only: OADA alone (TADA needs times)")
    return notes


def _acquisition_times(path: Path, header, rows, column: str, known: set, network) -> dict:
    """``{individual: time}`` of the CSV's lines (``inf``: never acquired; 0: from the start).

    Raises:
        ScenarioError: A line without a name, with a name not in the network or listed
            before, a malformed time or demonstrator flag.
    """
    times: dict = {}
    what = f"a {column} >= 0 (0: knowledgeable from the start; empty: never acquired)"
    for line, row in rows:
        cells = dict(zip(header, (c.strip() for c in row), strict=True))
        name = cells["individual"]
        if not name:
            raise _bad(path, f"line {line}, individual", "a name")
        if name not in known:
            raise _bad(
                path,
                f"line {line}, individual",
                f"an individual of the network {network}",
                "a name that is not in it",
            )
        if name in times:
            raise _bad(
                path, f"line {line}, individual", "each individual once", "a name listed before"
            )
        text = cells[column]
        value = math.inf if not text else _number(text, path, f"line {line}, {column}", what)
        flag = cells.get("demonstrator", "").lower()
        if flag not in _TRUE | _FALSE:
            raise _bad(path, f"line {line}, demonstrator", "true or false (or empty)")
        if flag in _TRUE:
            if text and value != 0:
                raise _bad(path, f"line {line}, {column}", "0 or empty for a demonstrator")
            value = 0.0
        times[name] = value
    return times


#: What each treatment of ties means, for ``nbda.md``.
TIES = {
    "apart": "ties apart: individuals recorded at the same time did not learn from each other",
    "together": "ties together: individuals recorded at the same time count as knowledgeable "
    "to everyone observing them from that time on (in a run, an imitator watches its "
    "model's performance of the same exposure, which may be the model's first of it)",
}
#: The columns of a results folder's acquisitions.csv the fit reads.
_ACQUISITION_COLUMNS = ("run_id", "agent", "first_exposure")


def _folder_scenario(folder: Path):
    """The folder's scenario (from its manifest), its graph file path made absolute."""
    manifest = read_manifest(folder) or {}
    scen = manifest.get("scenario") or {}
    content = scen.get("content")
    if not isinstance(content, dict):
        raise _bad(folder / "manifest.json", "scenario.content", "the scenario of the runs")
    graph = dict(content.get("graph") or {})
    if graph.get("kind") == "file" and not Path(graph["path"]).is_absolute():
        base = Path(scen["path"]).parent if scen.get("path") else Path.cwd()
        graph["path"] = str((base / graph["path"]).resolve())
        content = {**content, "graph": graph}
    try:
        return Scenario.model_validate(content)
    except ValidationError as e:
        raise _bad(
            folder / "manifest.json",
            "scenario.content",
            "a valid scenario",
            f"{e.error_count()} problem(s)",
        ) from None


def _run_diffusion(spec, rows, file: Path, ties: str) -> Diffusion:
    """The diffusion of one run: its graph rebuilt, its acquisitions from ``rows``."""
    parts = build_parts(Scenario.model_validate(spec.scenario), spec.seed)
    nodes = list(parts.graph.nodes)
    index = {v: k for k, v in enumerate(nodes)}
    times = np.full(len(nodes), math.inf)
    exposures = int(spec.scenario["exposures"])
    for agent, first in zip(rows["agent"].astype(str), rows["first_exposure"], strict=True):
        if agent not in index:
            raise _bad(
                file, "agent", f"an agent of run {spec.run_id}'s graph", "a name that is not in it"
            )
        if first == first:  # not empty
            if not 0 <= first < exposures:
                raise _bad(
                    file, "first_exposure", f"an exposure 0 .. {exposures - 1}", f"{first:g}"
                )
            times[index[agent]] = float(first) + 1.0  # acquired during exposure `first`
    for s in parts.specs:
        if s.is_demonstrator:
            times[index[s.id]] = 0.0
    weights = _weights(parts.graph, nodes, attention=True)
    steps = np.arange(1.0, exposures + 1)  # every exposure is an observation
    return Diffusion(nodes, weights, times, float(exposures), True, steps, ties)


def folder_diffusions(folder, ties: str = "together") -> Dataset:
    """The diffusions of a results folder: one per run, pooled per sweep point.

    Each run's graph is rebuilt from the manifest's scenario and seed. Time ``k`` is the end
    of exposure ``k - 1`` (an arm whose ``first_exposure`` is ``e`` acquired during exposure
    ``e``); demonstrators know the behaviour from the start; the observation ends after the
    last exposure. By default (``ties="together"``) an arm counts as knowledgeable to the
    others from the exposure in which it acquired: an imitator watches its model's
    performance of the same exposure, and in the karate study more than a quarter of the
    acquisitions followed a model that acquired in that exposure. The weight ``a_ji`` is the
    probability that ``i`` attends to ``j`` in an exposure (the edge's weight over the sum
    of ``i``'s incoming weights), so a connection of 1 means every model ``i`` may watch
    knows the behaviour.

    Raises:
        ScenarioError: No acquisitions.csv or manifest, missing columns, unknown agents.
    """
    folder = Path(folder)
    file, frame = _read_acquisitions(folder)
    scenario = _folder_scenario(folder)
    specs = {s.run_id: s for s in expand_runs(scenario)}
    groups: dict[int, list[Diffusion]] = {}
    for run_id, rows in frame.groupby("run_id", sort=True):
        spec = specs.get(int(run_id))
        if spec is None:
            raise _bad(file, "run_id", "a run of the folder's scenario", f"{run_id}")
        groups.setdefault(spec.point_id, []).append(_run_diffusion(spec, rows, file, ties))
    if not groups:
        raise _bad(file, "", "at least one run's acquisitions")
    notes = _folder_notes(frame, scenario, groups, ties)
    label = {k: ("" if len(groups) == 1 else str(k)) for k in groups}
    return Dataset(
        {label[k]: v for k, v in sorted(groups.items())}, f"results folder {folder}", notes, folder
    )


def _read_acquisitions(folder: Path) -> tuple:
    """``(file, frame)``: the folder's acquisitions.csv, its ``first_exposure`` as numbers."""
    file = folder / "acquisitions.csv"
    if not file.is_file():
        raise _bad(
            folder, "", "a results folder with acquisitions.csv (written by culture-sim run)"
        )
    try:
        frame = pd.read_csv(file, dtype={"agent": str})
    except (pd.errors.ParserError, UnicodeDecodeError, ValueError) as e:
        raise _bad(file, "", "a CSV file", f"a {type(e).__name__}") from None
    for c in _ACQUISITION_COLUMNS:
        if c not in frame.columns:
            raise _bad(file, c, f"a column named {c}")
    first = pd.to_numeric(frame["first_exposure"], errors="coerce")
    if (first.isna() & frame["first_exposure"].notna()).any():
        raise _bad(file, "first_exposure", "an exposure number (or empty)", "text")
    if not first.notna().any():
        raise _bad(file, "first_exposure", "at least one imitator that acquired")
    return file, frame.assign(first_exposure=first)


def _folder_notes(frame, scenario, groups: dict, ties: str) -> list[str]:
    """What the report says of a folder's diffusions: runs, points, ties, traditions, choice."""
    n_runs = sum(len(v) for v in groups.values())
    notes = [
        f"runs: {n_runs}, pooled per sweep point ({len(groups)} point(s)); one exposure = one "
        "unit of time; the network weights are attention probabilities",
    ]
    notes.append(TIES[ties])
    if "tradition" in frame.columns and frame["tradition"].nunique() > 1:
        notes.append(
            f"{frame['tradition'].nunique()} traditions were acquired: the fit is of "
            "acquiring any seeded tradition"
        )
    choice = (scenario.model_dump(mode="json").get("transmission") or {}).get("choice")
    if choice not in (None, "weight"):
        notes.append(
            f"transmission.choice is {choice}: attention is not in proportion to "
            "the weights the fit assumes"
        )
    return notes
