"""Import Mesa without importing pandas until something asks for a DataFrame.

Mesa 3.3's ``mesa.datacollection`` imports pandas when it is imported (about 0.2 s), for
its ``get_*_dataframe`` methods only, and tolerates its absence (``with
contextlib.suppress(ImportError): import pandas as pd``). The runs of a sweep never make a
DataFrame, so :func:`import_mesa` imports Mesa with pandas hidden, then gives
``mesa.datacollection`` a stand-in that imports pandas, and takes its place, the first
time it is used: Mesa works as before, and pandas is imported by whatever needs it.
Standard library only.
"""

from __future__ import annotations

import importlib
import sys


class _Pandas:
    """``mesa.datacollection.pd`` until first used: then pandas itself, imported then."""

    def __init__(self, module):
        self._module = module

    def __getattr__(self, name):
        import pandas

        self._module.pd = pandas
        return getattr(pandas, name)


def _forget_mesa() -> None:
    for name in [m for m in sys.modules if m == "mesa" or m.startswith("mesa.")]:
        del sys.modules[name]


def import_mesa():
    """Import and return ``mesa``, its DataCollector's pandas imported on first use.

    Where Mesa or pandas are imported already, or Mesa does not import as expected (another
    version), this is a plain ``import mesa``.
    """
    if "mesa" in sys.modules or "pandas" in sys.modules:
        return importlib.import_module("mesa")
    sys.modules["pandas"] = None  # `import pandas` raises ImportError while Mesa imports
    try:
        datacollection = importlib.import_module("mesa.datacollection")
    except ImportError:  # Mesa needs pandas somewhere else: import it as it is
        datacollection = None
    finally:
        if sys.modules.get("pandas", ...) is None:
            del sys.modules["pandas"]
    if datacollection is None or hasattr(datacollection, "pd"):
        _forget_mesa()
        return importlib.import_module("mesa")
    datacollection.pd = _Pandas(datacollection)
    return importlib.import_module("mesa")
