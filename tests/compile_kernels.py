"""Compile the engine's kernels into numba's cache: ``python tests/compile_kernels.py KIND``.

``KIND`` is ``plain`` or ``granularity``: tiny runs which between them compile the kernels
most tests use. Both run two exposures of a demonstrator, a learner of another joint count, a
learner that starts knowing a behaviour and one whose segments grow while its keys hold its
own state (proprioception), for the block kernel's two kinds of imitators. The plain kind
also compiles the kernels of the largest joint step (180 degrees) and of traditions labelled
from int64 behaviours, int8 traces and int64 tick codes, as the granularity kind's block kernel
takes longer to compile than the plain one's: each kind takes about half the compile time.
tests/conftest.py runs both at once before the workers start, so that the kernels are
compiled once, not by each worker and each process a test starts while they are missing.
"""

from __future__ import annotations

import sys

import numpy as np

from culture_sim import CultureModel
from culture_sim.alice import AliceSettings
from culture_sim.measures.traditions import traces_many, tradition_labels, window_codes
from culture_sim.model import AgentSpec, EmbodimentSchedule
from culture_sim.rabit.behaviour import resolve_behaviour

KINDS = {"plain": AliceSettings.of(), "granularity": AliceSettings.of(granularity=2)}
ARM = (20.0, 20.0, 20.0)


def run(kind: str) -> None:
    """The runs of ``kind`` (see the module docstring)."""
    alice = KINDS[kind]
    own = AliceSettings.of(alice, metric={"action": 1, "state": 1}, proprioception=True)
    arms = [
        AgentSpec("d", ARM, resolve_behaviour("paper.b")),
        AgentSpec("i", (30.0, 30.0), alice=alice),
        AgentSpec("k", ARM, alice=alice, initial=resolve_behaviour("paper.c")),
        AgentSpec("g", (14.0,) * 3, alice=own, schedule=EmbodimentSchedule(changes=((1, ARM),))),
    ]
    CultureModel(arms, exposures=2, rng=0).run()
    if kind == "plain":
        largest = np.array([[180, 0, -180], [0, 180, 0], [-180, -180, 180]] * 4)
        arms = [AgentSpec("d", ARM, largest), AgentSpec("i", ARM, alice=alice)]
        CultureModel(arms, exposures=1, step=180, rng=0).run()
        seed = resolve_behaviour("paper.c")
        tradition_labels([((30.0, 30.0), seed[:, :2])], seeds=[("d", ARM, seed)])
        # a class shared across joint counts: traced from the model's int8 windows as they are
        traces_many(seed[None].astype(np.int8), np.array([ARM]), np.array([3]))
        # tick codes of int64 behaviours (the model's windows are int8 or int16)
        window_codes(seed[None].astype(np.int64), np.array([3]), 10)


if __name__ == "__main__":
    run(sys.argv[1])
