"""Import Mesa without what the runs never use: pandas, and ``mesa.experimental``.

Mesa 3.3's ``mesa.datacollection`` imports pandas when it is imported (about 0.2 s), for
its ``get_*_dataframe`` methods only, and tolerates its absence (``with
contextlib.suppress(ImportError): import pandas as pd``). The runs of a sweep never make a
DataFrame, so :func:`import_mesa` imports Mesa with pandas hidden, then gives
``mesa.datacollection`` a stand-in that imports pandas, and takes its place, the first
time it is used: Mesa works as before, and pandas is imported by whatever needs it.

Mesa's package also imports ``mesa.experimental`` (``import mesa.experimental as
experimental``), whose continuous space imports ``scipy.spatial``: about 0.2 s, for
features the model does not use. :func:`import_mesa` puts an unexecuted module of that
package in its place first (:class:`_Deferred`): its code runs, in that same module, the
first time one of its names is asked for, and importing one of its submodules works as
always.

Mesa's ``method_logger`` takes the name of the class it decorates from
``inspect.getouterframes``, which looks up the source file of every frame on the stack (for
the import system's frozen frames, by going over every imported module), and its module
logger finds its module with ``inspect.getmodule`` (over every imported module's file too):
0.04 s or more in a driver holding numpy, pydantic and networkx, for names the frames give.
While Mesa is imported, ``getouterframes`` gives the frames without their source and
``getmodule`` a frame's module by its name (:func:`_frames_only`).
Standard library only.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.machinery
import importlib.util
import inspect
import sys
import types

#: The packages Mesa imports that the runs never use, executed when first used.
DEFERRED = ("mesa.experimental",)


class _Pandas:
    """``mesa.datacollection.pd`` until first used: then pandas itself, imported then."""

    def __init__(self, module):
        self._module = module

    def __getattr__(self, name):
        import pandas

        self._module.pd = pandas
        return getattr(pandas, name)


class _Deferred(types.ModuleType):
    """A package imported but not yet executed: its code runs on the first missing name.

    What the import system reads (``__spec__``, ``__path__``, ``__name__``...) is set
    beforehand, so ``import a.b``, ``import a.b as c`` and the import of a submodule do not
    execute it; ``getattr`` of any other name does, once, then the module is an ordinary one.
    """

    def __getattr__(self, name):
        self.__class__ = types.ModuleType  # from now on an ordinary module: no second run
        try:
            self.__spec__.loader.exec_module(self)
        except BaseException:
            sys.modules.pop(self.__name__, None)  # as a failed import leaves it
            raise
        return getattr(self, name)


def _defer(name: str) -> None:
    """Put a :class:`_Deferred` module of the package ``name`` in ``sys.modules``.

    Nothing is done where the package is not found or not a package of source files.
    """
    parent, _, _ = name.rpartition(".")
    top = importlib.util.find_spec(parent)  # finds the package, does not import it
    if top is None or not top.submodule_search_locations:
        return
    spec = importlib.machinery.PathFinder.find_spec(name, top.submodule_search_locations)
    if spec is None or not isinstance(spec.loader, importlib.machinery.SourceFileLoader):
        return
    module = importlib.util.module_from_spec(spec)
    module.__class__ = _Deferred
    sys.modules[name] = module


def _outer_frames(frame, context=1):
    """``inspect.getouterframes`` without the source: file, line and function of each frame."""
    out = []
    while frame is not None:
        code = frame.f_code
        out.append(
            inspect.FrameInfo(frame, code.co_filename, frame.f_lineno, code.co_name, None, None)
        )
        frame = frame.f_back
    return out


def _module_of(obj, _filename=None):
    """``inspect.getmodule``, a frame's module taken from its globals' ``__name__``."""
    if inspect.isframe(obj):
        module = sys.modules.get(obj.f_globals.get("__name__"))
        if module is not None:
            return module
    return _getmodule(obj, _filename)


_getmodule = inspect.getmodule


@contextlib.contextmanager
def _frames_only():
    """Inside (Mesa's import only): :func:`_outer_frames` and :func:`_module_of` in inspect."""
    saved = inspect.getouterframes, inspect.getmodule
    inspect.getouterframes, inspect.getmodule = _outer_frames, _module_of
    try:
        yield
    finally:
        inspect.getouterframes, inspect.getmodule = saved


def _forget_mesa() -> None:
    for name in [m for m in sys.modules if m == "mesa" or m.startswith("mesa.")]:
        del sys.modules[name]


def import_mesa():
    """Import and return ``mesa``, its DataCollector's pandas imported on first use.

    Where Mesa is imported already, this is a plain ``import mesa``; where pandas is, or
    Mesa does not import without it (another version), pandas is left as it is.
    """
    if "mesa" in sys.modules:
        return importlib.import_module("mesa")
    for name in DEFERRED:
        _defer(name)
    with _frames_only():
        return _import_mesa()


def _import_mesa():
    if "pandas" in sys.modules:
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
