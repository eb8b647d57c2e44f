"""The behaviour each agent performed in its last recorded exposure, held for the run.

:class:`LastBehaviours` is the ``behaviours`` mapping of a
:class:`~culture_sim.model.results.RunResult` and what ideal learners copy;
:class:`Behaviours` reads some agents' of them as a sequence, each made when read.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["Behaviours", "LastBehaviours"]


class LastBehaviours(Mapping):
    """``{agent id: (lengths, actions)}`` of each agent's last recorded exposure, read-only.

    Held for the whole run, for every agent: one array of the window buffers' dtype (int8
    when every action fits) for all agents, rather than an array, a tuple and a dict entry
    per agent. ``actions`` is handed out as an int16 ``(ticks, joints)`` copy. Agents come
    in the order their first exposure was recorded.

    Args:
        ids: The model's agent ids (index order).
        index: ``{agent id: index}``.
    """

    def __init__(self, ids: Sequence[str], index: dict[str, int]):
        self._ids, self._index = ids, index
        self._beh: np.ndarray | None = None  # (agents, ticks, joints), made at the first record
        self._lengths: list = [None] * len(ids)
        self._held = np.zeros(len(ids), dtype=bool)
        self._order = np.empty(len(ids), dtype=np.int64)
        self._count = 0

    def record(self, idx: np.ndarray, beh: np.ndarray, lengths: list, last: np.ndarray) -> None:
        """Record windows ``last`` of a batch (one per agent) of agents ``idx``.

        Args:
            idx: ``(rows,)`` the agent of each window, in the order they closed.
            beh: ``(rows, ticks, joints)`` their actions.
            lengths: Per window, the agent's lengths (a tuple).
            last: The rows to keep: each agent's last window of the batch.
        """
        _, first = np.unique(idx, return_index=True)
        seen = idx[np.sort(first)]
        new = seen[~self._held[seen]]
        self._order[self._count : self._count + len(new)] = new
        self._count += len(new)
        self._held[new] = True
        store = self._beh
        if store is None:
            store = np.zeros((len(self._ids), *beh.shape[1:]), dtype=beh.dtype)
        elif store.shape[1:] != beh.shape[1:] or np.result_type(store, beh) != store.dtype:
            wide = np.zeros(
                (len(self._ids), *np.maximum(store.shape[1:], beh.shape[1:])),
                dtype=np.result_type(store, beh),
            )
            wide[:, : store.shape[1], : store.shape[2]] = store
            store = wide
        self._beh = store
        agents = idx[last]
        store[agents, : beh.shape[1], : beh.shape[2]] = beh[last]
        for i, k in zip(agents.tolist(), last.tolist(), strict=True):
            self._lengths[i] = lengths[k]

    def copy(self) -> LastBehaviours:
        """A copy that later records do not change."""
        out = LastBehaviours(self._ids, self._index)
        out._beh = None if self._beh is None else self._beh.copy()
        out._lengths, out._held = list(self._lengths), self._held.copy()
        out._order, out._count = self._order.copy(), self._count
        return out

    def __getitem__(self, agent: str) -> tuple[tuple, np.ndarray]:
        i = self._index[agent]
        if not self._held[i]:
            raise KeyError(agent)
        lengths = self._lengths[i]
        return lengths, self._beh[i, :, : len(lengths)].astype(np.int16)

    def __contains__(self, agent) -> bool:
        i = self._index.get(agent)
        return i is not None and bool(self._held[i])

    def __iter__(self):
        return (self._ids[i] for i in self._order[: self._count].tolist())

    def __len__(self) -> int:
        return self._count


class Behaviours(Sequence):
    """The ``(lengths, actions)`` of agents ``ids`` in a :class:`LastBehaviours`, made when read.

    What :func:`culture_sim.measures.diversity.emergence` reads: a list would hold an int16 copy of
    every agent's behaviour at once, beside the store.
    """

    __slots__ = ("_last", "_ids")

    def __init__(self, last: LastBehaviours, ids: list[str]):
        self._last, self._ids = last, ids

    def __len__(self) -> int:
        return len(self._ids)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self._last[a] for a in self._ids[k]]
        return self._last[self._ids[k]]
