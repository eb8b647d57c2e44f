"""``python -m culture_sim``: the same as the ``culture-sim`` command."""

from .cli import program

if __name__ == "__main__":
    program()
