"""The package's layout: data flow one way through the subpackages, no import cycle, no private
name taken from another module (the imports are read with ast, nothing is run)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from helpers.paths import ROOT

#: Folder -> import name (pyproject.toml's package-dir).
FOLDERS = {"pipeline": "monofit", "models": "monofit.models"}
#: Layers, lowest first: a module may import its own layer and those below it.
LAYERS = ("monofit.version", "monofit.models", "monofit.errors", "monofit.formats",
          "monofit.extraction", "monofit.inference", "monofit.studies", "monofit.reporting",
          "monofit._bench")
#: Modules on top of every layer (may import anything of the package).
TOP = ("monofit", "monofit.api", "monofit.cli", "monofit.__main__")


def _modules() -> dict[str, Path]:
    modules = {}
    for folder, name in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            modules[".".join((name, *parts))] = path
    return modules


MODULES = _modules()


def _package(module: str) -> str:
    path = MODULES[module]
    return module if path.name == "__init__.py" else module.rsplit(".", 1)[0]


#: The imports of each (module, file) already read: the tests below walk every module.
_IMPORTS: dict[tuple[str, Path], list[tuple[str, tuple[str, ...], int]]] = {}


def _imports(module: str) -> list[tuple[str, tuple[str, ...], int]]:
    """(imported module, names taken from it, line) for every import of `module`, the ones
    inside functions included (read once a process for each module and file)."""
    key = (module, MODULES[module])
    if key not in _IMPORTS:
        _IMPORTS[key] = _read_imports(module)
    return _IMPORTS[key]


def _read_imports(module: str) -> list[tuple[str, tuple[str, ...], int]]:
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, (), node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _package(module).split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = tuple(alias.name for alias in node.names)
            # `from package import submodule` imports the submodule
            subs = [f"{target}.{n}" for n in names if f"{target}.{n}" in MODULES]
            found += [(sub, (), node.lineno) for sub in subs]
            rest = tuple(n for n in names if f"{target}.{n}" not in MODULES)
            if rest or not subs:
                found.append((target, rest, node.lineno))
    return [(target, names, line) for target, names, line in found
            if target == "monofit" or target.startswith("monofit.")]


def _layer(module: str) -> int | None:
    """Index of `module`'s layer; None on top."""
    if module in TOP:
        return None
    for i, layer in reversed(list(enumerate(LAYERS))):
        if module == layer or module.startswith(layer + "."):
            return i
    raise AssertionError(f"{module} belongs to no layer: add it to LAYERS or TOP")


def test_every_module_has_a_layer():
    for module in MODULES:
        _layer(module)


def test_imports_follow_the_data_flow():
    wrong = []
    for module in MODULES:
        here = _layer(module)
        if here is None:
            continue
        for target, _, line in _imports(module):
            if target not in MODULES:
                wrong.append(f"{module}:{line} imports {target}, which does not exist")
                continue
            there = _layer(target)
            if there is None or there > here:
                wrong.append(f"{module}:{line} imports {target}, against the data flow")
    assert not wrong, "\n".join(wrong)


def test_models_import_nothing_of_the_pipeline():
    for module in MODULES:
        if module.startswith("monofit.models"):
            for target, _, line in _imports(module):
                assert target.startswith("monofit.models"), f"{module}:{line} imports {target}"


def test_no_import_cycle():
    graph = {module: {target for target, _, _ in _imports(module)
                      if target in MODULES and target != module
                      and not module.startswith(target + ".")}  # a package's own __init__
             for module in MODULES}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(module):
        state[module] = 1
        stack.append(module)
        for target in sorted(graph[module]):
            if state.get(target) == 1:
                cycle = stack[stack.index(target):] + [target]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if target not in state:
                visit(target)
        stack.pop()
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module)


def test_no_private_name_taken_from_another_module():
    taken = [f"{module}:{line} takes {name} from {target}"
             for module in MODULES for target, names, line in _imports(module)
             for name in names if name.startswith("_") and not name.startswith("__")]
    assert not taken, "\n".join(taken)


def test_every_subpackage_says_what_it_may_import():
    for module, path in MODULES.items():
        if path.name == "__init__.py" and module.count(".") == 1 and module not in TOP:
            doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
            if module != "monofit.models":
                assert "May import" in doc, f"{module}: docstring says nothing of its imports"


def test_the_checker_sees_a_wrong_import(tmp_path, monkeypatch):
    """The direction test can fail: an upward import in a formats module is reported."""
    fake = tmp_path / "fake.py"
    fake.write_text("from ..reporting.plots import plot_peaks\n", encoding="utf-8")
    monkeypatch.setitem(MODULES, "monofit.formats.fake", fake)
    (target, names, _), = _imports("monofit.formats.fake")
    assert (target, names) == ("monofit.reporting.plots", ("plot_peaks",))
    assert _layer(target) > _layer("monofit.formats.fake")


def test_every_subpackage_is_an_attribute_of_monofit():
    """``monofit.NAME`` imports each subpackage on first use (the package's lazy
    ``__getattr__``), none forgotten."""
    import monofit

    folders = [path.parent.name for path in (ROOT / "pipeline").glob("*/__init__.py")
               if not path.parent.name.startswith("_")]  # private: the benchmarks
    names = [*folders, "models", "api", "cli", "errors"]
    assert "extraction" in folders
    for name in names:
        assert getattr(monofit, name).__name__ == f"monofit.{name}", name
