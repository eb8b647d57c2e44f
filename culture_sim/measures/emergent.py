"""Emergent tradition classes: their 64-bit keys, and the label of every tradition code.

A behaviour that acquired no seeded tradition is keyed by the smallest polynomial hash of
its rotations (of its cycle, when one shows twice), so behaviours agreeing up to a cyclic
shift, or repeating one cycle at another phase, share a class; :class:`TraditionNames` holds
the label of each code (the seeded traditions' ids, then ``e<k>``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from .periods import period_linear
from .tick_codes import HASH_BASE

__all__ = ["class_keys_of", "TraditionNames"]


@numba.njit(cache=True)
def _class_keys_nb(codes, base):  # pragma: no cover - compiled
    # per row: the minimal period p (<= T // 2, else T) and the smallest polynomial hash
    # (modulo 2^64, by unsigned wrap-around) over the rotations of its first p codes
    A, T = codes.shape
    periods = np.empty(A, dtype=np.int64)
    hashes = np.empty(A, dtype=np.uint64)
    for a in range(A):
        p = period_linear(codes[a])  # O(T), also for rows without a period
        if 2 * p > T:
            p = T
        periods[a] = p
        bp = np.uint64(1)
        for _ in range(p):
            bp = bp * base
        h = np.uint64(0)
        for t in range(p):
            h = h * base + np.uint64(codes[a, t] + 1)
        best = h
        for k in range(1, p):
            # rotate by one: the code leaving the front comes back at the end
            c = np.uint64(codes[a, k - 1] + 1)
            h = h * base + c - c * bp
            if h < best:
                best = h
        hashes[a] = best
    return periods, hashes


def class_keys_of(rest: np.ndarray, nj: np.ndarray, rows_of: dict, codes_of: dict) -> np.ndarray:
    """The class keys (:func:`_class_keys`) of agents ``rest`` of a batch.

    From the tick codes ``codes_of[n]`` of the agents ``rows_of[n]`` of each joint count ``n``.
    """
    keys = np.empty(rest.size, dtype=np.uint64)
    position = np.empty(len(nj), dtype=np.int64)
    for rows in rows_of.values():
        position[rows] = np.arange(rows.size)
    for n in np.unique(nj[rest]).tolist():
        mine = np.nonzero(nj[rest] == n)[0]
        keys[mine] = _class_keys(codes_of[n][position[rest[mine]]], n)
    return keys


def _class_keys(codes: np.ndarray, n_joints: int) -> np.ndarray:
    """A 64-bit key per row, equal for behaviours equal up to a cyclic shift or sharing a cycle.

    A behaviour whose minimal period ``p`` shows at least twice (``2 p <= T``) is keyed by its
    cycle (the first ``p`` ticks, up to rotation), so two windows cut at different phases of one
    cycle agree (as :func:`~.fidelity.cycle_key`); any other by all its ticks up to
    rotation (:func:`~.fidelity.cyclic_key`). The key mixes the rotation hash with
    ``p`` and the joint count.
    """
    A, T = codes.shape
    if T == 0:
        return np.full(A, np.uint64(n_joints), dtype=np.uint64)
    periods, hashes = _class_keys_nb(np.ascontiguousarray(codes, dtype=np.int64), HASH_BASE)
    with np.errstate(over="ignore"):
        return (
            hashes * HASH_BASE
            + periods.astype(np.uint64) * np.uint64(1_000_003)
            + np.uint64(n_joints)
        )


class TraditionNames(Sequence):
    """The label of each tradition code: the seeded traditions' ids, then ``e<k>``.

    An emergent label is made when it is read, from its number (one int per class, not a
    text: a large population has about one emergent class per arm).
    """

    def __init__(self, seeded: Sequence[str]):
        self._seeded = list(seeded)
        self._numbers = np.zeros(16, dtype=np.int64)
        self._count = 0

    def append_emergent(self, number: int) -> None:
        """Give the next code the label ``e<number>``."""
        if self._count == len(self._numbers):
            self._numbers = np.concatenate([self._numbers, np.zeros_like(self._numbers)])
        self._numbers[self._count] = number
        self._count += 1

    def __len__(self) -> int:
        return len(self._seeded) + self._count

    def __getitem__(self, code):
        if isinstance(code, slice):
            return [self[k] for k in range(len(self))[code]]
        k = len(self._seeded)
        if code < 0:
            code += len(self)
        if code < k:
            return self._seeded[code]
        if code >= len(self):
            raise IndexError(code)
        return f"e{self._numbers[code - k]}"

    def take(self, codes) -> list:
        """The labels of ``codes`` (ints), ``None`` for a negative code."""
        seeded, k, numbers = self._seeded, len(self._seeded), self._numbers[: self._count].tolist()
        return [None if c < 0 else seeded[c] if c < k else f"e{numbers[c - k]}" for c in codes]

    def __eq__(self, other):
        return list(self) == list(other) if isinstance(other, Sequence) else NotImplemented
