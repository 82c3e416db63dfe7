"""The one-way data flow, checked on the source: files -> parsers -> Trial -> metrics -> reports.

Every module under ``ductam_logs/`` is parsed with :mod:`ast`; every import of a project module
(at module level, inside functions (lazy imports), under ``TYPE_CHECKING``, relative imports, and
``importlib.import_module`` / ``__import__`` calls with a literal name) must be allowed by the
matrix below. Orchestration (:mod:`ductam_logs.experiments`, :mod:`ductam_logs.campaign`, the
commands in :mod:`ductam_logs.cli`) sits above the layers and may import anything;
``ductam_logs/__init__.py`` (the ``load`` convenience) is exempt.

``from ductam_logs import __version__`` is allowed everywhere: it is a constant of the root
package, which every submodule import runs anyway. Any other name from the root package (``load``)
or a bare ``import ductam_logs`` is the loader, i.e. the parsers layer.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

import ductam_logs

PACKAGE_DIR = Path(ductam_logs.__file__).resolve().parent
ROOT = "ductam_logs"

#: Layer -> the project modules (and their submodules) it may import.
ALLOWED: dict[str, frozenset[str]] = {
    "errors": frozenset({"errors"}),
    # atomic: the one atomic-file writer, on the ground floor with errors (every layer writes)
    "atomic": frozenset({"errors", "atomic"}),
    # forking: the one rule for when a process may fork (every layer that forks asks it)
    "forking": frozenset({"forking"}),
    "model": frozenset({"errors", "atomic", "forking", "model"}),
    "parsers": frozenset({"errors", "forking", "model", "parsers"}),
    "metrics": frozenset({"errors", "forking", "model", "metrics"}),
    # parsers.ros.typesys: the ROS message definitions shared by the parsers and the writers;
    # parsers.ros.cdr_bulk: the CDR layout of a message type (the MCAP writer encodes by it)
    "sim": frozenset({"errors", "atomic", "forking", "model", "sim", "parsers.ros.typesys",
                      "parsers.ros.cdr_bulk"}),
    "reports": frozenset({"errors", "atomic", "forking", "model", "metrics", "reports"}),
    "export": frozenset({"errors", "atomic", "forking", "model", "metrics", "export"}),
}
#: Orchestration above the layers: may import anything.
UNRESTRICTED = frozenset({"experiments", "campaign", "cli"})
#: Root-package names that are not a dependency on a layer.
ROOT_CONSTANTS = frozenset({"__version__"})


@dataclass(frozen=True)
class ProjectImport:
    """One import of a project module: ``target`` is a dotted name starting with ``ductam_logs``."""

    module: str
    line: int
    target: str
    #: the names of ``from target import a, b`` (maybe submodules of ``target``); else empty
    names: tuple[str, ...] = ()


def module_name(path: Path) -> str:
    """``.../ductam_logs/reports/html.py`` -> ``ductam_logs.reports.html``."""
    rel = path.relative_to(PACKAGE_DIR).with_suffix("")
    parts = [ROOT, *rel.parts]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def layer_of(module: str) -> str:
    """The first component below the root package (``""`` for the root package itself)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _literal_prefix(node: ast.expr) -> str | None:
    """The leading literal text of a ``str`` constant or f-string, else None."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if (isinstance(node, ast.JoinedStr) and node.values
            and isinstance(node.values[0], ast.Constant) and isinstance(node.values[0].value, str)):
        return node.values[0].value
    return None


def _is_dynamic_import(call: ast.Call) -> bool:
    fn = call.func
    return ((isinstance(fn, ast.Attribute) and fn.attr == "import_module")
            or (isinstance(fn, ast.Name) and fn.id in {"import_module", "__import__"}))


def project_imports(source: str, module: str, is_package: bool = False) -> list[ProjectImport]:
    """Every import of a ``ductam_logs`` module in ``source`` (the module named ``module``)."""
    package = module if is_package else module.rpartition(".")[0]
    found: list[ProjectImport] = []

    def add(node: ast.AST, target: str, names: tuple[str, ...] = ()) -> None:
        if target == ROOT or target.startswith(ROOT + "."):
            found.append(ProjectImport(module, getattr(node, "lineno", 0), target, names))

    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(node, alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                base = ".".join(base_parts[: len(base_parts) - (node.level - 1)])
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module or ""
            if base == ROOT:
                for alias in node.names:        # ``from ductam_logs import x``: x is the target
                    if alias.name not in ROOT_CONSTANTS:
                        add(node, f"{ROOT}.{alias.name}")
            elif node.module is None:           # ``from . import x`` / ``from .. import x``
                for alias in node.names:
                    add(node, f"{base}.{alias.name}")
            else:
                add(node, base, tuple(alias.name for alias in node.names))
        elif isinstance(node, ast.Call) and _is_dynamic_import(node) and node.args:
            prefix = _literal_prefix(node.args[0])
            if prefix is not None:
                add(node, prefix.rstrip("."))
    return found


def allowed(module: str, target: str) -> bool:
    """Whether ``module`` may import ``target`` under :data:`ALLOWED`."""
    layer = layer_of(module)
    if module == ROOT or layer in UNRESTRICTED:
        return True
    rel = target.removeprefix(ROOT).removeprefix(".")
    return any(rel == ok or rel.startswith(ok + ".") for ok in ALLOWED[layer])


def violations(imports: list[ProjectImport]) -> list[str]:
    return [f"{i.module}:{i.line} imports {i.target}" for i in imports
            if not allowed(i.module, i.target)]


def _package_modules() -> list[tuple[str, Path]]:
    return [(module_name(p), p) for p in sorted(PACKAGE_DIR.rglob("*.py"))]


def _all_imports() -> list[ProjectImport]:
    out: list[ProjectImport] = []
    for module, path in _package_modules():
        out.extend(project_imports(path.read_text(encoding="utf-8"), module,
                                   is_package=path.name == "__init__.py"))
    return out




def _resolve(target: str, names: tuple[str, ...], modules: frozenset[str]) -> set[str]:
    """The package modules an import runs: ``from pkg import sub`` is ``pkg.sub`` when that is a
    module (else ``pkg`` itself); a name that is no module resolves to its nearest package."""
    found = {f"{target}.{n}" for n in names if f"{target}.{n}" in modules}
    if not names or len(found) < len(names):
        base = target
        while base not in modules and "." in base:
            base = base.rpartition(".")[0]
        if base in modules:
            found.add(base)
    return found


def import_graph(imports: list[ProjectImport], modules: frozenset[str]) -> dict[str, set[str]]:
    """Module -> the package modules it imports (module-level, lazy and type-checking alike).

    A module naming itself is no edge: that is a package loading ``f"{itself}.{name}"``, a
    submodule chosen at run time (``sim.scenarios``), which the literal prefix cannot tell apart.
    """
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for i in imports:
        graph.setdefault(i.module, set()).update(_resolve(i.target, i.names, modules) - {i.module})
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components of ``graph`` with two or more modules, i.e. modules that
    reach each other through imports (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component: set[str] = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(frozenset(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return cycles


# --------------------------------------------------------------------------- the real package
def test_every_module_belongs_to_a_known_layer() -> None:
    unknown = sorted({m for m, _ in _package_modules()
                      if m != ROOT and layer_of(m) not in set(ALLOWED) | UNRESTRICTED})
    assert unknown == [], f"classify these modules in tests/test_layering.py: {unknown}"


def test_no_layer_imports_from_above() -> None:
    imports = _all_imports()
    # the scan sees the package: module-level, lazy and type-checking imports alike
    targets = {(i.module, i.target) for i in imports}
    assert ("ductam_logs.reports.html", "ductam_logs.model.trial") in targets
    assert ("ductam_logs.reports.metrics_bridge", "ductam_logs.metrics.summary") in targets
    assert ("ductam_logs.campaign", "ductam_logs.parsers.registry") in targets   # lazy, allowed
    assert violations(imports) == []


def test_reports_layer_never_loads_files_itself() -> None:
    """No reports module reaches the loader, the parsers, the simulator or the experiments."""
    forbidden = ("ductam_logs.parsers", "ductam_logs.sim", "ductam_logs.experiments",
                 "ductam_logs.campaign", "ductam_logs.load", "ductam_logs.cli")
    bad = [f"{i.module}:{i.line} imports {i.target}" for i in _all_imports()
           if layer_of(i.module) == "reports"
           and (i.target == ROOT or i.target.startswith(forbidden))]
    assert bad == []


def test_no_import_cycles() -> None:
    """No circle anywhere in the package, whatever kind of import closes it."""
    modules = frozenset(m for m, _ in _package_modules())
    graph = import_graph(_all_imports(), modules)
    # the graph sees lazy imports and resolves ``from package import submodule``
    assert "ductam_logs.parsers.ros.ros1_scan" in graph["ductam_logs.parsers.ros.bag"]  # lazy
    assert "ductam_logs.parsers.loader" in graph[ROOT]
    cycles = import_cycles(graph)
    unexpected = sorted(sorted(c) for c in cycles)
    assert unexpected == [], f"import cycles: {unexpected}"


# --------------------------------------------------------------------------- the checker itself
@pytest.mark.parametrize(("module", "source"), [
    ("ductam_logs.reports.x", "def f():\n    from ductam_logs.parsers.loader import load\n"),
    ("ductam_logs.reports.x", "import ductam_logs\n"),
    ("ductam_logs.reports.x", "from ductam_logs import load\n"),
    ("ductam_logs.reports.x", "from ..parsers import registry\n"),
    ("ductam_logs.reports.x", "from .. import experiments\n"),
    ("ductam_logs.reports.x", "import importlib\nimportlib.import_module('ductam_logs.sim')\n"),
    ("ductam_logs.metrics.x", "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    from ductam_logs.reports.content import TrialReport\n"),
    ("ductam_logs.metrics.x", "from ductam_logs.sim import simulate\n"),
    ("ductam_logs.parsers.x", "from ductam_logs.metrics.summary import compute_metrics\n"),
    ("ductam_logs.model.x", "from ductam_logs.parsers.base import Parser\n"),
    ("ductam_logs.sim.x", "from ductam_logs.parsers.loader import load\n"),
    ("ductam_logs.sim.x", "from ductam_logs.metrics import compute_metrics\n"),
    ("ductam_logs.errors", "from ductam_logs.model import Trial\n"),
])
def test_checker_flags_upward_imports(module: str, source: str) -> None:
    assert len(violations(project_imports(source, module))) == 1


@pytest.mark.parametrize(("module", "source"), [
    ("ductam_logs.reports.x", "from ductam_logs.metrics.check import evaluate_claims\n"),
    ("ductam_logs.reports.x", "from . import escape\nfrom .page import page\n"),
    ("ductam_logs.sim.x", "def f():\n    from ductam_logs.parsers.ros.typesys import typestore\n"),
    ("ductam_logs.parsers.x", "import ductam_logs.model.trial\n"),
    ("ductam_logs.campaign", "import ductam_logs\nfrom ductam_logs.parsers import loader\n"),
    ("ductam_logs.cli.x", "from ductam_logs.sim import simulate\n"),
])
def test_checker_accepts_allowed_imports(module: str, source: str) -> None:
    assert project_imports(source, module)            # seen, and allowed
    assert violations(project_imports(source, module)) == []


def test_root_version_is_not_a_dependency_but_load_is() -> None:
    got = project_imports("from ductam_logs import __version__, load\n", "ductam_logs.reports.x")
    assert [i.target for i in got] == ["ductam_logs.load"]
    assert violations(got) == ["ductam_logs.reports.x:1 imports ductam_logs.load"]


def test_relative_imports_resolve_from_the_package() -> None:
    got = project_imports("from .content import assemble\nfrom .. import errors\n",
                          "ductam_logs.reports.html")
    assert [i.target for i in got] == ["ductam_logs.reports.content", "ductam_logs.errors"]
    got = project_imports("from .html import x\n", "ductam_logs.reports", is_package=True)
    assert [i.target for i in got] == ["ductam_logs.reports.html"]


def _graph_of(sources: dict[str, str]) -> dict[str, set[str]]:
    modules = frozenset(sources)
    imports = [i for m, src in sources.items() for i in project_imports(src, m)]
    return import_graph(imports, modules)


@pytest.mark.parametrize("sources", [
    {"ductam_logs.parsers.a": "from ductam_logs.parsers.b import x\n",
     "ductam_logs.parsers.b": "from ductam_logs.parsers.a import y\n"},
    {"ductam_logs.parsers.a": "from ductam_logs.parsers.b import x\n",       # lazy import
     "ductam_logs.parsers.b": "def f():\n    from ductam_logs.parsers.a import y\n"},
    {"ductam_logs.parsers.a": "from . import b\n",                          # via the package
     "ductam_logs.parsers.b": "from .c import z\n",
     "ductam_logs.parsers.c": "import ductam_logs.parsers.a\n"},
])
def test_cycle_checker_finds_circles(sources: dict[str, str]) -> None:
    assert import_cycles(_graph_of(sources)) == [frozenset(sources)]


def test_cycle_checker_accepts_a_shared_module_and_names_from_a_package() -> None:
    sources = {
        "ductam_logs.parsers.ros.bag": "from ductam_logs.parsers.ros.state import Conn\n"
                                       "def f():\n    from .scan import read\n",
        "ductam_logs.parsers.ros.scan": "from ductam_logs.parsers.ros.state import Conn\n",
        "ductam_logs.parsers.ros.state": "from ductam_logs.parsers import ParseOptions\n",
        "ductam_logs.parsers": "from ductam_logs.parsers.base import ParseOptions\n",
        "ductam_logs.parsers.base": "",
    }
    graph = _graph_of(sources)
    assert graph["ductam_logs.parsers.ros.state"] == {"ductam_logs.parsers"}
    assert import_cycles(graph) == []
