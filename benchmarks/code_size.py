"""Module and function sizes of the package: ``python -m benchmarks.code_size [ROOT]``.

Counts with :mod:`ast`: the lines of every module of ``ROOT/culture_sim`` (default: this
checkout), classes over 500 lines, and for every function its lines and parameters; prints
the totals, the largest modules and the longest functions.
"""

from __future__ import annotations

import ast
import statistics
import sys
from pathlib import Path


def sizes(root: Path) -> dict:
    """The size figures of the package under ``root``."""
    package = root / "culture_sim"
    modules, classes, functions = [], [], []
    for path in sorted(package.rglob("*.py")):
        src = path.read_text()
        name = str(path.relative_to(root))
        modules.append((len(src.splitlines()), name))
        for node in ast.walk(ast.parse(src)):
            length = getattr(node, "end_lineno", 0) - getattr(node, "lineno", 0) + 1
            if isinstance(node, ast.ClassDef) and length > 500:
                classes.append((length, f"{name}:{node.name}"))
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                a = node.args
                n_args = len(a.args) + len(a.kwonlyargs) + len(a.posonlyargs)
                functions.append((length, n_args, f"{name}:{node.name}"))
    return {
        "files": len(modules),
        "lines": sum(n for n, _ in modules),
        "largest_modules": sorted(modules, reverse=True)[:8],
        "large_classes": sorted(classes, reverse=True),
        "functions": len(functions),
        "median_function_lines": statistics.median(f[0] for f in functions),
        "functions_over_50_lines": sum(f[0] > 50 for f in functions),
        "functions_over_10_parameters": sum(f[1] > 10 for f in functions),
        "longest_functions": sorted(functions, reverse=True)[:6],
    }


if __name__ == "__main__":
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1]
    for key, value in sizes(root).items():
        print(f"{key}: {value}")
