"""Tick codes of behaviours: one integer per tick, equal iff the actions are equal.

The codes of a batch of windows (and each window's number of distinct actions) in one
compiled pass (:func:`window_codes`), the codes of behaviours of one joint count
(:func:`tick_codes_of`), and the share of equal ticks at the best cyclic shift
(:func:`cyclic_identity`): what the tradition labels (:mod:`~culture_sim.measures.traditions`)
compare behaviours of one joint count by.
"""

from __future__ import annotations

import numba
import numpy as np

from .acquisitions import phase_identity

__all__ = ["HASH_BASE", "tick_codes_of", "cyclic_identity", "read_as_is", "window_codes"]

_M1 = 2_147_483_629  # a prime below 2^31: codes of arms beyond 39 joints are reduced by it
#: The action types the compiled passes read as they are (a model's windows are int8, or
#: int16 for a step over 127): numba makes them for each type, widening each action it reads.
_READ_AS_IS = (np.dtype(np.int8), np.dtype(np.int16), np.dtype(np.int64))


#: Odd 64-bit multiplier of the hashes of tick codes (a window's distinct codes, the
#: rotation hashes of the emergent classes' keys).
HASH_BASE = np.uint64(0x9E3779B97F4A7C15)


def tick_codes_of(beh: np.ndarray, n_joints: int, step: int) -> np.ndarray:
    """One integer per tick of ``beh`` ``(A, T, >= n_joints)``: equal iff the actions are equal.

    Base-3 digits of the joint changes; beyond 39 joints (3^40 > 2^63) the codes are reduced
    modulo a prime, so equal codes then mean equal actions up to a negligible collision chance.
    """
    digits = beh[:, :, :n_joints] // step + 1
    if n_joints <= 39:
        w = 3 ** np.arange(n_joints, dtype=np.int64)
        return digits @ w
    w = np.array([pow(3, q, _M1) for q in range(n_joints)], dtype=np.int64)
    out = np.zeros(digits.shape[:2], dtype=np.int64)
    for q in range(n_joints):  # mod after every term: no overflow
        out = (out + digits[:, :, q] * w[q]) % _M1
    return out


def cyclic_identity(codes: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Share of equal ticks between each row of ``codes`` and ``ref``, at the best cyclic shift.

    Args:
        codes: ``(A, T)`` tick codes.
        ref: ``(T,)`` tick codes of the reference behaviour.

    Returns:
        ``(A,)`` shares in ``[0, 1]`` (:func:`~culture_sim.measures.acquisitions.phase_identity`
        against the one reference).

    Examples:
        >>> a = np.array([1, 2, 3, 4])
        >>> cyclic_identity(np.array([np.roll(a, 1), [1, 2, 0, 0]]), a).tolist()
        [1.0, 0.5]
    """
    codes = np.asarray(codes, dtype=np.int64)
    if not codes.shape[1]:
        return np.zeros(len(codes))
    return phase_identity(codes, [np.asarray(ref, dtype=np.int64)], np.zeros(len(codes), np.int64))


def read_as_is(beh: np.ndarray) -> np.ndarray:
    """``beh`` for a compiled pass: as it is when of :data:`_READ_AS_IS`, else as int64."""
    return np.ascontiguousarray(beh, dtype=None if beh.dtype in _READ_AS_IS else np.int64)


@numba.njit(cache=True)
def _window_codes_nb(beh, nj, step):  # pragma: no cover - compiled
    # each row's tick codes, and its distinct codes counted in a small hash table (open
    # addressing, the slots a row used cleared after it; an empty row counts 1)
    A, T, nmax = beh.shape
    codes = np.empty((A, T), dtype=np.int64)
    distinct = np.empty(A, dtype=np.int64)
    size = 1
    while size < 2 * T:
        size *= 2
    keys = np.empty(size, dtype=np.int64)
    used = np.zeros(size, dtype=np.bool_)
    slots = np.empty(T, dtype=np.int64)
    for a in range(A):
        k = 0
        for t in range(T):
            c = 0
            w = 1
            for q in range(nj[a]):  # int64 wraps beyond 39 joints, as numpy's powers do
                c += (beh[a, t, q] // step + 1) * w
                w *= 3
            codes[a, t] = c
            i = np.int64((np.uint64(c) * HASH_BASE) >> np.uint64(40)) & (size - 1)
            while used[i] and keys[i] != c:
                i = (i + 1) & (size - 1)
            if not used[i]:
                used[i], keys[i], slots[k] = True, c, i
                k += 1
        for j in range(k):
            used[slots[j]] = False
        distinct[a] = max(k, 1)
    return codes, distinct


def window_codes(beh: np.ndarray, nj: np.ndarray, step: int) -> tuple[np.ndarray, np.ndarray]:
    """Each window's tick codes and its number of distinct actions, in one compiled pass.

    Args:
        beh: ``(A, T, nmax)`` integer actions in degrees (columns beyond a row's joints
            ignored); int8, int16 and int64 are read without a copy.
        nj: ``(A,)`` each row's joint count.
        step: The joint angle step in degrees.

    Returns:
        ``(codes, distinct)``: ``(A, T)`` base-3 codes of each tick's joint changes over the
        row's own joints (digits ``action // step + 1``), and ``(A,)`` the distinct codes of
        each row.
    """
    nj = np.ascontiguousarray(nj, dtype=np.int64)
    return _window_codes_nb(read_as_is(beh), nj, int(step))
