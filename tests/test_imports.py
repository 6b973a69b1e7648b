"""The package's module graph: every module imports alone, and no two import each other.

A cycle (a imports b, b imports a, at module level or inside a function) makes the
import order matter and hides a layer that should have been split; the static check
below reads the imports from the source, so it also sees the ones inside functions.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "dolfinx_cell"


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Package modules that ``name`` imports (module or function level)."""
    base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        targets: list[str] = []
        if isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level:
                mod = ".".join(base[: len(base) - node.level + 1] + ([mod] if mod else []))
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        found |= {t for t in targets if t in MODULES and t != name
                  and not name.startswith(t + ".")}
    return found


def test_no_import_cycles():
    graph = {m: _imports(m, p) for m, p in MODULES.items()}
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    cycles = []

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycles.append(" -> ".join(path[path.index(n):] + [n]))
            elif n not in state:
                visit(n, path + [n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, cycles


def test_every_module_imports_alone():
    """Each module in a fresh interpreter (run two at a time: the machine has 2 cores)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    names = sorted(MODULES)
    failures = []
    for i in range(0, len(names), 2):
        procs = [(n, subprocess.Popen([sys.executable, "-c", f"import {n}"], cwd=ROOT, env=env,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
                 for n in names[i:i + 2]]
        for n, proc in procs:
            _, err = proc.communicate(timeout=300)
            if proc.returncode != 0:
                failures.append(f"{n}: {err.strip().splitlines()[-1] if err.strip() else '?'}")
    assert not failures, failures


def test_no_generic_top_level_module(tmp_path):
    """The mesh builders install as dolfinx_cell.meshes; no top-level ``meshes`` exists."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    code = ("import importlib.util, dolfinx_cell.meshes as m; "
            "print(importlib.util.find_spec('meshes') is None, m.__name__)")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["True", "dolfinx_cell.meshes"]


def test_every_subpackage_is_installed():
    """pyproject's explicit package list names every folder of the package (a folder left
    out would be missing from a non-editable install)."""
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    listed = set(re.findall(r'"(dolfinx_cell(?:\.\w+)*)"', text.split("[tool.setuptools]")[1]
                            .split("[tool.setuptools.package-dir]")[0]))
    folders = {".".join(p.parent.relative_to(ROOT).parts) for p in PKG.rglob("__init__.py")}
    assert folders <= listed, sorted(folders - listed)
    assert "dolfinx_cell.meshes" in listed
