"""The per-tick table (``output.ticks``): a row per agent and tick it was live.

Made at the end of a run from the blocks the engine stepped
(:attr:`~culture_sim.model.windows.OpenWindows.ticks_chunks`), with numpy.
"""

from __future__ import annotations

import numpy as np

__all__ = ["TICK_COLUMNS", "tick_table", "vector_texts"]

#: The per-tick table's columns.
TICK_COLUMNS = ("agent", "exposure", "tick", "action", "state", "tip_x", "tip_y", "error")


def tick_table(chunks: list, ids: list[str], n_joints: np.ndarray, T: int) -> dict:
    """The per-tick table: a row per agent and tick it was live, in the order recorded.

    Columns ``agent, exposure, tick, action, state, tip_x, tip_y, error`` of Python
    values; ``action`` and ``state`` as text (``15|-15|0``, the agent's joint count at
    the end of the run), ``error`` ``None`` when the agent did not imitate. Made from the
    recorded blocks with numpy; each distinct action or state is made text once (a run
    repeats few of them).
    """
    if not chunks:
        return {k: [] for k in TICK_COLUMNS}
    parts: dict[str, list] = {k: [] for k in ("i", "t", "e", "act", "st", "tip", "err")}
    for t0, active, live, block, starts in chunks:
        k, a = np.nonzero(live)  # tick by tick, the active agents in order
        i = active[a]
        t = t0 + k
        parts["i"].append(i)
        parts["t"].append(t)
        parts["e"].append((t - starts[a]) // T)
        parts["act"].append(block.actions[k, i])
        parts["st"].append(block.states[k, i])
        parts["tip"].append(block.tips[k, i])
        parts["err"].append(block.errors[k, i, 0])
    i, t, e, act, st, tip, err = (np.concatenate(parts[k]) for k in parts)
    ids = np.array(ids, dtype=object)
    error = err.astype(object)
    error[np.isnan(err)] = None
    return {
        "agent": ids[i].tolist(),
        "exposure": e.tolist(),
        "tick": t.tolist(),
        "action": vector_texts(act, n_joints[i]),
        "state": vector_texts(st, n_joints[i]),
        "tip_x": tip[:, 0].tolist(),
        "tip_y": tip[:, 1].tolist(),
        "error": error.tolist(),
    }


def vector_texts(values: np.ndarray, nj: np.ndarray) -> list[str]:
    """``"|".join`` of the first ``nj[r]`` integers of each row ``r`` of ``values``."""
    out = np.empty(len(values), dtype=object)
    for n in np.unique(nj).tolist():
        rows = nj == n
        v = values[rows, :n].astype(np.int64)
        lo = int(v.min(initial=0))
        span = int(v.max(initial=0)) - lo + 1
        if span**n < 2**62:  # each row as one integer: a 1-d sort, not a sort of rows
            code = (v - lo) @ (span ** np.arange(n, dtype=np.int64))
            _, first, which = np.unique(code, return_index=True, return_inverse=True)
            distinct = v[first]
        else:
            distinct, which = np.unique(v, axis=0, return_inverse=True)
        texts = np.array(["|".join(map(str, r)) for r in distinct.tolist()], dtype=object)
        out[rows] = texts[which.reshape(-1)]
    return out.tolist()
