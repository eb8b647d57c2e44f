"""Compile the engine's kernels into numba's cache: ``python tests/compile_kernels.py KIND``.

``KIND`` is ``plain`` or ``granularity``: one tiny run each, which between them compile the
kernels most tests use (the block kernel for each of its two kinds of imitators, learners that
start knowing a behaviour, the measures of mixed joint counts), about half the compile time
each. tests/conftest.py runs both at once before the workers start, so that the kernels are
compiled once, not by each worker and each process a test starts while they are missing.
"""

from __future__ import annotations

import sys

from culture_sim import CultureModel
from culture_sim.alice import AliceSettings
from culture_sim.model import AgentSpec
from culture_sim.rabit.behaviour import resolve_behaviour

KINDS = {"plain": AliceSettings.of(), "granularity": AliceSettings.of(granularity=2)}


def run(kind: str) -> None:
    """One exposure of a demonstrator, a learner and a learner that knows a behaviour."""
    alice = KINDS[kind]
    arms = [
        AgentSpec("d", (20.0, 20.0, 20.0), resolve_behaviour("paper.b")),
        AgentSpec("i", (30.0, 30.0), alice=alice),
        AgentSpec("k", (20.0, 20.0, 20.0), alice=alice, initial=resolve_behaviour("paper.c")),
    ]
    CultureModel(arms, exposures=1, rng=0).run()


if __name__ == "__main__":
    run(sys.argv[1])
