"""The package structure of ``synth``: import direction, no cycles, module size, ``__all__``, doc paths.

The rule (docs/architecture.md): the stages of the pipeline are ordered, and a module may import
only from its own stage or an earlier one — never from a later one.  Every import counts:
module-level, inside functions, and under ``if TYPE_CHECKING:`` (a type-only import is still a
dependency a reader has to follow).  On top of the stage order there must be no import cycle
between modules at all, not even inside one package.

The tests mirror the modules: every ``tests/**/test_*.py`` is named after an existing module
(``tests/<package>/test_<module>[_<topic>].py``), and ``tests/oracle.py``, the tests' independent
reference, imports nothing of synth's model, certify or optimize code.

Modules are discovered by walking ``synth/`` on disk and parsed with :mod:`ast` (nothing is
imported), so the test keeps working as modules are split further; only the stage order below is
written down.
"""

from __future__ import annotations

import ast
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from helpers import REPO

ROOT = REPO
PKG = ROOT / "synth"
MAX_LINES = 450

__all__: list[str] = []

# (rank, group, module prefixes): lower ranks may be imported by higher ones.  Modules of one
# group may import each other (cycles aside); two groups of one rank are peers and must not.
STAGES: tuple[tuple[float, str, tuple[str, ...]], ...] = (
    (0, "errors/units/files/forked", ("synth.errors", "synth.units", "synth.files", "synth.interrupts", "synth.forked")),
    (1, "spec", ("synth.spec",)),
    (2, "model", ("synth.model",)),
    (3, "certify", ("synth.certify",)),
    (4, "optimize", ("synth.optimize",)),
    (4, "sim", ("synth.sim",)),
    (5.0, "result", ("synth.result",)),        # stage 5a: the record the pipeline builds
    (5.5, "pipeline", ("synth.pipeline", "synth.design_details", "synth.diagnosis")),  # 5b: may import result
    (6, "sensitivity", ("synth.sensitivity",)),  # re-solves through the pipeline
    (7, "sweep", ("synth.sweep",)),
    (8, "report", ("synth.report",)),
    (9, "console", ("synth.console",)),
    (10, "cli", ("synth.cli",)),
)
# staging area for work being moved into model/certify: importable from stage 2 on, and may
# itself import stages <= 3 (absent is fine)
STAGING = ("synth.sampled", 2.0, 3.0)
FACADE = "synth"


@dataclass(frozen=True)
class Import:
    """One import statement of a synth module.

    Parameters
    ----------
    source : str
        The importing module (dotted name).
    target : str
        The imported module, resolved to a module that exists under ``synth/``, or a
        non-synth top-level name.
    line : int
        Line of the statement in the source file.
    where : str
        ``"module"``, ``"function"`` or ``"TYPE_CHECKING"``.
    """

    source: str
    target: str
    line: int
    where: str

    def describe(self) -> str:
        """``synth.a -> synth.b (synth/a.py:12, function-level)``."""
        return f"{self.source} -> {self.target} ({_path(self.source)}:{self.line}, {self.where})"


def _modules() -> dict[str, tuple[Path, bool]]:
    """Every module under ``synth/``: dotted name -> (file, is package)."""
    out: dict[str, tuple[Path, bool]] = {}
    for path in sorted(PKG.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (path, is_pkg)
    return out


MODULES = _modules()


def _path(module: str) -> str:
    return MODULES[module][0].relative_to(ROOT).as_posix() if module in MODULES else module


def _known(name: str) -> str:
    """The longest prefix of ``name`` that is a synth module (``name`` itself for non-synth)."""
    parts = name.split(".")
    if parts[0] != "synth":
        return parts[0]
    for n in range(len(parts), 0, -1):
        cand = ".".join(parts[:n])
        if cand in MODULES:
            return cand
    return name


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(module: str) -> list[Import]:
    """Every import of ``module`` (see :func:`_parse_imports`)."""
    path, is_pkg = MODULES[module]
    return _parse_imports(module, is_pkg, path.read_text(encoding="utf-8"))


def _parse_imports(module: str, is_pkg: bool, source: str) -> list[Import]:
    """Every import in ``source``, relative ones resolved; ``from X import y`` -> ``X.y`` if a module."""
    tree = ast.parse(source)
    package = module if is_pkg else module.rpartition(".")[0]
    out: list[Import] = []

    def add(name: str, line: int, where: str) -> None:
        target = _known(name)
        if target != module:
            out.append(Import(module, target, line, where))

    def visit(node: ast.AST, where: str) -> None:
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node.lineno, where)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                base_parts = base_parts[: len(base_parts) - (node.level - 1)]
                base = ".".join(base_parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                add(sub if sub in MODULES else base, node.lineno, where)
        elif (isinstance(node, ast.Call) and isinstance(node.func, (ast.Attribute, ast.Name))
              and (node.func.attr if isinstance(node.func, ast.Attribute) else node.func.id) == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and not node.args[0].value.startswith(".")):
            add(node.args[0].value, node.lineno, where)
        for child in ast.iter_child_nodes(node):
            if isinstance(node, ast.If) and _is_type_checking(node.test) and child in node.body:
                visit(child, "TYPE_CHECKING")
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                visit(child, "function-level" if where == "module" else where)
            else:
                visit(child, where)

    visit(tree, "module")
    return out


IMPORTS = {m: _imports(m) for m in MODULES}


def _stage(module: str) -> tuple[float, str] | None:
    """(rank, group) of a module, or ``None`` if it belongs to no stage."""
    if module == STAGING[0] or module.startswith(STAGING[0] + "."):
        return STAGING[1], "sampled (staging)"
    for rank, group, prefixes in STAGES:
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return rank, group
    return None


def _label(module: str) -> str:
    st = _stage(module)
    return f"{module} [stage {st[0]:g} {st[1]}]" if st else module


def test_every_module_has_a_stage() -> None:
    """A new module must be placed in a stage (add a prefix to STAGES if it is a new package)."""
    loose = [m for m in MODULES if m != FACADE and _stage(m) is None]
    assert not loose, "modules under synth/ that belong to no stage:\n  " + "\n  ".join(
        f"{m} ({_path(m)})" for m in loose)


def _violation(imp: Import) -> str | None:
    src, dst = _stage(imp.source), _stage(imp.target)
    if src is None or dst is None:
        return None
    if imp.source.startswith(STAGING[0]):
        return None if dst[0] <= STAGING[2] else f"staging may import stages <= {STAGING[2]:g} only"
    if imp.target.startswith(STAGING[0]):
        return None if src[0] >= STAGING[1] else f"staging is importable from stage {STAGING[1]:g} on"
    if dst[0] > src[0]:
        return "upward import (an earlier stage imports a later one)"
    if dst[0] == src[0] and dst[1] != src[1]:
        return f"peers {src[1]} and {dst[1]} must not import each other"
    return None


def test_imports_flow_one_way() -> None:
    """No module imports a later stage (module-level, function-level and TYPE_CHECKING alike)."""
    bad = []
    for module, imports in IMPORTS.items():
        if module == FACADE:
            continue
        for imp in imports:
            why = _violation(imp)
            if why:
                bad.append(f"{_label(imp.source)} -> {_label(imp.target)}\n"
                           f"      {_path(imp.source)}:{imp.line}, {imp.where}: {why}")
    assert not bad, f"{len(bad)} import(s) against the stage order:\n  " + "\n  ".join(bad)


def test_facade_imports_lazily() -> None:
    """``synth/__init__.py`` imports only stdlib/typing at module level; synth modules inside functions."""
    bad = [imp.describe() for imp in IMPORTS.get(FACADE, [])
           if imp.where != "function-level"
           and (imp.target.startswith("synth") or imp.target not in sys.stdlib_module_names)]
    assert not bad, "the synth facade must import lazily (inside its functions):\n  " + "\n  ".join(bad)


def _sccs(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        m = stack.pop()
                        on_stack.discard(m)
                        comp.append(m)
                        if m == node:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def _shortest_cycle(graph: dict[str, set[str]], comp: list[str]) -> list[str]:
    """A shortest cycle through the first module of a component, staying inside it."""
    inside, start = set(comp), comp[0]
    prev: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for node in frontier:
            for child in sorted(graph[node] & inside):
                if child == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(prev[path[-1]])
                    return [start, *reversed(path[:-1]), start] if len(path) > 1 else [start, node, start]
                if child not in prev:
                    prev[child] = node
                    nxt.append(child)
        frontier = nxt
    return comp


def test_no_import_cycles() -> None:
    """No two modules import each other, directly or through others (every kind of import counts)."""
    graph = {m: {i.target for i in IMPORTS[m] if i.target in MODULES and i.target != FACADE} for m in MODULES}
    lines = {(i.source, i.target): i for imports in IMPORTS.values() for i in imports}
    msgs = []
    for comp in _sccs(graph):
        cycle = _shortest_cycle(graph, comp)
        steps = "\n".join(f"      {lines[(a, b)].describe()}" for a, b in zip(cycle, cycle[1:]))
        msgs.append(f"cycle {' -> '.join(cycle)}"
                    + (f"  (component of {len(comp)}: {', '.join(comp)})" if len(comp) > len(cycle) - 1 else "")
                    + f"\n{steps}")
    assert not msgs, f"{len(msgs)} import cycle(s):\n  " + "\n  ".join(msgs)


def test_modules_are_short() -> None:
    """No module under synth/ exceeds MAX_LINES lines."""
    long = sorted(((n, m) for m, (p, _) in MODULES.items()
                   if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES), reverse=True)
    assert not long, f"modules over {MAX_LINES} lines:\n  " + "\n  ".join(f"{_path(m)}: {n}" for n, m in long)


def _defines_all(path: Path) -> bool:
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, (ast.AnnAssign, ast.AugAssign)) else [])
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            return True
    return False


def test_every_module_declares_all() -> None:
    """Every module and package under synth/ assigns ``__all__`` at module level."""
    missing = [_path(m) for m, (p, _) in MODULES.items() if not _defines_all(p)]
    assert not missing, "modules without __all__:\n  " + "\n  ".join(missing)


# a repository path in prose: starts with one of these folders, not preceded by a path character
PATH_RE = re.compile(r"(?<![\w./\-])(?:synth|tests|bench|problems|docs)/[\w./*{},<>\-]*")
GENERATED = ("bench/out",)   # written by `make bench`, not tracked


def _expand(path: str) -> list[str]:
    """``a/{b,c}.py`` -> ``a/b.py``, ``a/c.py`` (nested braces are expanded one at a time)."""
    m = re.search(r"\{([^{}]*)\}", path)
    if not m:
        return [path]
    return [q for alt in m.group(1).split(",") for q in _expand(path[: m.start()] + alt + path[m.end():])]


def _doc_files() -> list[Path]:
    return [p for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))] if p.exists()]


def test_paths_in_docs_exist() -> None:
    """Every repository path written in README.md and docs/*.md exists (templates with <...> skipped)."""
    missing = []
    for doc in _doc_files():
        for n, line in enumerate(doc.read_text(encoding="utf-8").splitlines(), 1):
            for m in PATH_RE.finditer(line):
                raw = m.group(0).rstrip(".,:;")
                if "<" in raw or raw.startswith(GENERATED):
                    continue
                for path in _expand(raw):
                    ok = any(ROOT.glob(path)) if "*" in path else (ROOT / path).exists()
                    if not ok:
                        missing.append(f"{doc.relative_to(ROOT)}:{n}: {path}")
    assert not missing, "paths named in the docs that do not exist:\n  " + "\n  ".join(missing)


@pytest.mark.parametrize("text, expected", [("a/{b,c}.py", ["a/b.py", "a/c.py"]), ("a/b", ["a/b"]),
                                            ("x/{a,b}/{c,d}", ["x/a/c", "x/a/d", "x/b/c", "x/b/d"])])
def test_expand(text: str, expected: list[str]) -> None:
    """The brace expansion used by the doc-path check."""
    assert _expand(text) == expected


def test_cycle_finder() -> None:
    """Tarjan finds the two cycles of a small graph and the shortest cycle through each."""
    g = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"f"}, "f": {"e"}}
    comps = _sccs(g)
    assert sorted(comps) == [["a", "b", "c"], ["e", "f"]]
    assert _shortest_cycle(g, ["a", "b", "c"]) == ["a", "b", "c", "a"]
    assert _shortest_cycle(g, ["e", "f"]) == ["e", "f", "e"]


def test_import_parser() -> None:
    """Relative imports resolve against the package; TYPE_CHECKING and function-level are recorded."""
    src = """
from __future__ import annotations
from typing import TYPE_CHECKING
import numpy as np
from .metrics import summary
from .. import errors
from ..model import twoport
from ..spec.problem import Joint
if TYPE_CHECKING:
    from synth.report import content
def f():
    import synth.sweep.run
    importlib.import_module("synth.console")
"""
    got = {(i.target, i.where) for i in _parse_imports("synth.sim.run", False, src)}
    assert got >= {("synth.sim.metrics", "module"), ("synth.errors", "module"), ("synth.model.twoport", "module"),
                   ("synth.spec.problem", "module"), ("synth.report.content", "TYPE_CHECKING"),
                   ("synth.sweep.run", "function-level"), ("synth.console", "function-level"), ("numpy", "module")}
    pkg = {i.target for i in _parse_imports("synth.sim", True, "from .run import simulate\nfrom . import kernel")}
    assert pkg == {"synth.sim.run", "synth.sim.kernel"}


# --------------------------------------------------------------------------------------------
# the tests mirror the modules (docs/architecture.md, "Tests and benchmarks")

TESTS = ROOT / "tests"
WHOLE_PACKAGE_TESTS = ("test_architecture.py", "test_docstrings.py")   # about all of synth: at the top
ORACLE = TESTS / "oracle.py"
ORACLE_MUST_NOT_IMPORT = ("synth.model", "synth.certify", "synth.optimize")
ORACLE_HELPERS = ("helpers", "conftest")   # they import synth.model: the oracle must not lean on them


def _test_target(parts: tuple[str, ...], modules: dict[str, tuple[Path, bool]]) -> str | None:
    """The synth module a test file is named after, or ``None`` if its path fits no module.

    ``("certify", "test_checker_errata.py")`` -> ``synth.certify.checker`` (the tests of
    ``synth/<pkg>/<module>.py`` are ``tests/<pkg>/test_<module>[_<topic>].py``), and
    ``("test_cli_errors.py",)`` -> ``synth.cli`` (root modules: ``tests/test_<module>[_<topic>].py``).
    The longest matching module wins (``test_sampled_witness`` is ``sampled_witness``'s).
    """
    if not 1 <= len(parts) <= 2 or not parts[-1].startswith("test_") or not parts[-1].endswith(".py"):
        return None
    name = parts[-1][len("test_"):-len(".py")]
    package = "synth." + parts[0] if len(parts) == 2 else "synth"
    leaves = [m.rpartition(".")[2] for m, (_, is_pkg) in modules.items()
              if not is_pkg and m.rpartition(".")[0] == package]
    hits = [leaf for leaf in leaves if name == leaf or name.startswith(leaf + "_")]
    return f"{package}.{max(hits, key=len)}" if hits else None


def test_test_files_are_named_after_their_module() -> None:
    """Every tests/**/test_*.py is tests/<pkg>/test_<module>[_topic].py of an existing module."""
    bad = []
    for path in sorted(TESTS.rglob("test_*.py")):
        parts = path.relative_to(TESTS).parts
        if parts in ((n,) for n in WHOLE_PACKAGE_TESTS):
            continue
        if _test_target(parts, MODULES) is None:
            bad.append(f"tests/{'/'.join(parts)}")
    assert not bad, ("test files not named after a module (tests/<package>/test_<module>[_<topic>].py for "
                     "synth/<package>/<module>.py, tests/test_<module>[_<topic>].py for synth/<module>.py):\n  "
                     + "\n  ".join(bad))


@pytest.mark.parametrize("parts, expected", [
    (("certify", "test_checker_errata.py"), "synth.certify.checker"),
    (("certify", "test_sampled_witness.py"), "synth.certify.sampled_witness"),
    (("certify", "test_sampled.py"), "synth.certify.sampled"),
    (("sim", "test_run.py"), "synth.sim.run"),
    (("sweep", "test_run.py"), "synth.sweep.run"),
    (("test_cli_hostile.py",), "synth.cli"),
    (("test_pipeline_sampled.py",), "synth.pipeline"),
    (("test_optimize.py",), None),                    # a package, not a module: tests/optimize/test_<module>.py
    (("test_sampled_sim.py",), None),                 # no synth/sampled_sim.py
    (("model", "test_checker.py"), None),             # checker is certify's, not model's
    (("certify", "test_checkers.py"), None),          # a topic needs its underscore
    (("nopackage", "test_run.py"), None),
    (("certify", "deeper", "test_checker.py"), None),
    (("certify", "checker_test.py"), None),
])
def test_test_target_rule(parts: tuple[str, ...], expected: str | None) -> None:
    """The naming rule accepts the mirrored names and refuses misplaced ones."""
    assert _test_target(parts, MODULES) == expected


def _oracle_violations(source: str) -> list[str]:
    """Imports in ``source`` of synth's model/certify/optimize code or of the helpers that import it."""
    bad = []
    for node in ast.walk(ast.parse(source)):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level:
            names = [node.module or ""] + [f"{node.module}.{a.name}" for a in node.names]
        elif (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)
              and (getattr(node.func, "attr", None) or getattr(node.func, "id", None)) in ("import_module", "__import__")):
            names = [node.args[0].value]
        for name in names:
            if (any(name == p or name.startswith(p + ".") for p in ORACLE_MUST_NOT_IMPORT)
                    or name.split(".")[0] in ORACLE_HELPERS):
                bad.append(f"line {node.lineno}: {name}")
                break
    return bad


def test_oracle_is_independent_of_synth() -> None:
    """tests/oracle.py, the tests' reference, imports nothing of synth.model/certify/optimize."""
    bad = _oracle_violations(ORACLE.read_text(encoding="utf-8"))
    assert not bad, "tests/oracle.py must be written from docs/theory.md, not from synth:\n  " + "\n  ".join(bad)


@pytest.mark.parametrize("source, found", [
    ("import numpy as np\nfrom scipy.optimize import brentq\nimport synth.units\n", False),
    ("from synth.model.twoport import TwoPort\n", True),
    ("import synth.certify.checker as c\n", True),
    ("from synth import optimize\n", True),
    ("def f():\n    from synth.certify import sampled\n", True),
    ("import importlib\nimportlib.import_module('synth.model.controller')\n", True),
    ("from helpers import build\n", True),
])
def test_oracle_import_check(source: str, found: bool) -> None:
    """The oracle check finds forbidden imports wherever they are, and passes plain ones."""
    assert bool(_oracle_violations(source)) is found
