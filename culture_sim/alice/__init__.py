"""ALICE: Action Learning for Imitation via Correspondences between Embodiments (§5, §6.3).

Settings (what the experimenter chooses) are kept apart from learned state (the
correspondence library and the arm's pose), as scikit-learn keeps parameters apart from
fitted attributes.
"""

from .generators import GENERATORS, GeneratingMechanism, register_generator
from .library import CorrespondenceLibrary, Key, Percept
from .settings import AliceSettings

__all__ = [
    "AliceSettings",
    "CorrespondenceLibrary",
    "GeneratingMechanism",
    "GENERATORS",
    "Key",
    "Percept",
    "register_generator",
]
