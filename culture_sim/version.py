"""The version of culture_sim (also in ``pyproject.toml``)."""

__version__ = "1.0.0"
