"""Engines: every arm of a model stepped through a block of ticks (the hot path).

- :mod:`.contract`: what a model and an engine agree on (modes, :class:`EngineArrays` handed
  over, :class:`Block` handed back, the open windows a compiled fold fills, the built-in
  generating mechanisms).
- :mod:`.reference`: :class:`ReferenceEngine`, plain Python, the definition.
- :mod:`.fast`: ``FastEngine``, numba, the same numbers bit for bit, its arrays made by
  :mod:`.fast_arrays`, its kernels in :mod:`.kernels` (imported only when a fast engine is
  built: ``import culture_sim.engine`` does not load numba).
"""

from __future__ import annotations

from .contract import (
    BUILTIN_GENERATORS,
    EXPLOIT,
    IDLE,
    LEARN,
    SCRIPTED,
    Block,
    Bounds,
    Engine,
    EngineArrays,
    WindowBuffers,
    embodiment_spans,
)
from .reference import ReferenceEngine

__all__ = [
    "BUILTIN_GENERATORS",
    "EXPLOIT",
    "IDLE",
    "LEARN",
    "SCRIPTED",
    "Block",
    "Bounds",
    "Engine",
    "EngineArrays",
    "ReferenceEngine",
    "WindowBuffers",
    "embodiment_spans",
    "make_engine",
    "resolve_engine",
]


def resolve_engine(engine: str, generators) -> str:
    """The engine a model runs on: ``fast`` or ``reference``.

    ``auto`` is ``fast`` when every imitator's generating mechanism is built in (the compiled
    engine runs only those; it runs every ALICE setting), else ``reference``.
    """
    builtin = all(g in BUILTIN_GENERATORS for g in generators)
    if engine == "auto":
        return "fast" if builtin else "reference"
    if engine == "fast" and not builtin:
        raise ValueError(
            "the fast engine runs the built-in generating mechanisms only; "
            "use engine='reference' for registered ones"
        )
    if engine not in ("fast", "reference"):
        raise ValueError(f"engine must be 'auto', 'fast' or 'reference', got {engine!r}")
    return engine


def make_engine(engine: str, arrays: EngineArrays) -> Engine:
    """Build the engine ``engine`` (``auto``, ``fast`` or ``reference``) over ``arrays``."""
    imitators = [s for s in arrays.settings if s is not None]
    name = resolve_engine(engine, [s.generator for s in imitators])
    if name == "reference":
        return ReferenceEngine(arrays)
    from .fast import FastEngine  # numba only to build one (`culture-sim validate` imports us)

    return FastEngine(arrays)
