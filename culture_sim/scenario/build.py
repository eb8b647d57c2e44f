"""From a validated scenario to run specifications, models and records.

:func:`expand_runs` lays out the runs of a scenario (the full sweep grid in the scenario's
order, then the replicates of each point) as small picklable :class:`RunSpec` s;
:func:`build_model` turns one into a :class:`~culture_sim.model.CultureModel`;
:func:`execute_run` builds, runs and returns its :class:`RunRecords` (what the batch runner
writes to CSV).

Seeds: run ``(point, replicate)`` gets the first 63 bits of
``SeedSequence(seed, spawn_key=(*key(point), replicate))``, ``key(point)`` being four 32-bit
words of the sha256 of the point's ``path -> value`` pairs (sorted by path). Adding a
replicate or a sweep value (or reordering the sweep) never changes an existing run's seed.
The values drawn by a ``design:`` (:mod:`.design`) are left out of ``key(point)``: every design
point of a grid point sees the same seeds (common random numbers), so adding samples never
changes a seed either.
The run's seed seeds the model; the random embodiment layout of a population uses
``[seed, 1]``, a random graph generator ``[seed, 2]`` (truncated to 32 bits for networkx).

Examples:
    >>> from culture_sim.scenario import load_scenario
    >>> runs = expand_runs(load_scenario("embedded:quickstart"))
    >>> runs[0].run_id, runs[0].replicate, runs[0].point
    (0, 0, {})
"""

from __future__ import annotations

import copy
import gc
import hashlib
import itertools
import json
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..engine.contract import BUILTIN_GENERATORS
from .collector import paused_collection
from .design import design_of, design_points
from .errors import ScenarioError, format_path
from .graphs import build_graph, file_agent_ids
from .limits import check_run_count, check_run_memory
from .paths import FROZEN_PATHS, check_path, parse_path, set_path
from .schema import Scenario
from .validate import validate_data

__all__ = [
    "RunSpec",
    "RunRecords",
    "expand_runs",
    "build_model",
    "execute_run",
    "run_records",
    "check_scenario",
    "derive_seed",
    "run_seed",
    "find_point",
    "scenario_points",
    "count_points",
    "resolve_point",
    "build_parts",
    "parts_of_run",
    "RUN_FIELDS",
    "MAX_ACTIONS",
]

#: runs.csv fields that come from a run (after run_id, replicate, seed, swept columns, status,
#: message, wall_s).
RUN_FIELDS = [
    "n_agents",
    "n_edges",
    "converged_tick",
    "traditions",
    "diversity_shannon",
    "diversity_simpson",
    "consensus",
    "majority_share",
    "tradition_survival",
    "stable_tick",
    "consensus_tick",
    "spread_share",
    "t50",
    "spread_radius",
    "acquisition_distance_rho",
    "t50_acquired",
]
#: Longest behaviour (actions per exposure) a scenario may give.
MAX_ACTIONS = 100_000


@dataclass(frozen=True)
class RunSpec:
    """One run of a scenario (small and picklable).

    Attributes:
        run_id: Position in the grid (sweep points in grid order, then replicates).
        replicate: Replicate number within the point (0-based).
        seed: The run's seed (see the module docstring).
        point: Swept dotted path -> value: the sweep's paths in order, then the design's.
        scenario: The resolved scenario content (plain data) for this point.
        point_id: The point's number (grid points in order, each crossed with the design's
            points in order).
    """

    run_id: int
    replicate: int
    seed: int
    point: dict
    scenario: dict
    point_id: int = 0


@dataclass
class RunRecords:
    """What one run produced, ready for the CSV writers.

    Attributes:
        exposures: One row per agent x exposure, keys ``EXPOSURE_COLUMNS`` in order (a
            :class:`~culture_sim.model.rows.ColumnRows`: dicts read from columns).
        run: The runs.csv fields after the run columns (:data:`RUN_FIELDS`).
        ticks: One row per agent x tick (``agent, exposure, tick, action, state, tip_x,
            tip_y, error``; a :class:`~culture_sim.model.rows.ColumnRows`) when the scenario
            asks for ``output.ticks``, else ``None``.
        tables: The ``diffusion``, ``fidelity_by_distance``, ``transmission``,
            ``acquisitions`` and ``traditions`` rows.
    """

    exposures: Sequence[dict]
    run: dict
    ticks: Sequence[dict] | None
    tables: dict = field(default_factory=dict)


# --- seeds and points -------------------------------------------------------------------------
def _point_key(point: dict) -> tuple[int, ...]:
    text = json.dumps(sorted(point.items()), sort_keys=True, separators=(",", ":"))
    digest = hashlib.sha256(text.encode()).digest()
    return tuple(int.from_bytes(digest[4 * k : 4 * k + 4], "little") for k in range(4))


def derive_seed(master: int, point: dict, replicate: int) -> int:
    """The seed of replicate ``replicate`` of sweep point ``point``.

    Examples:
        >>> derive_seed(7, {}, 0) == derive_seed(7, {}, 0) != derive_seed(7, {}, 1)
        True
    """
    ss = np.random.SeedSequence(int(master), spawn_key=(*_point_key(point), int(replicate)))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def scenario_points(scenario: Scenario) -> list[dict]:
    """Every point (``path -> value``): the sweep's full grid, each crossed with the design's.

    In the order of ``points.csv`` (the index is the ``point_id``).
    """
    paths = list(scenario.sweep)
    grid = [
        dict(zip(paths, values, strict=True))
        for values in itertools.product(*(scenario.sweep[p] for p in paths))
    ]
    if scenario.design is None:
        return grid
    drawn = design_of(scenario).points
    return [{**g, **d} for g in grid for d in drawn]


def count_points(scenario: Scenario) -> int:
    """How many points :func:`scenario_points` gives: grid points x design points.

    A design's points are counted from its parameters, not drawn
    (:func:`~culture_sim.scenario.design.design_points`), so that the run-count limit
    refuses a design of 10^9 points before they would fill the memory.

    Raises:
        ScenarioError: A design parameter that does not exist, is swept too, is fixed per
            run, or has a range the field refuses.
    """
    n = 1
    for values in scenario.sweep.values():
        n *= len(values)
    if scenario.design is not None:
        n *= design_points(scenario)
    return n


def run_seed(scenario: Scenario, point: dict, replicate: int) -> int:
    """The seed of replicate ``replicate`` at ``point`` (``path -> value``) of ``scenario``.

    Only the values of swept paths count (a design's drawn values do not, see the module's
    doc), so a value that is not on the sweep's grid gets the seed the command line gives it
    once the value is added to the sweep.
    """
    swept = {k: v for k, v in point.items() if k in scenario.sweep}
    return derive_seed(scenario.seed, swept, replicate)


def find_point(scenario: Scenario, values: dict, index: int = 0) -> tuple[dict, int | None]:
    """The point of ``scenario`` that has ``values`` (``path -> value``), and its point id.

    The candidates are the scenario's points (:func:`scenario_points`) whose values equal
    ``values``; when none does (a value off the sweep's grid or the design), they are the
    scenario's points with ``values`` put in place of their own (repeats left out), and have
    no point id. ``index`` picks one of the candidates, in order.

    Raises:
        ScenarioError: ``index`` is not the index of a candidate.

    Examples:
        >>> from culture_sim.scenario import load_scenario
        >>> sweep = load_scenario("scenarios/sweep.yaml")
        >>> find_point(sweep, {"alice.looseness": 0.1}), find_point(sweep, {}, 1)
        (({'alice.looseness': 0.1}, 1), ({'alice.looseness': 0.1}, 1))
        >>> find_point(sweep, {"alice.looseness": 0.05})
        ({'alice.looseness': 0.05}, None)
    """
    points = scenario_points(scenario)
    ids = [k for k, p in enumerate(points) if all(p.get(q) == v for q, v in values.items())]
    candidates = [(points[k], k) for k in ids]
    if not candidates:
        for p in points:
            moved = {**p, **values}
            if moved not in [c for c, _ in candidates]:
                candidates.append((moved, None))
    if not 0 <= int(index) < len(candidates):
        where = "points with these values" if values else "points"
        raise ScenarioError(
            "point",
            f"an integer in 0..{len(candidates) - 1} (the scenario has {len(candidates)} {where})",
            repr(index),
        )
    point, point_id = candidates[int(index)]
    return dict(point), point_id


def resolve_point(scenario: Scenario, point: dict) -> Scenario:
    """The scenario with one sweep point's values set, validated (sweep emptied).

    Raises:
        ScenarioError: A sweep path that does not exist or a value the schema refuses, named
            ``sweep["path"][k]``.
    """
    # the validated content (not the file's raw mapping), so that a model_copy(update=...)
    # of a loaded scenario is honoured
    raw = scenario.model_dump(mode="json")
    raw.pop("sweep", None)
    raw.pop("design", None)
    for path, value in point.items():
        if path in scenario.sweep and value in scenario.sweep[path]:
            field = ("sweep", path)
            where = format_path((*field, scenario.sweep[path].index(value)))
        elif path in scenario.sweep:  # a value off the grid (ScenarioModel)
            field = ("sweep", path)
            where = f"{format_path(field)} (the value {value!r})"
        else:  # drawn by the design
            field = ("design", "parameters", path)
            where = f"{format_path(field)} (the value {value!r})"
        try:
            parts = parse_path(path)
        except ValueError as e:
            raise ScenarioError(format_path(field), str(e)) from None
        problem = check_path(parts, FROZEN_PATHS)
        if problem:
            raise ScenarioError(format_path(field), problem)
        try:
            set_path(raw, parts, copy.deepcopy(value))
        except ScenarioError as e:
            raise ScenarioError(format_path(field), e.expected, e.got) from None
        try:
            validate_data(raw)
        except ScenarioError as e:
            raise ScenarioError(
                where, f"{e.expected} (at {e.path or 'the top level'})", e.got
            ) from None
    sc = validate_data(raw)
    base = Path(scenario.source).parent if scenario.source else Path.cwd()
    if sc.graph.kind == "file" and not Path(sc.graph.path).is_absolute():
        sc = sc.model_copy(
            update={
                "graph": sc.graph.model_copy(update={"path": str((base / sc.graph.path).resolve())})
            }
        )
    sc._source, sc._sha256 = scenario._source, scenario._sha256
    return sc


def expand_runs(scenario: Scenario) -> list[RunSpec]:
    """Every run of ``scenario``: sweep points in grid order, then replicates.

    ``run_id = point_index * replicates + replicate``.
    """
    check_run_count(scenario, count_points(scenario))  # before building a list of every run
    key = json.dumps(scenario.model_dump(mode="json"), sort_keys=True)
    cached = scenario._runs_cache
    if cached is not None and cached[0] == key:  # model_copy keeps private attributes
        return list(cached[1])
    runs = []
    for p_idx, point in enumerate(scenario_points(scenario)):
        content = resolve_point(scenario, point).model_dump(mode="json")
        for r in range(scenario.replicates):
            runs.append(
                RunSpec(
                    run_id=p_idx * scenario.replicates + r,
                    replicate=r,
                    seed=run_seed(scenario, point, r),
                    point=dict(point),
                    scenario=content,
                    point_id=p_idx,
                )
            )
    scenario._runs_cache = (key, tuple(runs))
    return list(runs)


# --- agents -------------------------------------------------------------------------------------
def _shares(size: int, shares: list[float]) -> list[int]:
    """Largest-remainder counts (ties: the embodiment listed first)."""
    total = sum(shares)
    exact = [size * s / total for s in shares]
    counts = [int(np.floor(x)) for x in exact]
    order = sorted(range(len(shares)), key=lambda j: (-(exact[j] - counts[j]), j))
    for j in order[: size - sum(counts)]:
        counts[j] += 1
    return counts


def _layout(pop: dict, seed: int) -> list[int]:
    """Embodiment index of each node of a population."""
    counts = _shares(pop["size"], [e["share"] for e in pop["embodiments"]])
    if pop["assign"] == "alternate":
        slots = sorted(((k + 0.5) / c, j) for j, c in enumerate(counts) for k in range(c))
        return [j for _, j in slots]
    layout = [j for j, c in enumerate(counts) for _ in range(c)]
    if pop["assign"] == "random":
        layout = np.random.default_rng([seed, 1]).permutation(layout).tolist()
    return layout


def _merge_alice(base: dict, *overrides: dict | None) -> dict:
    out = copy.deepcopy(base)
    for o in overrides:
        for k, v in (o or {}).items():
            if v is not None:
                out[k] = copy.deepcopy(v)
    return out


def _to_schedule(block, n_joints: int, path: str):
    from ..model.specs import EmbodimentSchedule

    if block is None:
        return None
    if isinstance(block, list):
        changes = []
        for k, c in enumerate(block):
            if len(c["lengths"]) != n_joints:
                raise ScenarioError(
                    f"{path}[{k}].lengths",
                    f"{n_joints} segment lengths (the arm's joint count)",
                    str(len(c["lengths"])),
                )
            changes.append((int(c["exposure"]), tuple(float(x) for x in c["lengths"])))
        return EmbodimentSchedule(changes=tuple(changes))

    def rule(b, p):
        if b is None:
            return None
        if b.get("until") is not None and len(b["until"]) != n_joints:
            raise ScenarioError(
                f"{p}.until",
                f"{n_joints} segment lengths (the arm's joint count)",
                str(len(b["until"])),
            )
        if b.get("until") is not None and b["add"] == 0:
            raise ScenarioError(f"{p}.add", "a non-zero change when until is given", "0")
        return EmbodimentSchedule(
            every=int(b["every"]),
            add=float(b["add"]),
            until=None if b.get("until") is None else tuple(float(x) for x in b["until"]),
            start=int(b.get("start") or 0),
            then=rule(b.get("then"), f"{p}.then"),
        )

    return rule(block, path)


def _check_rule_direction(block, lengths, path: str) -> None:
    """A rule's ``add`` must move every segment towards ``until``."""
    current = list(lengths)
    p = path
    while isinstance(block, dict):
        until = block.get("until")
        if until is not None:
            add = block["add"]
            wrong = [
                i for i, (a, b) in enumerate(zip(current, until, strict=True)) if (b - a) * add < 0
            ]
            if wrong:
                raise ScenarioError(
                    f"{p}.add", f"a change towards until {until} from {current}", repr(add)
                )
            current = list(until)
        block = block.get("then")
        p += ".then"


def _behaviour(text: str, lengths: list[float], step: int, path: str) -> np.ndarray:
    from ..rabit.behaviour import BehaviourError, resolve_behaviour

    try:
        actions = resolve_behaviour(text, max_actions=MAX_ACTIONS)
    except RecursionError:
        raise ScenarioError(
            path, "a behaviour nested less deeply (groups within groups within ...)"
        ) from None
    except (OverflowError, MemoryError):
        raise ScenarioError(
            path, f"a behaviour of at most {MAX_ACTIONS:,} actions (repetition counts too large)"
        ) from None
    except BehaviourError as e:
        got = None
        if e.position < len(text):
            got = (
                repr(text[max(0, e.position - 10) : e.position + 10])
                + f" at character {e.position}"
            )
        raise ScenarioError(
            path,
            f"a behaviour in the paper's notation or a name: "
            f"{e.expected}" + ("" if got else f" (at character {e.position})"),
            got,
        ) from None
    n = actions.shape[1] if lengths is None else len(lengths)
    if actions.shape[1] != n:
        raise ScenarioError(
            path,
            f"actions of {n} joint changes (one per segment of lengths "
            f"{[float(x) for x in lengths]})",
            f"actions of {actions.shape[1]}",
        )
    bad = np.flatnonzero(~np.all(np.isin(actions, (-step, 0, step)), axis=1))
    if bad.size:
        k = int(bad[0])
        raise ScenarioError(
            path,
            f"joint changes in {{-{step}, 0, {step}}} (the step)",
            f"action {k} = {actions[k].tolist()}",
        )
    return actions


@dataclass
class _Parts:
    specs: list
    graph: object
    paths: list[str]  # the field path of each agent
    turnover: object = None  # TurnoverSettings or None


def _transmission(base: dict, override: dict | None, path: str):
    """The ``TransmissionSettings`` of one imitator (the scenario's block, then overrides)."""
    from ..model.transmission import TransmissionSettings

    merged = _merge_alice(base, override)
    try:
        return TransmissionSettings(**merged)
    except ValueError as e:
        raise ScenarioError(path, f"valid transmission settings ({e})") from None


def _turnover(data: dict, specs, sc: Scenario):
    """The run's ``TurnoverSettings`` (or ``None``), checked against the population."""
    from ..model.transmission import TurnoverSettings

    block = data.get("turnover")
    if block is None:
        return None
    if sc.protocol == "generational":
        raise ScenarioError(
            "turnover",
            "no turnover with protocol: generational (its generations learn one after "
            "the other from a fixed demonstration; use protocol: concurrent)",
        )
    imitators = [s for s in specs if not s.is_demonstrator]
    if block["count"] is not None and block["count"] > len(imitators):
        raise ScenarioError(
            "turnover.count",
            f"at most the number of imitators ({len(imitators)})",
            str(block["count"]),
        )
    if data["population"] is not None:
        embodiments = tuple(
            (tuple(float(x) for x in e["lengths"]), float(e["share"]))
            for e in data["population"]["embodiments"]
        )
    else:
        embodiments = tuple((s.lengths, 1.0) for s in imitators)
    return TurnoverSettings(
        every=block["every"],
        fraction=block["fraction"],
        count=block["count"],
        who=block["who"],
        embodiment=block["embodiment"],
        embodiments=embodiments,
    )


def _initial_layout(pop: dict, demos: dict, seed: int) -> dict[int, str]:
    """Which learner node of a population starts with which ``population.initial`` behaviour.

    Largest-remainder counts of the learners (shares summing below 1 leave the rest
    outstretched), laid on the learner nodes in an order shuffled per run.
    """
    shares = pop.get("initial") or {}
    if not shares:
        return {}
    learners = [n for n in range(pop["size"]) if n not in demos]
    texts = list(shares)
    rest = max(0.0, 1.0 - sum(shares.values()))
    counts = _shares(len(learners), [shares[t] for t in texts] + [rest])
    order = np.random.default_rng([seed, 3]).permutation(len(learners)).tolist()
    out, k = {}, 0
    for text, c in zip(texts, counts, strict=False):
        for node in order[k : k + c]:
            out[learners[node]] = text
        k += c
    return out


def _set_initials(specs: list, initials: list, ticks: int, step: int) -> None:
    """Give the ideal learners of ``initials`` their initial behaviour (one exposure long).

    A behaviour written for another joint count is mapped onto the arm through its
    correspondence, as the arm would copy it.
    """
    from ..model.transmission import copied_behaviour

    parsed: dict = {}
    for k, text, path in initials:
        s = specs[k]
        if text not in parsed:
            parsed[text] = _behaviour(text, None, step, path)
        actions = parsed[text]
        if len(actions) != ticks:
            raise ScenarioError(
                path,
                f"a behaviour of {ticks} actions (one exposure, as long as the demonstrators' "
                "or ticks_per_exposure)",
                f"{len(actions)} actions in {text!r}",
            )
        actions = copied_behaviour(actions, len(s.lengths), step, s.alice.correspondence)
        specs[k] = replace(s, initial=actions, initial_label=text)


def _check_prestige(specs, paths, tpaths, graph) -> None:
    """A prestige attribute must be a number > 0 on every node."""
    checked = {"in_degree"}
    for s, tp in zip(specs, tpaths, strict=True):
        t = s.transmission
        if s.is_demonstrator or t.choice != "prestige" or t.prestige in checked:
            continue
        checked.add(t.prestige)
        for a in graph.nodes:
            v = graph.nodes[a].get(t.prestige)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
                raise ScenarioError(
                    f"{tp}.prestige",
                    "in_degree or a node attribute that is a number > 0 on every node "
                    f"(node {a} has {t.prestige} = {v!r})",
                    repr(t.prestige),
                )


def build_parts(sc: Scenario, seed: int) -> _Parts:
    """The agents (``AgentSpec`` s) and observation graph of one run, checked.

    Raises:
        ScenarioError: A problem only the whole scenario shows (behaviour vs arm, edges vs
            ids, protocol vs graph, imitators observing nobody, ...).
    """
    from ..alice.generators import GENERATORS
    from ..alice.settings import AliceSettings
    from ..model.specs import AgentSpec

    data = sc.model_dump(mode="json")
    step = data["step"]
    base_alice = data["alice"]
    if base_alice["generator"] not in GENERATORS:
        raise ScenarioError(
            "alice.generator",
            f"one of {', '.join(sorted(GENERATORS))}",
            repr(base_alice["generator"]),
        )

    entries = []  # (path, id, lengths, behaviour_text, behaviour_path, alice, schedule, spath)
    if data["agents"] is not None:
        seen: dict[str, int] = {}
        for i, a in enumerate(data["agents"]):
            p = f"agents[{i}]"
            if a["id"] in seen:
                raise ScenarioError(
                    f"{p}.id",
                    f"a unique agent id (agents[{seen[a['id']]}] has it already)",
                    repr(a["id"]),
                )
            seen[a["id"]] = i
            if a["behaviour"] is not None and a["alice"] is not None:
                raise ScenarioError(
                    f"{p}.alice",
                    "no alice settings on a demonstrator (it "
                    "performs its behaviour and does not learn)",
                )
            if a["behaviour"] is not None and a["transmission"] is not None:
                raise ScenarioError(
                    f"{p}.transmission",
                    "no transmission settings on a demonstrator (it performs its "
                    "behaviour and attends to nobody)",
                )
            if a["behaviour"] is not None and a["embodiment_schedule"] is not None:
                raise ScenarioError(
                    f"{p}.embodiment_schedule",
                    "no embodiment schedule on a demonstrator (schedules change learners)",
                )
            for key in ("learner", "initial"):
                if a["behaviour"] is not None and a[key] is not None:
                    raise ScenarioError(
                        f"{p}.{key}", f"no {key} on a demonstrator (it performs its behaviour)"
                    )
            entries.append(
                (
                    p,
                    a["id"],
                    a["lengths"],
                    a["behaviour"],
                    f"{p}.behaviour",
                    (a["alice"], f"{p}.alice"),
                    a["embodiment_schedule"],
                    f"{p}.embodiment_schedule",
                    (a["transmission"], f"{p}.transmission"),
                    (
                        a["learner"] or data["learner"],
                        f"{p}.learner" if a["learner"] else "learner",
                    ),
                    (a["initial"], f"{p}.initial"),
                )
            )
    else:
        pop = dict(data["population"])
        names = None
        if data["graph"]["kind"] == "file":
            names = file_agent_ids(data["graph"]["path"], data["graph"].get("format", "auto"))
            if pop["size"] is not None and pop["size"] != len(names):
                raise ScenarioError(
                    "population.size",
                    f"the graph file's node count {len(names)} (or no size)",
                    str(pop["size"]),
                )
            pop["size"] = len(names)
        position = {n: k for k, n in enumerate(names or [])}
        layout = _layout(pop, seed)
        demos: dict[int, tuple[int, dict]] = {}
        for k, d in enumerate(pop["demonstrators"]):
            if isinstance(d["node"], str):
                if d["node"] not in position:
                    shown = ", ".join((names or [])[:8]) + (", ..." if len(names or []) > 8 else "")
                    raise ScenarioError(
                        f"population.demonstrators[{k}].node",
                        "a node number, or a node name of the graph file"
                        + (f" ({shown})" if names else ""),
                        repr(d["node"]),
                    )
                d = {**d, "node": position[d["node"]]}
            if d["node"] >= pop["size"]:
                raise ScenarioError(
                    f"population.demonstrators[{k}].node",
                    f"a node below the population size {pop['size']}",
                    str(d["node"]),
                )
            if d["node"] in demos:
                raise ScenarioError(
                    f"population.demonstrators[{k}].node",
                    f"a node not already given (demonstrators[{demos[d['node']][0]}])",
                    str(d["node"]),
                )
            demos[d["node"]] = (k, d)
        initial = _initial_layout(pop, demos, seed)
        learner = (
            pop["learner"] or data["learner"],
            "population.learner" if pop["learner"] else "learner",
        )
        for node in range(pop["size"]):
            p = f"population (node {node})"
            lengths = pop["embodiments"][layout[node]]["lengths"]
            beh, bpath = None, p
            if node in demos:
                k, d = demos[node]
                lengths = d["lengths"] or lengths
                beh, bpath = d["behaviour"], f"population.demonstrators[{k}].behaviour"
                p = f"population.demonstrators[{k}]"
            aid = names[node] if names else str(node)
            entries.append(
                (
                    p,
                    aid,
                    lengths,
                    beh,
                    bpath,
                    (pop["alice"], "population.alice"),
                    None,
                    "",
                    (pop["transmission"], "population.transmission"),
                    learner,
                    (initial.get(node), "population.initial"),
                )
            )

    specs, paths, tpaths = [], [], []
    corr_paths: dict[int, str] = {}  # imitator index -> where its correspondence was set
    first_len: tuple[int, str] | None = None
    # the settings of one override block are made once: a population's imitators share theirs
    alice_of: dict = {}
    transmission_of: dict = {}
    lengths_of: dict = {}  # and the arms of one embodiment its lengths tuple
    initials = []  # (spec index, text, path)
    for entry in entries:
        p, aid, lengths, beh, bpath, (alice_o, apath), sched, spath, (tr_o, tpath) = entry[:9]
        (learner, lpath), (initial, ipath) = entry[9:]
        own_lengths = tuple(float(x) for x in lengths)
        own_lengths = lengths_of.setdefault(own_lengths, own_lengths)
        tpaths.append(tpath if tr_o is not None else "transmission")
        if beh is not None:
            actions = _behaviour(beh, lengths, step, bpath)
            if first_len is None:
                first_len = (len(actions), bpath)
            elif len(actions) != first_len[0]:
                raise ScenarioError(
                    bpath,
                    f"{first_len[0]} actions like {first_len[1]} (every "
                    "demonstrator performs one exposure in the same time)",
                    f"{len(actions)} actions",
                )
            specs.append(AgentSpec(aid, own_lengths, actions))
        else:
            own = (alice_o or {}).get("correspondence") is not None
            corr_paths[len(specs)] = f"{apath}.correspondence" if own else "alice.correspondence"
            settings = alice_of.get((id(alice_o), apath))
            if settings is None:
                merged = _merge_alice(base_alice, alice_o)
                if merged["generator"] not in GENERATORS:
                    raise ScenarioError(
                        f"{apath}.generator",
                        f"one of {', '.join(sorted(GENERATORS))}",
                        repr(merged["generator"]),
                    )
                try:
                    settings = AliceSettings.of(merged)
                except ValueError as e:
                    raise ScenarioError(apath, f"valid ALICE settings ({e})") from None
                alice_of[id(alice_o), apath] = settings
            schedule = _to_schedule(sched, len(lengths), spath)
            if isinstance(sched, dict):
                _check_rule_direction(sched, lengths, spath)
            if schedule is not None:
                for e in range(sc.exposures):
                    now = schedule.lengths_at(e, lengths)
                    if min(now) <= 0:
                        raise ScenarioError(
                            spath, "segment lengths that stay > 0", f"{list(now)} at exposure {e}"
                        )
            if (id(tr_o), tpath) not in transmission_of:
                transmission_of[id(tr_o), tpath] = _transmission(data["transmission"], tr_o, tpath)
            if initial is not None:
                if learner != "ideal":
                    raise ScenarioError(
                        ipath,
                        f"learner: ideal for an initial behaviour (set at {lpath}; an ALICE "
                        "learner acquires its behaviour by watching)",
                    )
                initials.append((len(specs), initial, ipath))
            specs.append(
                AgentSpec(
                    aid,
                    own_lengths,
                    alice=settings,
                    schedule=schedule,
                    transmission=transmission_of[id(tr_o), tpath],
                    learner=learner,
                )
            )
        paths.append(p)
    _set_initials(specs, initials, first_len[0] if first_len else sc.ticks_per_exposure, step)

    check_run_memory(
        sc,
        agents=len(specs),
        ticks=first_len[0] if first_len else sc.ticks_per_exposure,
        joints=max(len(s.lengths) for s in specs),
        field=first_len[1] if first_len else "ticks_per_exposure",
    )
    if sc.engine == "fast":
        custom = sorted(
            {s.alice.generator for s in specs if not s.is_demonstrator} - set(BUILTIN_GENERATORS)
        )
        if custom:
            raise ScenarioError(
                "engine",
                "auto or reference for registered generating "
                f"mechanisms ({', '.join(custom)}): the fast engine runs the "
                "built-in ones only",
                "'fast'",
            )
    ids = [s.id for s in specs]
    graph = build_graph(data["graph"], ids, int(np.random.default_rng([seed, 2]).integers(2**31)))
    if data["isolated_imitators"] == "drop":
        keep = _drop_isolated(specs, graph)
        if not any(not specs[k].is_demonstrator for k in keep):
            raise ScenarioError(
                "isolated_imitators",
                "a graph on which some imitator observes somebody (drop leaves out every "
                "imitator that observes nobody, and here that is every one of them)",
                "'drop'",
            )
        specs, paths = [specs[k] for k in keep], [paths[k] for k in keep]
        tpaths = [tpaths[k] for k in keep]
        corr_paths = {j: corr_paths[k] for j, k in enumerate(keep) if k in corr_paths}
    _check_graph(sc, specs, paths, graph)
    _check_correspondences(specs, graph, corr_paths)
    _check_prestige(specs, paths, tpaths, graph)
    return _Parts(specs, graph, paths, _turnover(data, specs, sc))


def _drop_isolated(specs, graph) -> list[int]:
    """Remove imitators that observe nobody, repeatedly (``isolated_imitators: drop``).

    Dropping an agent removes its out-edges, which may leave another imitator observing
    nobody: that one goes too, until every imitator left has a model. Returns the positions
    of the agents kept.
    """
    keep = list(range(len(specs)))
    while True:
        gone = [k for k in keep if not specs[k].is_demonstrator and not graph.pred[specs[k].id]]
        if not gone:
            break
        graph.remove_nodes_from(specs[k].id for k in gone)
        keep = [k for k in keep if k not in set(gone)]
    return keep


def _check_correspondences(specs, graph, corr_paths: dict[int, str]) -> None:
    """A matrix (or partial list) must fit the imitator and every model it may watch."""
    from ..rabit.correspondence import correspondence_matrix

    n_joints = {s.id: len(s.lengths) for s in specs}
    for k, path in corr_paths.items():
        s = specs[k]
        if s.alice.correspondence.kind not in ("matrix", "partial"):
            continue
        for u in sorted(graph.predecessors(s.id)):
            try:
                correspondence_matrix(s.alice.correspondence, len(s.lengths), n_joints[str(u)])
            except ValueError as e:
                raise ScenarioError(
                    path, f"a correspondence that fits agent {s.id} and its model {u}: {e}"
                ) from None


def _check_graph(sc: Scenario, specs, paths, graph) -> None:
    import networkx as nx

    generational = sc.protocol == "generational"
    for s, p in zip(specs, paths, strict=True):
        # (graph.pred, not graph.in_degree: a degree view refers back to its graph, and that
        # cycle would keep the graph until the cyclic collector runs, see execute_run)
        if not s.is_demonstrator and not graph.pred[s.id]:
            if generational:
                raise ScenarioError(
                    "graph",
                    f"a path from a demonstrator to imitator {s.id!r} "
                    f"({p}) for the generational protocol; it observes nobody "
                    "(u -> v means v observes u)",
                )
            raise ScenarioError(
                "graph",
                f"an in-edge for imitator {s.id!r} ({p}): it "
                "observes nobody (u -> v means v observes u; isolated_imitators: drop "
                "leaves such imitators out; a directed generator takes undirected: true)",
            )
    if generational:
        demos = [s.id for s in specs if s.is_demonstrator]
        if not demos:
            raise ScenarioError(
                "protocol",
                "a demonstrator for the generational protocol "
                "(an agent with a behaviour), or protocol: concurrent",
            )
        if not nx.is_directed_acyclic_graph(graph):
            cycle = [u for u, _ in nx.find_cycle(graph)]
            raise ScenarioError(
                "graph",
                "a graph without cycles for the generational protocol (or protocol: concurrent)",
                "the cycle " + " -> ".join(cycle + cycle[:1]),
            )
        reached = set(demos)
        for d in demos:
            reached |= nx.descendants(graph, d)
        for s, p in zip(specs, paths, strict=True):
            if s.id not in reached:
                raise ScenarioError(
                    "graph",
                    f"a path from a demonstrator to imitator {s.id!r} "
                    f"({p}) for the generational protocol",
                )


def _structure_depends_on_seed(sc: Scenario) -> bool:
    if sc.population is not None and sc.population.initial:
        return True
    if (
        sc.population is not None
        and sc.population.assign == "random"
        and len(sc.population.embodiments) > 1
    ):
        return True
    return sc.graph.kind == "generator" and sc.graph.seed is None


def check_scenario(scenario: Scenario) -> None:
    """Build every run's agents and graph once (no model) so that problems show at load time.

    Runs whose structure cannot differ (no random layout or graph) are checked once per point.
    """
    if scenario.output.format == "parquet":
        import importlib.util

        if importlib.util.find_spec("pyarrow") is None:
            raise ScenarioError(
                "output.format",
                "csv, or parquet with pyarrow installed: pip install 'culture-sim[parquet]'",
                "'parquet'",
            )
    runs = expand_runs(scenario)
    _checked.clear()
    with paused_collection():  # as a run's build (execute_run): little to free meanwhile
        _check_runs(scenario, runs)


def _check_runs(scenario: Scenario, runs: list[RunSpec]) -> None:
    done: set = set()
    for spec in runs:
        sc = Scenario.model_validate(spec.scenario)
        key = json.dumps(spec.scenario, sort_keys=True)
        if _structure_depends_on_seed(sc):
            key += f"#{spec.seed}"
        if key in done:
            continue
        done.add(key)
        try:
            parts = build_parts(sc, spec.seed)
        except ScenarioError as e:
            if spec.point:
                # name the sweep point only when the scenario without the sweep is fine
                build_parts(resolve_point(scenario, {}), spec.seed)
                where = ", ".join(f"{k}={v!r}" for k, v in spec.point.items())
                raise ScenarioError(
                    e.path, f"{e.expected} (at the sweep point {where})", e.got
                ) from None
            raise
        if len(runs) == 1:  # kept for the run (its model building would make them again)
            _checked[_parts_key(sc, spec.seed)] = parts


#: The parts :func:`check_scenario` built for a scenario of one run, until its run takes them.
_checked: dict[str, _Parts] = {}


def _parts_key(sc: Scenario, seed: int) -> str:
    return json.dumps(sc.model_dump(mode="json"), sort_keys=True) + f"#{seed}"


def parts_of_run(sc: Scenario, seed: int) -> _Parts:
    """:func:`build_parts` of a run, or the parts the check of its scenario made (once).

    A population's parts take a while to make (about a second at 10,000 arms); a scenario
    of one run is checked by building them, then run (or described, by ``culture-sim
    validate``) in the same process at once. The same scenario and seed give the same parts,
    and no one else holds the ones kept, so the model may take them as its own.
    """
    if _checked:
        parts = _checked.pop(_parts_key(sc, seed), None)
        _checked.clear()
        if parts is not None:
            return parts
    return build_parts(sc, seed)


# --- models and runs ----------------------------------------------------------------------------
def model_arguments(sc: Scenario, seed: int, *, record_ticks: bool | None = None) -> dict:
    """The :class:`~culture_sim.model.CultureModel` arguments of scenario ``sc`` run with ``seed``.

    Args:
        sc: A scenario without a sweep (one point, see :func:`resolve_point`).
        seed: The run's seed (structure and model).
        record_ticks: Override the scenario's ``output.ticks`` (e.g. to replay a run's traces).
    """
    parts = parts_of_run(sc, seed)
    return dict(
        agents=parts.specs,
        graph=parts.graph,
        exposures=sc.exposures,
        protocol=sc.protocol,
        ticks_per_exposure=sc.ticks_per_exposure,
        step=sc.step,
        record_ticks=sc.output.ticks if record_ticks is None else record_ticks,
        engine=sc.engine,
        max_period=sc.max_period,
        rng=seed,
        turnover=parts.turnover,
        acquired_identity=sc.measures.acquired_identity,
        acquired_disparity=sc.measures.acquired_disparity,
        stable_for=sc.measures.stable_for,
    )


def build_model(spec: RunSpec, *, record_ticks: bool | None = None, collect: bool = True):
    """The :class:`~culture_sim.model.CultureModel` of one run.

    Args:
        spec: The run.
        record_ticks: Override the scenario's ``output.ticks`` (e.g. to replay a run's traces).
        collect: Fill the model's DataCollector at each exposure end (see ``CultureModel``).
    """
    from ..model.model import CultureModel

    sc = Scenario.model_validate(spec.scenario)
    return CultureModel(
        **model_arguments(sc, spec.seed, record_ticks=record_ticks), collect=collect
    )


def plain_value(v):
    """``v`` as a Python value if it is a numpy scalar, else ``v`` itself."""
    if isinstance(v, np.generic):
        return v.item()
    return v


def _plain_rows(rows: list[dict], columns=None) -> list[dict]:
    """``rows`` (keys ``columns``, default the first row's) with numpy scalars as Python values.

    Column by column: a column holding no numpy scalar is taken as it is.
    """
    if not rows:
        return []
    if columns is None:
        columns = tuple(rows[0])
        if any(tuple(r) != columns for r in rows):  # rows of different keys: one by one
            return [{k: plain_value(v) for k, v in r.items()} for r in rows]
    values = [_plain_column([r.get(c) for r in rows]) for c in columns]
    return [dict(zip(columns, vals, strict=True)) for vals in zip(*values, strict=True)]


def _plain_column(values: list) -> list:
    """``values`` with numpy scalars as Python values (the list itself if it holds none)."""
    from ..model.rows import FloatColumn

    if isinstance(values, FloatColumn):  # Python floats and None by construction: not read
        return values
    if any(issubclass(t, np.generic) for t in set(map(type, values))):
        return [plain_value(v) for v in values]
    return values


#: From how many arms :func:`execute_run` collects the finished model at once.
COLLECT_FROM_AGENTS = 10_000


def execute_run(spec: RunSpec, *, record_ticks: bool | None = None) -> RunRecords:
    """Build and run one run; return its records."""
    # the exposures table is the record here: no DataCollector reporters (their cost); the
    # cyclic collector is paused meanwhile (what it would walk at each allocation burst)
    with paused_collection():
        model = build_model(spec, record_ticks=record_ticks, collect=False)
        result = model.run(keep_engine=False, keep_graph=False)
        del model
        # the model and its agents refer to each other: collect a large population now, not
        # at some later collection, so that its arrays and graph are gone while its rows are
        # converted and written; a small run is not worth a full collection (tens of ms in
        # a driver holding many objects, paid by every run of a sweep)
        if (result.summary.get("n_agents") or 0) >= COLLECT_FROM_AGENTS:
            gc.collect()
    return run_records(result)


def run_records(result) -> RunRecords:
    """The records of a finished run (a model's ``run()`` result), as :func:`execute_run`'s."""
    from ..model.model import EXPOSURE_COLUMNS
    from ..model.rows import ColumnRows

    table = result.exposures.columns  # column by column, no dict per row
    exposures = ColumnRows({c: _plain_column(table[c]) for c in EXPOSURE_COLUMNS})
    run = {k: plain_value(result.summary.get(k)) for k in RUN_FIELDS}
    ticks = None
    if result.ticks is not None:  # column by column too
        ticks = ColumnRows({c: _plain_column(v) for c, v in result.ticks.items()})
    tables = {  # a table the model keeps as columns stays columns (transmission)
        name: ColumnRows({c: _plain_column(v) for c, v in rows.columns.items()})
        if isinstance(rows, ColumnRows)
        else _plain_rows(rows)
        for name, rows in result.tables.items()
    }
    return RunRecords(exposures, run, ticks, tables)
