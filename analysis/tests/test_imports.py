"""The package's import structure (issue 20): no module imports back into one
that imports it, the shared helpers import no module of the package, and
every module imports alone in a fresh interpreter.

Imports are read with ast, function-level (lazy) imports included: a cycle
hidden inside a function is still a cycle for a reader of the code."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = "trailsim_analysis"
ANALYSIS = Path(__file__).resolve().parents[1]
PKG_DIR = ANALYSIS / PACKAGE
MODULES = sorted(p.stem for p in PKG_DIR.glob("*.py") if p.stem != "__init__")

#: Shared helpers: finding the binary, scene names, atomic writes, HTML table
#: parts. They import no other module of the package, so any module may use them.
HELPERS = {"binary", "scenes", "files", "htmlparts"}
#: The job modules, and what each may import of the package (only downward:
#: never another job, except what-ifs, which runs sweeps).
JOBS = {"main_job", "sweep", "whatifs", "speed_accuracy", "paper_table"}


def package_imports(source: str) -> set[str]:
    """Modules of the package that `source` imports, at any depth."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module:
            mod = node.module
            if node.level:  # relative: from . import x / from .x import y
                if mod:
                    found.add(mod.split(".")[0])
                else:
                    found.update(a.name for a in node.names)
            elif mod == PACKAGE:
                found.update(a.name.split(".")[0] for a in node.names)
            elif mod.startswith(PACKAGE + "."):
                found.add(mod.split(".")[1])
        elif isinstance(node, ast.ImportFrom) and node.level:
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith(PACKAGE + "."):
                    found.add(a.name.split(".")[1])
    return {m for m in found if m in MODULES}


def import_graph(pkg_dir: Path = PKG_DIR) -> dict[str, set[str]]:
    return {p.stem: package_imports(p.read_text()) - {p.stem}
            for p in sorted(pkg_dir.glob("*.py")) if p.stem != "__init__"}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as [a, b, ..., a], or None."""
    state: dict[str, int] = {}  # 1 on the path, 2 done
    path: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        path.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                return path[path.index(d):] + [d]
            if d not in state:
                c = visit(d)
                if c:
                    return c
        path.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            c = visit(m)
            if c:
                return c
    return None


def test_the_reader_sees_lazy_and_relative_imports():
    src = ("from trailsim_analysis import stats as S\n"
           "def f():\n    from trailsim_analysis.sweep import scene_stem\n"
           "    import trailsim_analysis.report\n"
           "from . import charts\n")
    assert package_imports(src) == {"stats", "sweep", "report", "charts"}


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_no_import_cycle_in_the_package():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_helpers_exist_and_import_nothing_of_the_package():
    graph = import_graph()
    assert HELPERS <= set(graph), f"missing helper modules: {sorted(HELPERS - set(graph))}"
    bad = {h: sorted(graph[h]) for h in HELPERS if graph[h]}
    assert not bad, f"shared helpers must import no module of the package: {bad}"


def test_jobs_import_no_job_but_whatifs_the_sweep():
    graph = import_graph()
    for job in JOBS:
        others = graph[job] & JOBS
        allowed = {"sweep"} if job == "whatifs" else set()
        assert others <= allowed, f"{job} imports the job module(s) {sorted(others - allowed)}"


def test_only_cli_imports_cli():
    graph = import_graph()
    users = sorted(m for m, deps in graph.items() if "cli" in deps and m != "__main__")
    assert not users, f"cli is the top of the package; imported by {users}"


@pytest.mark.parametrize("module", MODULES)
def test_each_module_imports_alone(module):
    """A fresh interpreter per module: an import that works only because some
    other module was imported first fails here."""
    name = PACKAGE if module == "__main__" else f"{PACKAGE}.{module}"
    code = f"import importlib; importlib.import_module({name!r})"
    p = subprocess.run([sys.executable, "-c", code], cwd=ANALYSIS, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, f"import {name} alone failed:\n{p.stderr[-2000:]}"
