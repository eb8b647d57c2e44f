"""The compiled engine's arrays, made from what the model hands its engine.

Plain numpy, run once per model (and per new embodiment): :class:`.fast.FastEngine` builds its
kernels' NamedTuples (:mod:`.kernels.layout`) with these functions.

- :func:`empty_geometry`, :func:`joint_correspondences`, :func:`action_distances`: the angle
  table, the joint correspondences, the action distance table;
- :func:`settings_arrays`, :func:`correspondence_arrays`: the imitators' ALICE settings;
- :func:`resting_motion`: the arms' state;
- :func:`key_columns`: which key components the library pools store;
- :func:`segment_state`: the granularity state.
"""

from __future__ import annotations

import numpy as np

from ..alice.library import EFFECT_TOLERANCE
from ..rabit.correspondence import correspondence_matrix, corresponding_joints
from .contract import BUILTIN_GENERATORS, EngineArrays
from .kernels.layout import K_FIXED, POSE_IN_TABLE, S_FIXED, Geometry, Motion, Segments, Settings

__all__ = [
    "empty_geometry",
    "joint_correspondences",
    "action_distances",
    "settings_arrays",
    "correspondence_arrays",
    "resting_motion",
    "key_columns",
    "segment_state",
]


def empty_geometry(cos: list, sin: list, step: int, nmax: int) -> Geometry:
    """The angle table and joint correspondences, without an action distance table yet."""
    return Geometry(
        np.array(cos),
        np.array(sin),
        step,
        *joint_correspondences(nmax),
        EFFECT_TOLERANCE,
        np.zeros(0, np.int64),
        np.zeros((0, 0)),
        np.zeros((0, 2 * nmax)),
    )


def resting_motion(n: int, nmax: int, hmax: int) -> Motion:
    """Every arm outstretched, in units of the step, with room for ``hmax`` remembered ticks."""
    return Motion(
        np.zeros((n, nmax), np.int64),
        np.zeros((n, nmax), np.int64),
        np.zeros((n, nmax), np.int64),
        np.zeros((n, 2)),
        np.zeros(n, np.int64),
        np.full(n, -1, np.int64),
        np.zeros((n, hmax, nmax), np.int64),
        np.zeros((n, hmax, 2)),
        np.zeros((n, hmax, nmax), np.int64),
        np.zeros((n, hmax, 2)),
    )


def settings_arrays(a: EngineArrays) -> Settings:
    """The imitators' ALICE settings as arrays (zeros for demonstrators).

    The embodiment's columns (``own_span``, ``spans``, ``emb``) are filled by
    ``FastEngine._refresh_embodiment``.
    """
    n = a.n_agents
    wts, tau = np.zeros((n, 3)), np.zeros(n)
    proprio, nprop, gen = np.zeros(n, np.bool_), np.zeros(n, np.int64), np.zeros(n, np.int64)
    hlen = np.array([0 if s is None else s.history for s in a.settings], np.int64)
    for i, s in enumerate(a.settings):
        if s is None:
            continue
        wts[i] = (s.metric.action, s.metric.state, s.metric.effect)
        tau[i] = s.looseness
        proprio[i] = s.proprioception
        nprop[i] = s.proposals
        if s.generator not in BUILTIN_GENERATORS:
            raise ValueError(f"the fast engine cannot run generator {s.generator!r}")
        gen[i] = BUILTIN_GENERATORS.index(s.generator)
    return Settings(
        wts,
        tau,
        proprio,
        nprop,
        gen,
        np.ones(n),
        np.ones((n, 3)),
        np.zeros(n, np.int64),
        hlen,
        *correspondence_arrays(a),
    )


def key_columns(
    st: Settings, imitating: np.ndarray, nmax: int, tabulated: bool
) -> tuple[np.ndarray, np.ndarray, int, int]:
    """``(ioff, foff, int columns, float columns)``: which key components are stored.

    A component has columns (offsets in :class:`Library`; -1: not stored) when some imitator
    uses it; the action pose's are the table's (``POSE_IN_TABLE``) when the action distance
    table holds every embodiment's unit actions (``tabulated``).
    """
    wts, tau, proprio = st.wts, st.tau, st.proprio
    exact = imitating & (tau == 0)
    widths_i = [
        (exact & (wts[:, 0] > 0)).any(),
        (exact & (wts[:, 1] > 0)).any(),
        (imitating & proprio).any(),
    ]
    ioff = np.full(3, -1, np.int64)
    col = K_FIXED
    for c, used in enumerate(widths_i):
        if used:
            ioff[c] = col
            col += nmax
    n_icols = col
    weighs_action = (wts[:, 0] > 0).any()
    widths_f = [
        (2, (wts[:, 2] > 0).any()),
        (2 * nmax, weighs_action and not tabulated),
        (2 * nmax, (wts[:, 1] > 0).any()),
        (2 * nmax, (imitating & proprio & (tau > 0)).any()),
    ]
    foff = np.full(4, -1, np.int64)
    col = 0
    for c, (w, used) in enumerate(widths_f):
        if used:
            foff[c] = col
            col += w
    if weighs_action and tabulated:  # the table's poses stand for the keys' (upose)
        foff[1] = POSE_IN_TABLE
    return ioff, foff, n_icols, col


def joint_correspondences(nmax: int) -> tuple[np.ndarray, np.ndarray]:
    """Joint correspondences ``corr_a[na, nb, q]``, ``corr_b[na, nb, q]`` up to ``nmax``."""
    corr_a = np.zeros((nmax + 1, nmax + 1, nmax), np.int64)
    corr_b = np.zeros((nmax + 1, nmax + 1, nmax), np.int64)
    for na in range(1, nmax + 1):
        for nbj in range(1, nmax + 1):
            ia, ib = corresponding_joints(na, nbj)
            corr_a[na, nbj, : len(ia)] = ia
            corr_b[na, nbj, : len(ib)] = ib
    return corr_a, corr_b


def action_distances(
    embodiments: list[tuple[float, ...]], geo: Geometry, max_rows: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(eoff, dtab, upose)`` of :class:`Geometry` for ``embodiments`` (lengths, in id order).

    The table is made with numpy's elementwise operations, which are the kernel's
    (``pose_into`` then ``distance_between_poses``) in the same order, so each entry is the number
    the kernel would compute. Empty (no rows) beyond ``max_rows`` rows.
    """
    nj = np.array([len(x) for x in embodiments], np.int64)
    eoff = np.concatenate([[0], np.cumsum(3**nj)[:-1]]).astype(np.int64)
    rows = int((3**nj).sum())
    nmax = geo.corr_a.shape[2]
    if rows > max_rows:
        return eoff, np.zeros((0, 0)), np.zeros((0, 2 * nmax))
    n_angles = geo.cos.shape[0]
    upose = np.zeros((rows, 2 * nmax))
    poses = []  # (3**n, n, 2) joint ends of every unit action of each embodiment
    for e, lengths in enumerate(embodiments):
        codes = np.arange(3 ** len(lengths))
        k = np.zeros(len(codes), np.int64)
        x, y = np.zeros(len(codes)), np.zeros(len(codes))
        pose = np.empty((len(codes), len(lengths), 2))
        for q, length in enumerate(lengths):
            k = (k + (codes // 3**q) % 3 - 1) % n_angles
            x = x + length * geo.cos[k]
            y = y + length * geo.sin[k]
            pose[:, q, 0], pose[:, q, 1] = x, y
        poses.append(pose)
        upose[eoff[e] : eoff[e] + len(codes), : 2 * len(lengths)] = pose.reshape(len(codes), -1)
    dtab = np.empty((rows, rows))
    for e, (pa, na) in enumerate(zip(poses, nj, strict=True)):
        for f, (pb, nf) in enumerate(zip(poses, nj, strict=True)):
            total = np.zeros((len(pa), len(pb)))
            for q in range(min(na, nf)):
                ia = q if na == nf else geo.corr_a[na, nf, q]
                ib = q if na == nf else geo.corr_b[na, nf, q]
                dx = pa[:, None, ia, 0] - pb[None, :, ib, 0]
                dy = pa[:, None, ia, 1] - pb[None, :, ib, 1]
                total = total + np.sqrt(dx * dx + dy * dy)
            dtab[eoff[e] : eoff[e] + len(pa), eoff[f] : eoff[f] + len(pb)] = total / min(na, nf)
    return eoff, dtab, upose


def segment_state(a: EngineArrays) -> Segments | None:
    """The granularity state (:class:`Segments`), ``None`` when no imitator reads segments."""
    n, nmax = a.n_agents, a.n_max
    gran = [None if s is None or s.granularity.is_default else s.granularity for s in a.settings]
    if all(g is None for g in gran):
        return None
    gk, gk2, gend = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, np.bool_)
    T = int(a.ticks_per_exposure)
    for i, g in enumerate(gran):
        if g is None:
            continue
        gk[i], gk2[i], gend[i] = g.model, g.imitator, g.match == "end"
        length = -(-min(g.model, T) * g.imitator // g.model)  # the first segment's answer
        nj = int(a.n_joints[i])
        if a.settings[i].generator == "exhaustive" and length > 1 and 3 ** (nj * length) > 3**12:
            raise ValueError(
                f"exhaustive sequences of {length} actions of {nj} joints: "
                f"{3 ** (nj * length)} candidates per segment is too many"
            )
    K, R2 = int(gk.max()), int(gk2.max())
    M = max(K, R2)
    return Segments(
        gk,
        gk2,
        gend,
        np.array([T], np.int64),
        np.zeros((n, K, nmax), np.int64),
        np.zeros((n, K, nmax), np.int64),
        np.zeros((n, K, 2)),
        np.zeros(1, np.int64),
        np.zeros((n, R2, nmax), np.int64),
        np.zeros((n, 4), np.int64),
        np.full((n, 4), np.nan),
        np.full(n, -1, np.int64),
        np.full(n, -1, np.int64),
        np.zeros(n, np.int64),
        np.zeros(n, np.int64),
        np.zeros(2, np.int64),
        np.zeros((0, S_FIXED + (2 * K + 1) * nmax), np.int64),
        np.zeros((0, 2 * K + 4 * K * nmax + 2 * nmax)),
        np.zeros((0, 1 + R2 * nmax), np.int64),
        np.zeros((11, M, nmax), np.int64),
        np.zeros((10, K, 2 * nmax)),
    )


def correspondence_arrays(a: EngineArrays):
    """``(cslot, creflect, cw, crow, cnrows)``: the imitators' correspondences as arrays.

    One slot per imitator whose ``alice.correspondence`` is not App. A's rule; for each joint
    count of a model it might watch, the row-normalised matrix, the compared rows and their
    count (shapes no model of the imitator has are left empty).
    """
    n, nmax = a.n_agents, a.n_max
    mapped = [
        i for i, s in enumerate(a.settings) if s is not None and not s.correspondence.is_clamp
    ]
    slots = max(1, len(mapped))
    cslot, creflect = np.full(n, -1, np.int64), np.zeros(n, np.bool_)
    cw = np.zeros((slots, nmax + 1, nmax, nmax))
    crow = np.zeros((slots, nmax + 1, nmax), np.int64)
    cnrows = np.ones((slots, nmax + 1), np.int64)
    for slot, i in enumerate(mapped):
        corr, n_i = a.settings[i].correspondence, int(a.n_joints[i])
        cslot[i], creflect[i] = slot, corr.reflect
        for n_m in range(1, nmax + 1):
            try:
                w = correspondence_matrix(corr, n_i, n_m)
            except ValueError:
                continue
            rows = np.flatnonzero(w.sum(axis=1) > 0)
            cw[slot, n_m, :n_i, :n_m] = w
            crow[slot, n_m, : len(rows)] = rows
            cnrows[slot, n_m] = max(1, len(rows))
    return cslot, creflect, cw, crow, cnrows
