"""The suite runs on every core by default (pytest-xdist, in the ``[test]`` extra).

Plain ``pytest`` starts one worker per logical CPU (``PYTEST_XDIST_AUTO_NUM_WORKERS`` sets
another count); ``pytest -n 0`` or ``pytest -p no:xdist`` runs in one process, and without
pytest-xdist installed the suite runs in one process as before. This is a hook rather than
``-n`` in ``addopts`` so that those last two still work (``-n`` is an option of the plugin).
Tests that share an expensive module fixture carry ``pytest.mark.xdist_group`` with their
module's name, so that ``--dist loadgroup`` builds it on one worker only.

The engine's kernels are compiled by numba on first use and cached on disk (``cache=True``),
but a process reads the cache only where the file is already there: on a fresh machine both
workers (and the processes tests start) would compile the same kernels at the same time. So
plain ``pytest`` on several workers first compiles them into the cache, in two processes at
once (tests/compile_kernels.py); with a warm cache that takes a few seconds.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest


@pytest.hookimpl(wrapper=True)
def pytest_cmdline_main(config):
    """Default ``-n logical --dist loadgroup`` where pytest-xdist is loaded and ``-n`` unset."""
    if hasattr(config, "workerinput"):
        # a worker parses the command line again, without the options set here: it names the
        # groups of its tests to the scheduler only if told that the run is ``loadgroup``
        config.option.loadgroup = config.workerinput.get("loadgroup", config.option.loadgroup)
    elif config.pluginmanager.hasplugin("xdist"):
        if config.option.numprocesses is None and not config.option.collectonly:
            config.option.numprocesses = "logical"
            if config.option.dist == "no":
                config.option.dist = "loadgroup"
    return (yield)


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node):
    """Tell each worker whether the run is ``loadgroup`` (pytest-xdist's hook)."""
    node.workerinput["loadgroup"] = node.config.option.dist == "loadgroup"


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session):
    """Before the workers start, compile the kernels most tests use (the whole suite only)."""
    config = session.config
    whole_suite = config.args_source == pytest.Config.ArgsSource.TESTPATHS
    workers = getattr(config.option, "numprocesses", None)  # (an option of pytest-xdist)
    if hasattr(config, "workerinput") or not whole_suite or not workers:
        return
    script = Path(__file__).with_name("compile_kernels.py")
    runs = [
        subprocess.Popen([sys.executable, str(script), kind]) for kind in ("plain", "granularity")
    ]
    for run in runs:
        run.wait()
