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


def test_a_run_imports_neither_pandas_nor_matplotlib_in_the_driver(tmp_path):
    got = fresh(
        "import json, sys\n"
        "from culture_sim.cli import main\n"
        f"rc = main(['run', {str(ROOT / 'scenarios' / 'ring.yaml')!r}, '--workers', '1',"
        f" '--quiet', '--out', {str(tmp_path / 'r')!r}, '--set', 'replicates=1',"
        " '--set', 'exposures=2', '--no-plots'])\n"
        "print(json.dumps({'rc': rc, 'mods': sorted(m for m in ('pandas', 'matplotlib',"
        " 'mesa') if m in sys.modules)}))\n"
    )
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
