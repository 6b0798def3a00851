"""The package's layout: no module imports another that (directly or not) imports it back,
counting every import (top-level, inside functions and under TYPE_CHECKING), and the model
imports nothing but numpy, scipy and itself."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "pipeline"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports() -> dict[str, set[str]]:
    """module -> the package modules it imports (every import statement in the file)."""
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")
                    base = base[: len(base) - (node.level - 1)]
                    root = ".".join(base + ([node.module] if node.module else []))
                else:
                    root = node.module or ""
                targets = [root] + [f"{root}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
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


def test_no_import_circles():
    assert _cycles(_without_packages(_imports())) == []


def test_the_finder_sees_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_model_depends_on_numpy_and_scipy_only():
    allowed = set(sys.stdlib_module_names) | {"numpy", "scipy"}
    for path in (PACKAGE / "model").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                roots = {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and not node.level:
                roots = {(node.module or "").split(".")[0]}
            else:
                continue
            assert roots <= allowed, (path.name, roots - allowed)


def _closure(graph: dict[str, set[str]], start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        for t in graph[todo.pop()] - seen:
            seen.add(t)
            todo.append(t)
    return seen


def test_the_run_folder_reader_and_the_recorder_stand_apart_from_the_model():
    """The run folder's reader and every recording module import neither the model nor the
    configuration (which imports the model), even indirectly; the report does not import the
    recorder (data flows load -> simulate -> compare -> record -> report through the files)."""
    graph = _imports()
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
