"""The package stands on its own: no citations of files users do not have, its licence and type
marker, every doctest run, the formatting checked, every figure module importable."""

import doctest
import importlib
import pkgutil
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import culture_sim

ROOT = Path(__file__).resolve().parents[1]

# Design notes of the team that wrote the package: not shipped, so never cited.
NOT_SHIPPED = re.compile(
    r"ALICE_SPEC|CONTRACT\.md|MEASURES\.md|STYLE\.md|ARCHITECTURE\.md|shared/docs|\.\./seed/"
)


def _user_files():
    yield ROOT / "README.md"
    for folder in ("culture_sim", "docs"):
        for path in sorted((ROOT / folder).rglob("*")):
            if path.is_file() and path.suffix in {".py", ".md", ".yaml", ".ipynb", ".txt"}:
                yield path


def test_no_citation_of_files_a_user_does_not_have():
    found = [
        f"{path.relative_to(ROOT)}:{k}: {line.strip()[:80]}"
        for path in _user_files()
        for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if NOT_SHIPPED.search(line)
    ]
    assert not found, "\n".join(found)


def test_the_pages_the_code_cites_exist():
    cited = set()
    for path in _user_files():
        cited |= set(re.findall(r"docs/[a-z_]+\.(?:md|py|ipynb)", path.read_text("utf-8")))
    assert {"docs/alice.md", "docs/measures.md", "docs/results.md"} <= cited
    missing = sorted(c for c in cited if not (ROOT / c).is_file())
    assert not missing


def test_licence_and_type_marker():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert meta["project"]["license"] == {"text": "MIT"}
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    assert "py.typed" in meta["tool"]["setuptools"]["package-data"]["culture_sim"]
    assert (Path(culture_sim.__file__).parent / "py.typed").is_file()


def _modules():
    yield "culture_sim"
    for info in pkgutil.walk_packages(culture_sim.__path__, "culture_sim."):
        if not info.name.endswith("__main__"):
            yield info.name


# Mesa 3.3's ComponentsView trips Solara's hook checker as app.py imports it (not ours; pytest
# drops culture_sim.viz's own filter once the test that imported the package ends)
@pytest.mark.filterwarnings("ignore:.*found despite early return:UserWarning")
@pytest.mark.parametrize("name", list(_modules()))
def test_doctests(name):
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as e:  # an optional extra (the browser view needs [viz])
        if e.name and e.name.split(".")[0] in {
            "solara",
            "reacton",
            "ipyvuetify",
            "ipywidgets",
            "altair",
        }:
            pytest.skip(f"{name} needs {e.name}")
        raise
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0


def test_every_module_with_examples_has_its_doctests_run():
    # the examples are collected by the test above; here: that there are many of them
    finder = doctest.DocTestFinder()
    with_examples = set()
    for name in _modules():
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError:
            continue
        if any(t.examples for t in finder.find(module)):
            with_examples.add(name)
    assert len(with_examples) >= 15


def test_figure_modules_exist():
    from culture_sim import figures as plots

    for name in plots.FIGURE_MODULES:
        importlib.import_module(name)


def test_ruff_format_is_applied():
    # ruff is in the [test] extra
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", "format", "--check", "culture_sim", "tests", "benchmarks"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _png_dpi(path: Path) -> tuple[float, int]:
    """(dots per inch from the pHYs chunk, width in pixels) of a PNG file."""
    import struct

    data = path.read_bytes()
    width = struct.unpack(">I", data[16:20])[0]
    k = data.find(b"pHYs")
    if k < 0:
        return 0.0, width
    ppm = struct.unpack(">I", data[k + 4 : k + 8])[0]  # pixels per metre
    return ppm * 0.0254, width


def test_reproduction_figures_are_legible():
    from culture_sim.paper import verdicts

    assert verdicts.FIGURE_DPI >= 150
    figures = sorted((ROOT / "docs" / "reproduction").glob("*.png"))
    assert figures
    for path in figures:
        dpi, width = _png_dpi(path)
        assert dpi >= 149 and width >= 600, f"{path.name}: {dpi:.0f} dpi, {width} px wide"
