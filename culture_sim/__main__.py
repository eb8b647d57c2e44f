"""``python -m culture_sim``: the same as the ``culture-sim`` command."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
