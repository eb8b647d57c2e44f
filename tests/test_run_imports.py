"""What the driver of ``culture-sim run`` imports: not what only figures and DataFrames need."""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def fresh(code: str) -> dict:
    """Run ``code`` in a fresh interpreter; the JSON it prints last."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONWARNINGS="ignore")
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=240
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


@functools.cache
def mesa_needs_pandas() -> bool:
    """Whether this Mesa imports pandas outside its DataCollector (Mesa 3.5's ``mesa.agent``
    does): then the driver has pandas whatever we do, and ``import_mesa`` is a plain import."""
    return fresh(
        "import json, sys\n"
        "sys.modules['pandas'] = None\n"
        "try:\n"
        "    import mesa\n"
        "    needs = False\n"
        "except ImportError:\n"
        "    needs = True\n"
        "print(json.dumps({'needs': needs}))\n"
    )["needs"]


def plain_mesa_imports(names) -> list[str]:
    """Which of ``names`` a run cannot leave unimported: none where ``import_mesa`` can defer
    them (Mesa 3.3), what a plain ``import mesa`` imports where it is a plain import (a Mesa
    that needs pandas outside its DataCollector, 3.5, whose own modules import scipy and
    ``mesa.experimental``)."""
    if not mesa_needs_pandas():
        return []
    got = fresh("import json, sys\nimport mesa\nprint(json.dumps({'mods': sorted(sys.modules)}))\n")
    return sorted(set(got["mods"]).intersection(names))


def _imported_by_a_run(tmp_path, names):
    """``{rc, mods}``: a short ring run's exit code, and which of ``names`` it imported."""
    return fresh(
        "import json, sys\n"
        "from culture_sim.cli import main\n"
        f"rc = main(['run', {str(ROOT / 'scenarios' / 'ring.yaml')!r}, '--workers', '1',"
        f" '--quiet', '--out', {str(tmp_path / 'r')!r}, '--set', 'replicates=1',"
        " '--set', 'exposures=2', '--no-plots'])\n"
        f"print(json.dumps({{'rc': rc, 'mods': sorted(m for m in {tuple(names)!r}"
        " if m in sys.modules)}))\n"
    )


def test_a_run_imports_neither_pandas_nor_matplotlib_in_the_driver(tmp_path):
    got = _imported_by_a_run(tmp_path, ("pandas", "matplotlib", "mesa"))
    assert got == {"rc": 0, "mods": ["mesa", "pandas"] if mesa_needs_pandas() else ["mesa"]}
    assert (tmp_path / "r" / "exposures.csv").is_file()


def test_mesa_imported_without_pandas_still_makes_its_dataframes():
    got = fresh(
        "import json, sys\n"
        "from culture_sim._mesa import import_mesa\n"
        "mesa = import_mesa()\n"
        "before = 'pandas' in sys.modules\n"
        "m = mesa.Model()\n"
        "d = mesa.DataCollector(model_reporters={'x': lambda m: 7})\n"
        "d.collect(m)\n"
        "df = d.get_model_vars_dataframe()\n"
        "import pandas\n"
        "print(json.dumps({'before': before, 'frame': isinstance(df, pandas.DataFrame),"
        " 'x': df['x'].tolist(), 'same': mesa.datacollection.pd is pandas}))\n"
    )
    want = {"before": mesa_needs_pandas(), "frame": True, "x": [7], "same": True}
    assert got == want


def test_a_run_leaves_mesa_experimental_and_scipy_spatial_unimported(tmp_path):
    # Mesa's package imports mesa.experimental (its continuous space imports scipy.spatial,
    # 0.2 s); the runs use neither, nor do the measures but for one shape comparison
    names = ("scipy.spatial", "mesa.experimental.continuous_space", "mesa.experimental.devs")
    got = _imported_by_a_run(tmp_path, names)
    assert got == {"rc": 0, "mods": plain_mesa_imports(names)}


#: The §7.1 setting, one demonstrator and one imitator (one tradition), two short runs.
PAIR = """name: pair
seed: 71
replicates: 2
exposures: 2
agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: imitator, lengths: [20, 20, 20]}
graph: {kind: edges, edges: [[model0, imitator]]}
alice: {metric: {action: 1, state: 1, effect: 0}, synchronize: true, looseness: 0.1}
"""


#: What a loaded kernel can drag in (numba.np.arraymath imports scipy.linalg), and the reach.
NUMBA_SCIPY = ("numba.np.arraymath", "scipy.linalg", "scipy.sparse")


def test_a_run_of_one_tradition_on_the_fast_engine_imports_no_scipy_linalg(tmp_path):
    # a kernel's cached machine code that refers to numba.np.arraymath (np.flatnonzero...)
    # imports that module when loaded, and with it scipy.linalg (0.16 s), whose BLAS it
    # checks; the reach of several traditions needs scipy.sparse, one tradition does not
    (tmp_path / "pair.yaml").write_text(PAIR)
    got = fresh(
        "import json, sys\n"
        "from culture_sim.cli import main\n"
        f"rc = main(['run', {str(tmp_path / 'pair.yaml')!r}, '--workers', '1',"
        f" '--quiet', '--out', {str(tmp_path / 'r')!r}, '--set', 'engine=fast', '--no-plots'])\n"
        "import numba.core.environment as e\n"
        "print(json.dumps({'rc': rc, 'loaded': len(e.Environment._memo) > 0,"
        f" 'mods': sorted(m for m in {NUMBA_SCIPY!r} if m in sys.modules)}}))\n"
    )
    assert got == {"rc": 0, "loaded": True, "mods": plain_mesa_imports(NUMBA_SCIPY)}


def test_mesa_experimental_deferred_still_works_when_used():
    got = fresh(
        "import json, sys\n"
        "from culture_sim._mesa import import_mesa\n"
        "mesa = import_mesa()\n"
        "before = 'mesa.experimental.devs' in sys.modules\n"
        "from mesa.experimental.devs import ABMSimulator\n"
        "import mesa.experimental as ex\n"
        "from mesa.experimental.continuous_space import ContinuousSpace\n"
        "print(json.dumps({'before': before, 'same': ex is mesa.experimental"
        " is sys.modules['mesa.experimental'], 'all': sorted(ex.__all__),"
        " 'devs': ex.devs.ABMSimulator is ABMSimulator,"
        " 'space': ex.continuous_space.ContinuousSpace is ContinuousSpace}))\n"
    )
    assert got == {
        "before": bool(plain_mesa_imports(["mesa.experimental.devs"])),
        "same": True,
        "all": ["continuous_space", "devs", "mesa_signals", "meta_agents"],
        "devs": True,
        "space": True,
    }


def test_shape_disparity_imports_scipy_when_used():
    got = fresh(
        "import json, sys\n"
        "import numpy as np\n"
        "from culture_sim.measures import fidelity as measures\n"
        "before = 'scipy.spatial' in sys.modules\n"
        "sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])\n"
        "d = measures.shape_disparity(sq, np.array([[0, 0], [1, 0], [2, 0], [3, 0]]))\n"
        "print(json.dumps({'before': before, 'd': round(d, 3)}))\n"
    )
    assert got == {"before": False, "d": 0.6}


def test_mesa_imported_without_looking_up_every_frames_source_and_its_logging_names_right():
    # Mesa's method_logger names the class it decorates from inspect.getouterframes: with
    # each outer frame's source file looked up (0.04 s over the modules a driver holds),
    # for a name that the frame's code already gives
    got = fresh(
        "import inspect, json, logging\n"
        "import numpy, networkx, pydantic\n"
        "calls = []\n"
        "looked = inspect.getsourcefile\n"
        "inspect.getsourcefile = lambda o: calls.append(1) or looked(o)\n"
        "from culture_sim._mesa import import_mesa\n"
        "mesa = import_mesa()\n"
        "inspect.getsourcefile = looked\n"
        "seen = []\n"
        "class H(logging.Handler):\n"
        "    def emit(self, record):\n"
        "        seen.append(record.getMessage())\n"
        "log = logging.getLogger('MESA.mesa.model')\n"
        "log.addHandler(H()); log.setLevel(logging.DEBUG)\n"
        "mesa.Model(seed=1)\n"
        "print(json.dumps({'lookups': len(calls), 'restored': [inspect.getouterframes.__module__,"
        " inspect.getmodule.__module__],"
        " 'logged': [m.split(' with')[0] for m in seen if m.startswith('calling')]}))\n"
    )
    assert got == {
        "lookups": 0,
        "restored": ["inspect", "inspect"],
        "logged": ["calling Model.__init__"],
    }
