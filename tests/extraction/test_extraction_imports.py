"""The extraction subpackage imports what its docstring allows, and nothing else."""
import ast
from pathlib import Path

import monofit.extraction

PACKAGE = Path(monofit.extraction.__file__).parent
STANDARD = {"__future__", "argparse", "contextlib", "dataclasses", "logging", "math", "time",
            "warnings", "pathlib"}
THIRD_PARTY = {"numpy", "scipy", "pandas", "threadpoolctl"}
PIPELINE = {"errors"}
BENCH_ONLY = {"matplotlib", "formats.files", "formats.traces", "formats"}


def imports(path):
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                found.add(node.module.split(".")[0])
            elif node.level == 2:
                found.add(node.module)
    return found


def test_imports_follow_the_docstring():
    for path in sorted(PACKAGE.glob("*.py")):
        allowed = STANDARD | THIRD_PARTY | PIPELINE
        if path.name == "bench.py":
            allowed |= BENCH_ONLY
        if path.name == "_lines.py":  # the peaks file's width limit, one constant
            allowed |= {"formats.peaks"}
        assert imports(path) <= allowed, (path.name, imports(path) - allowed)
