"""Loading culture_sim's cached numba kernels without numba's compiler set-up.

Before numba loads a kernel from its on-disk cache it "refreshes" its CPU target: it imports
and registers every typing and lowering implementation it has (NumPy, random, typed
containers, ...), which takes 0.1-0.2 s and is most of a command's first kernel call. Only a
compilation reads those registries; loaded machine code needs numba's runtime (NRT) alone.

:func:`load_lightly` gives each of a module's own dispatchers a loader that starts the
runtime instead of refreshing the target. It is set on the dispatcher's cache *instance*, so
numba itself and any other package's kernels in the same process keep numba's behaviour. A
kernel that is not in the cache is compiled as usual (the compiler refreshes the target
itself). When numba's caching internals are not the expected ones, nothing is changed.
"""

from __future__ import annotations

import types


def _load_overload(cache, sig, target_context):
    from numba.core.runtime import rtsys

    rtsys.initialize(target_context)
    with cache._guard_against_spurious_io_errors():
        return cache._load_overload(sig, target_context)
    return None  # an I/O error swallowed by the guard: numba compiles instead


def load_lightly(namespace: dict) -> None:
    """Make the numba dispatchers defined in ``namespace`` load their cache lightly.

    Args:
        namespace: A module's ``globals()``; every object in it with a numba cache (a
            ``cache=True`` dispatcher) gets the light loader.
    """
    for obj in list(namespace.values()):
        cache = getattr(obj, "_cache", None)
        if (
            hasattr(cache, "_load_overload")
            and hasattr(cache, "_guard_against_spurious_io_errors")
            and not isinstance(cache.__dict__.get("load_overload"), types.MethodType)
        ):
            cache.load_overload = types.MethodType(_load_overload, cache)
