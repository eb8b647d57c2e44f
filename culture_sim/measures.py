"""Measures of replication, variation and emergence (MEASURES.md).

Interim module: the model calls :func:`action_codes`, :class:`ConvergenceDetector`,
:func:`fidelity` and :func:`emergence` with the signatures below.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import procrustes

from .rabit.arm import Arm
from .rabit.correspondence import corresponding_joints

__all__ = ["action_codes", "ConvergenceDetector", "fidelity", "emergence", "trace_distance",
           "shape_disparity", "action_identity", "action_edit_distance"]


def action_codes(actions: np.ndarray, step: int = 10) -> np.ndarray:
    """One integer per action (base-3 digits), over the last axis of ``actions``."""
    digits = np.asarray(actions) // step + 1
    return (digits * 3 ** np.arange(digits.shape[-1])).sum(axis=-1)


class ConvergenceDetector:
    """Streaming detection of the first tick from which every agent is periodic."""

    def __init__(self, n_agents: int, max_period: int = 1, window: int = 72):
        self.n, self.P, self.window = n_agents, max_period, window
        self.history = np.full((max_period, n_agents), -1, dtype=np.int64)  # codes t-1..t-P
        self.since = np.zeros((max_period, n_agents), dtype=np.int64)
        self.converged_tick: int | None = None
        self.seen = 0

    def update(self, t0: int, codes: np.ndarray) -> None:
        """Feed the action codes of ticks ``t0 .. t0 + len(codes) - 1`` (shape ``(B, n)``)."""
        if self.converged_tick is not None or self.n == 0:
            return
        for k, row in enumerate(codes):
            t = t0 + k
            for p in range(self.P):
                ok = (self.history[p] == row) & (self.seen > p)
                self.since[p] = np.where(ok, self.since[p], t - p)
            self.history[1:] = self.history[:-1]
            self.history[0] = row
            self.seen += 1
            since = self.since.min(axis=0)
            if np.all(t - since + 1 >= self.window):
                self.converged_tick = int(since.max())
                return


def trace_distance(ta: np.ndarray, tb: np.ndarray) -> float:
    """Mean distance between corresponding points of two traces."""
    n = min(len(ta), len(tb))
    return float(np.mean(np.linalg.norm(ta[:n] - tb[:n], axis=1)))


def shape_disparity(ta: np.ndarray, tb: np.ndarray) -> float:
    """Procrustes disparity of two traces (0 when the same shape)."""
    n = min(len(ta), len(tb))
    a, b = ta[:n], tb[:n]
    if np.allclose(a, a[0]) or np.allclose(b, b[0]):
        return 0.0 if np.allclose(a, a[0]) and np.allclose(b, b[0]) else 1.0
    return float(procrustes(a, b)[2])


def action_identity(aa: np.ndarray, ab: np.ndarray) -> float | None:
    """Share of ticks with equal actions (equal joint counts only)."""
    if aa.shape[1] != ab.shape[1]:
        return None
    n = min(len(aa), len(ab))
    return float(np.mean(np.all(aa[:n] == ab[:n], axis=1)))


def action_edit_distance(aa: np.ndarray, ab: np.ndarray) -> float:
    """Levenshtein distance of two action sequences over their length."""
    ia, ib = corresponding_joints(aa.shape[1], ab.shape[1])
    sa = [tuple(r) for r in aa[:, ia]]
    sb = [tuple(r) for r in ab[:, ib]]
    prev = list(range(len(sb) + 1))
    for i, x in enumerate(sa, 1):
        cur = [i]
        for j, y in enumerate(sb, 1):
            cur.append(min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (x != y)))
        prev = cur
    return prev[-1] / max(len(sa), len(sb), 1)


def fidelity(behaviour, lengths, model_behaviour, model_lengths, origin_behaviour,
             origin_lengths, step: int = 10) -> dict:
    """The ``*_to_model`` and ``*_to_origin`` columns of one agent x exposure."""
    out = dict.fromkeys(["trace_distance_to_model", "shape_disparity_to_model",
                         "action_identity_to_model", "trace_distance_to_origin",
                         "shape_disparity_to_origin", "action_identity_to_origin",
                         "action_edit_distance_to_origin"])
    trace = Arm(lengths, step).trace(behaviour)
    if model_behaviour is not None:
        mt = Arm(model_lengths, step).trace(model_behaviour)
        out["trace_distance_to_model"] = trace_distance(trace, mt)
        out["shape_disparity_to_model"] = shape_disparity(trace, mt)
        out["action_identity_to_model"] = action_identity(behaviour, model_behaviour)
    if origin_behaviour is not None:
        ot = Arm(origin_lengths, step).trace(origin_behaviour)
        out["trace_distance_to_origin"] = trace_distance(trace, ot)
        out["shape_disparity_to_origin"] = shape_disparity(trace, ot)
        out["action_identity_to_origin"] = action_identity(behaviour, origin_behaviour)
        out["action_edit_distance_to_origin"] = action_edit_distance(behaviour, origin_behaviour)
    return out


def emergence(behaviours: list, threshold: float = 0.05) -> dict:
    """Traditions and diversity over agents' last behaviours ``[(lengths, actions), ...]``."""
    if not behaviours:
        return dict.fromkeys(["traditions", "diversity_shannon", "diversity_simpson",
                              "consensus"])
    reps: list = []
    labels = []
    for lengths, acts in behaviours:
        for k, (rl, ra) in enumerate(reps):
            if ra.shape == acts.shape and any(
                    np.array_equal(np.roll(acts, s, axis=0), ra) for s in range(len(acts))):
                labels.append(k)
                break
            if ra.shape[1] != acts.shape[1] and shape_disparity(
                    Arm(lengths).trace(acts), Arm(rl).trace(ra)) < threshold:
                labels.append(k)
                break
        else:
            reps.append((lengths, acts))
            labels.append(len(reps) - 1)
    counts = np.bincount(labels)
    p = counts / counts.sum()
    return {"traditions": int(len(counts)),
            "diversity_shannon": float(-(p * np.log(p)).sum()),
            "diversity_simpson": float(1 - (p**2).sum()),
            "consensus": float(p.max())}
