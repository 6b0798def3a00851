"""The package's layout: no module imports another that (directly or not) imports it back,
counting every import (top-level, inside functions and under TYPE_CHECKING), and the model
imports nothing but numpy, scipy and itself."""

from __future__ import annotations

import ast
import json
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "pipeline"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _statements(source: str) -> list[list]:
    """Every import statement of a file (top-level, inside functions, under TYPE_CHECKING) as
    ``[level, module, [names]]``; ``level`` is -1 for ``import a, b``, whose names are the
    modules."""
    rows: list[list] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            rows.append([node.level, node.module, [a.name for a in node.names]])
        elif isinstance(node, ast.Import):
            rows.append([-1, None, [a.name for a in node.names]])
    return rows


def _import_statements() -> dict[str, list[list]]:
    """file (relative to the package's parent) -> its :func:`_statements`: parsing the
    package is most of these tests' time, so it is parsed once for all of them."""
    return {
        str(path.relative_to(PACKAGE.parent)): _statements(path.read_text(encoding="utf-8"))
        for path in sorted(PACKAGE.rglob("*.py"))
    }


@pytest.fixture(scope="module")
def statements(shared_once) -> dict[str, list[list]]:
    """:func:`_import_statements` once for the session (every pytest-xdist worker reads it)."""

    def make(folder: Path) -> None:
        (folder / "imports.json").write_text(json.dumps(_import_statements()))

    return json.loads((shared_once("package-import-statements", make) / "imports.json").read_text())


def _imports(statements: dict[str, list[list]]) -> dict[str, set[str]]:
    """module -> the package modules it imports (every import statement in the file)."""
    modules = {_module_name(PACKAGE.parent / f): PACKAGE.parent / f for f in statements}
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for level, module, names in statements[str(path.relative_to(PACKAGE.parent))]:
            targets: list[str] = []
            if level >= 0:
                if level:
                    base = package.split(".")
                    base = base[: len(base) - (level - 1)]
                    root = ".".join(base + ([module] if module else []))
                else:
                    root = module or ""
                targets = [root] + [f"{root}.{a}" for a in names]
            else:
                targets = names
            for t in targets:
                if t in modules and t != name:
                    graph[name].add(t)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def _without_packages(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """A package's __init__ re-exporting its modules is not a circle of those modules."""
    packages = {m for m in graph if (PACKAGE.parent / m.replace(".", "/") / "__init__.py").exists()}
    return {m: {t for t in deps if t not in packages} for m, deps in graph.items() if m not in packages}


def test_no_import_circles(statements):
    assert _cycles(_without_packages(_imports(statements))) == []


def test_the_finder_sees_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_statements_are_every_import_of_the_file():
    """What the checks read of a file: relative and absolute imports, inside functions and
    under TYPE_CHECKING too (a source of this test's own, not the package)."""
    src = "import os, numpy.linalg\nfrom . import a\nif T:\n    from ..b import c as d\n"
    src += "def f():\n    from x.y import z\n"
    assert sorted(_statements(src), key=str) == sorted(
        [[-1, None, ["os", "numpy.linalg"]], [1, None, ["a"]], [2, "b", ["c"]], [0, "x.y", ["z"]]], key=str
    )


def test_model_depends_on_numpy_and_scipy_only(statements):
    allowed = set(sys.stdlib_module_names) | {"numpy", "scipy"}
    model = [f for f in statements if Path(f).parts[:2] == ("pipeline", "model")]
    assert len(model) == len(list((PACKAGE / "model").rglob("*.py")))
    for f in model:
        for level, module, names in statements[f]:
            if level < 0:
                roots = {a.split(".")[0] for a in names}
            elif not level:
                roots = {(module or "").split(".")[0]}
            else:
                continue
            assert roots <= allowed, (Path(f).name, roots - allowed)


def _closure(graph: dict[str, set[str]], start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        for t in graph[todo.pop()] - seen:
            seen.add(t)
            todo.append(t)
    return seen


def test_the_run_folder_reader_and_the_recorder_stand_apart_from_the_model(statements):
    """The run folder's reader and every recording module import neither the model nor the
    configuration (which imports the model), even indirectly; the report does not import the
    recorder (data flows load -> simulate -> compare -> record -> report through the files)."""
    graph = _imports(statements)
    for start in ["pipeline.runfolder"] + sorted(m for m in graph if m.startswith("pipeline.recording.")):
        reached = _closure(graph, start)
        assert not {m for m in reached if m.startswith("pipeline.model") or m == "pipeline.config"}, start
    for start in sorted(m for m in graph if m.startswith("pipeline.report.")):
        assert not {m for m in _closure(graph, start) if m.startswith("pipeline.recording")}, start


def test_the_closure_follows_imports_through_other_modules():
    assert _closure({"a": {"b"}, "b": {"c"}, "c": set()}, "a") == {"b", "c"}


def test_the_command_runs_openblas_on_one_thread_unless_the_user_chose(monkeypatch):
    """`pipeline` (the command, not a program importing the package) sets
    OPENBLAS_NUM_THREADS=1 before NumPy loads, and leaves any thread variable a user set."""
    import os

    import pipeline

    for v in pipeline.BLAS_THREAD_VARIABLES:
        monkeypatch.delenv(v, raising=False)
    monkeypatch.setattr(sys, "argv", ["/usr/bin/python3", "script.py"])
    pipeline._one_blas_thread_for_the_command()
    assert "OPENBLAS_NUM_THREADS" not in os.environ  # a program of the user's: untouched
    for argv0 in ("/venv/bin/pipeline", "-m"):
        monkeypatch.setattr(sys, "argv", [argv0, "run"])
        monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
        pipeline._one_blas_thread_for_the_command()
        assert os.environ["OPENBLAS_NUM_THREADS"] == "1"
    monkeypatch.delenv("OPENBLAS_NUM_THREADS")
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    pipeline._one_blas_thread_for_the_command()
    assert "OPENBLAS_NUM_THREADS" not in os.environ  # the user's OMP_NUM_THREADS holds
