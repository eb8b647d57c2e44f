"""The tutorial (docs/tutorial.py, a jupytext percent script) runs from start to end."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_tutorial_runs(tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg", "CULTURE_SIM_TUTORIAL_OUT": str(tmp_path)}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "docs" / "tutorial.py")],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "ended at tick 578 after 578 steps" in proc.stdout  # 2 + 8 x 72 ticks
    # batch_run and culture-sim run: 2 points x 4 replicates x 6 exposures x 2 arms
    assert "96 of 96 rows equal (96 rows in exposures.csv)" in proc.stdout
    for name in ("learning.png", "batch.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_readme_python_example_runs_the_mesa_way():
    text = (ROOT / "README.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    assert "while model.running:" in code and "mesa.batch_run" in code
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    errors = eval(proc.stdout.splitlines()[0])  # the mean error per exposure
    assert len(errors) == 10 and errors[-1] < errors[0]
