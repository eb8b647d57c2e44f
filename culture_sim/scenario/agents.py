"""The agents of one run: their entries (from the ``agents:`` list here), then their specs.

:func:`listed_entries` reads an ``agents:`` list as :class:`Entry` records (one per agent,
each setting with the field path that set it, for errors; a ``population:`` block gives them
through :func:`~culture_sim.scenario.population.population_entries`); :func:`agent_specs`
turns them into
the model's :class:`~culture_sim.model.specs.AgentSpec` s: a demonstrator's behaviour parsed
and checked against its arm, an imitator's ALICE and transmission settings merged over the
scenario's (made once per block, so that a population's imitators share theirs), its
embodiment schedule and initial behaviour checked.

Examples:
    >>> entries = listed_entries({"learner": "alice", "agents": [
    ...     {"id": "m", "lengths": [20, 20], "behaviour": "[10,0]^2", "alice": None,
    ...      "transmission": None, "embodiment_schedule": None, "learner": None, "initial": None}]})
    >>> entries[0].behaviour_path, entries[0].learner
    ('agents[0].behaviour', Setting(value='alice', path='learner'))
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np

from ..alice.generators import GENERATORS
from ..alice.settings import AliceSettings
from ..model.specs import AgentSpec, EmbodimentSchedule
from ..model.transmission import (
    TransmissionSettings,
    TurnoverSettings,
    copied_behaviour,
)
from ..rabit.behaviour import BehaviourError, resolve_behaviour
from .errors import ScenarioError
from .schema import Scenario

__all__ = [
    "Setting",
    "Entry",
    "Agents",
    "listed_entries",
    "agent_specs",
    "behaviour_actions",
    "check_generator",
    "turnover_settings",
    "MAX_ACTIONS",
]

#: Longest behaviour (actions per exposure) a scenario may give.
MAX_ACTIONS = 100_000


class Setting(NamedTuple):
    """A setting of one agent and the field path that set it (named in errors)."""

    value: Any
    path: str


class Entry(NamedTuple):
    """One agent as the scenario gives it.

    Attributes:
        path: The agent's field path (``agents[2]``, ``population (node 7)``,
            ``population.demonstrators[0]``).
        id: The agent id.
        lengths: Its segment lengths.
        behaviour: A demonstrator's behaviour (``None`` for a learner), set at
            ``behaviour_path``.
        behaviour_path: Where the behaviour was set.
        alice: ALICE settings over the scenario's (plain data or ``None``).
        schedule: The embodiment schedule (plain data or ``None``).
        transmission: Transmission settings over the scenario's.
        learner: ``alice`` or ``ideal``.
        initial: The behaviour a learner performs before its first exposure, or ``None``.
    """

    path: str
    id: str
    lengths: list
    behaviour: str | None
    behaviour_path: str
    alice: Setting
    schedule: Setting
    transmission: Setting
    learner: Setting
    initial: Setting


@dataclass
class Agents:
    """The specs of a run's agents, with what their checks name.

    Attributes:
        specs: One ``AgentSpec`` per agent, in the scenario's order.
        paths: The field path of each agent.
        transmission_paths: Where each agent's transmission settings were set.
        correspondence_paths: Imitator position -> where its correspondence was set.
        demonstration: ``(actions, path)`` of the first demonstrator's behaviour (every
            demonstrator's has that length), ``None`` without demonstrators.
    """

    specs: list = field(default_factory=list)
    paths: list[str] = field(default_factory=list)
    transmission_paths: list[str] = field(default_factory=list)
    correspondence_paths: dict[int, str] = field(default_factory=dict)
    demonstration: tuple[int, str] | None = None

    def ticks(self, sc: Scenario) -> tuple[int, str]:
        """Ticks of one exposure and the field that sets them.

        The demonstration's length, else ``ticks_per_exposure``.
        """
        return self.demonstration or (sc.ticks_per_exposure, "ticks_per_exposure")

    def kept(self, keep: list[int]) -> Agents:
        """The agents at the positions ``keep`` (in order)."""
        return Agents(
            [self.specs[k] for k in keep],
            [self.paths[k] for k in keep],
            [self.transmission_paths[k] for k in keep],
            {
                j: self.correspondence_paths[k]
                for j, k in enumerate(keep)
                if k in self.correspondence_paths
            },
            self.demonstration,
        )


# --- entries -------------------------------------------------------------------------------------
def listed_entries(data: dict) -> list[Entry]:
    """The entries of an ``agents:`` list (ids unique, nothing a demonstrator cannot have)."""
    seen: dict[str, int] = {}
    entries = []
    for i, a in enumerate(data["agents"]):
        p = f"agents[{i}]"
        if a["id"] in seen:
            raise ScenarioError(
                f"{p}.id",
                f"a unique agent id (agents[{seen[a['id']]}] has it already)",
                repr(a["id"]),
            )
        seen[a["id"]] = i
        if a["behaviour"] is not None:
            _check_demonstrator(a, p)
        learner = a["learner"] or data["learner"]
        entries.append(
            Entry(
                path=p,
                id=a["id"],
                lengths=a["lengths"],
                behaviour=a["behaviour"],
                behaviour_path=f"{p}.behaviour",
                alice=Setting(a["alice"], f"{p}.alice"),
                schedule=Setting(a["embodiment_schedule"], f"{p}.embodiment_schedule"),
                transmission=Setting(a["transmission"], f"{p}.transmission"),
                learner=Setting(learner, f"{p}.learner" if a["learner"] else "learner"),
                initial=Setting(a["initial"], f"{p}.initial"),
            )
        )
    return entries


def _check_demonstrator(a: dict, p: str) -> None:
    """A demonstrator (``agents[i]`` with a behaviour) has no settings of a learner."""
    if a["alice"] is not None:
        raise ScenarioError(
            f"{p}.alice",
            "no alice settings on a demonstrator (it performs its behaviour and does not learn)",
        )
    if a["transmission"] is not None:
        raise ScenarioError(
            f"{p}.transmission",
            "no transmission settings on a demonstrator (it performs its "
            "behaviour and attends to nobody)",
        )
    if a["embodiment_schedule"] is not None:
        raise ScenarioError(
            f"{p}.embodiment_schedule",
            "no embodiment schedule on a demonstrator (schedules change learners)",
        )
    for key in ("learner", "initial"):
        if a[key] is not None:
            raise ScenarioError(
                f"{p}.{key}", f"no {key} on a demonstrator (it performs its behaviour)"
            )


# --- specs ---------------------------------------------------------------------------------------
def check_generator(name: str, path: str) -> None:
    """``name`` must be a registered generating mechanism."""
    if name not in GENERATORS:
        raise ScenarioError(path, f"one of {', '.join(sorted(GENERATORS))}", repr(name))


def agent_specs(sc: Scenario, data: dict, entries: list[Entry]) -> Agents:
    """The :class:`Agents` of ``entries`` (``data``: the content of ``sc``), checked.

    Raises:
        ScenarioError: A behaviour that does not fit its arm or is not as long as the other
            demonstrators', invalid ALICE or transmission settings, a schedule that does not
            fit its arm, an initial behaviour of an ALICE learner, ...
    """
    agents = Agents()
    made = _Made(data)
    initials = []  # (spec index, text, path)
    for entry in entries:
        lengths = made.lengths(entry.lengths)
        tr = entry.transmission
        agents.transmission_paths.append(tr.path if tr.value is not None else "transmission")
        if entry.behaviour is not None:
            agents.specs.append(_demonstrator_spec(entry, lengths, data["step"], agents))
        else:
            own = (entry.alice.value or {}).get("correspondence") is not None
            agents.correspondence_paths[len(agents.specs)] = (
                f"{entry.alice.path}.correspondence" if own else "alice.correspondence"
            )
            spec = _imitator_spec(entry, lengths, sc, made)
            if entry.initial.value is not None:
                _check_initial(entry, spec)
                initials.append((len(agents.specs), entry.initial.value, entry.initial.path))
            agents.specs.append(spec)
        agents.paths.append(entry.path)
    _set_initials(agents.specs, initials, agents.ticks(sc)[0], data["step"])
    return agents


class _Made:
    """The settings of each override block and the lengths of each embodiment, made once.

    A population's imitators share theirs.
    """

    def __init__(self, data: dict):
        self.data = data
        self._alice: dict = {}
        self._transmission: dict = {}
        self._lengths: dict = {}

    def lengths(self, lengths) -> tuple[float, ...]:
        own = tuple(float(x) for x in lengths)
        return self._lengths.setdefault(own, own)

    def alice(self, setting: Setting) -> AliceSettings:
        key = (id(setting.value), setting.path)
        if key not in self._alice:
            merged = _merge_settings(self.data["alice"], setting.value)
            check_generator(merged["generator"], f"{setting.path}.generator")
            try:
                self._alice[key] = AliceSettings.of(merged)
            except ValueError as e:
                raise ScenarioError(setting.path, f"valid ALICE settings ({e})") from None
        return self._alice[key]

    def transmission(self, setting: Setting) -> TransmissionSettings:
        key = (id(setting.value), setting.path)
        if key not in self._transmission:
            merged = _merge_settings(self.data["transmission"], setting.value)
            try:
                self._transmission[key] = TransmissionSettings(**merged)
            except ValueError as e:
                raise ScenarioError(setting.path, f"valid transmission settings ({e})") from None
        return self._transmission[key]


def _demonstrator_spec(entry: Entry, lengths: tuple, step: int, agents: Agents) -> AgentSpec:
    """A demonstrator's spec; its behaviour as long as the first demonstrator's."""
    actions = behaviour_actions(entry.behaviour, entry.lengths, step, entry.behaviour_path)
    if agents.demonstration is None:
        agents.demonstration = (len(actions), entry.behaviour_path)
    elif len(actions) != agents.demonstration[0]:
        raise ScenarioError(
            entry.behaviour_path,
            f"{agents.demonstration[0]} actions like {agents.demonstration[1]} (every "
            "demonstrator performs one exposure in the same time)",
            f"{len(actions)} actions",
        )
    return AgentSpec(entry.id, lengths, actions)


def _imitator_spec(entry: Entry, lengths: tuple, sc: Scenario, made: _Made) -> AgentSpec:
    """An imitator's spec: its settings over the scenario's, its schedule checked."""
    settings = made.alice(entry.alice)
    sched, spath = entry.schedule
    schedule = _to_schedule(sched, len(entry.lengths), spath)
    if isinstance(sched, dict):
        _check_rule_direction(sched, entry.lengths, spath)
    if schedule is not None:
        for e in range(sc.exposures):
            now = schedule.lengths_at(e, entry.lengths)
            if min(now) <= 0:
                raise ScenarioError(
                    spath, "segment lengths that stay > 0", f"{list(now)} at exposure {e}"
                )
    return AgentSpec(
        entry.id,
        lengths,
        alice=settings,
        schedule=schedule,
        transmission=made.transmission(entry.transmission),
        learner=entry.learner.value,
    )


def _check_initial(entry: Entry, spec: AgentSpec) -> None:
    """An ALICE learner's initial behaviour needs granularity ``model == imitator``.

    Its library starts knowing the behaviour: each segment answered by its own actions.
    """
    g = spec.alice.granularity
    if entry.learner.value == "alice" and g.model != g.imitator:
        raise ScenarioError(
            entry.initial.path,
            "alice.granularity model == imitator for an ALICE learner's initial behaviour "
            "(its library answers each segment with the segment's own actions; set "
            f"{g.model} and {g.imitator} at {entry.alice.path}, learner at {entry.learner.path})",
        )


# --- settings, schedules, behaviours --------------------------------------------------------
def _merge_settings(base: dict, *overrides: dict | None) -> dict:
    out = copy.deepcopy(base)
    for o in overrides:
        for k, v in (o or {}).items():
            if v is not None:
                out[k] = copy.deepcopy(v)
    return out


def _to_schedule(block, n_joints: int, path: str):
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


def behaviour_actions(text: str, lengths: list[float], step: int, path: str) -> np.ndarray:
    """The actions of behaviour ``text`` (set at ``path``), checked against the arm.

    Args:
        text: The paper's notation or a behaviour's name.
        lengths: The arm's segment lengths (``None``: any joint count).
        step: The joint angle step: every joint change is ``-step``, 0 or ``step``.
        path: The field path named in errors.

    Raises:
        ScenarioError: A behaviour that does not parse, is too long or too deeply nested,
            or does not fit the arm or the step.
    """
    actions = _resolved(text, path)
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


def _resolved(text: str, path: str) -> np.ndarray:
    """The actions of behaviour ``text``; what stops it from resolving as a ScenarioError."""
    try:
        return resolve_behaviour(text, max_actions=MAX_ACTIONS)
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


def _set_initials(specs: list, initials: list, ticks: int, step: int) -> None:
    """Give the learners of ``initials`` their initial behaviour (one exposure long).

    A behaviour written for another joint count is mapped onto the arm through its
    correspondence, as the arm would copy it.
    """
    parsed: dict = {}
    for k, text, path in initials:
        s = specs[k]
        if text not in parsed:
            parsed[text] = behaviour_actions(text, None, step, path)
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


def turnover_settings(data: dict, specs, sc: Scenario) -> TurnoverSettings | None:
    """The run's ``TurnoverSettings`` (or ``None``), checked against the population."""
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
