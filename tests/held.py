"""What a test measures of memory an object holds (tracemalloc), shared by the memory tests."""

from __future__ import annotations

import gc
import tracemalloc


def freed_by_dropping(obj, attr: str) -> int:
    """Bytes freed when ``obj.attr`` is set to ``None``; stops tracemalloc (started before).

    Collected before and after, so that only what the attribute alone kept counts.
    """
    gc.collect()
    held = tracemalloc.get_traced_memory()[0]
    setattr(obj, attr, None)
    gc.collect()
    freed = held - tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    return freed
