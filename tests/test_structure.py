"""The house rules, checked on the source: no import cycle in ``camtrack/`` or ``app/``
(function-local imports included), no module over 600 lines, no function over 100 lines or
with more than 16 parameters, no private name imported from another module."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("camtrack", "app")
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 100
MAX_PARAMETERS = 16


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _rel(path: Path) -> str:
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return str(path)


MODULES = _modules()
TREES = {name: ast.parse(path.read_text(encoding="utf-8"), filename=str(path)) for name, path in MODULES.items()}


def _resolve(module: str, node: ast.ImportFrom) -> str:
    """The absolute module an ``from ... import`` names."""
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not MODULES[module].name == "__init__.py":
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(module: str) -> list[tuple[str, str | None, int]]:
    """(imported module, imported name or None, line) for every import in ``module``, at any depth."""
    out = []
    for node in ast.walk(TREES[module]):
        if isinstance(node, ast.Import):
            out += [(a.name, None, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, node)
            for a in node.names:
                sub = f"{target}.{a.name}"
                out.append((sub, None, node.lineno) if sub in MODULES else (target, a.name, node.lineno))
    return out


def _type_checking_lines(module: str) -> set[int]:
    """Lines of imports under ``if TYPE_CHECKING:`` (not run, so not part of a cycle)."""
    lines = set()
    for node in ast.walk(TREES[module]):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            for sub in ast.walk(node):
                if isinstance(sub, (ast.Import, ast.ImportFrom)):
                    lines.add(sub.lineno)
    return lines


def _graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for m in MODULES:
        skip = _type_checking_lines(m)
        for target, _, line in _imports(m):
            if line in skip:
                continue
            # importing a.b.c runs a and a.b first: depend on the deepest module of ours it names
            parts = target.split(".")
            for n in range(len(parts), 0, -1):
                cand = ".".join(parts[:n])
                if cand in MODULES:
                    if cand != m:
                        graph[m].add(cand)
                    break
    return graph


def test_no_import_cycle():
    graph = _graph()
    # a package's __init__ re-exporting its own submodules is not a cycle worth naming;
    # drop edges from a submodule up to its own package's __init__ only if that __init__
    # does not (transitively) need the submodule -- i.e. keep every edge and look for SCCs.
    index, low, stack, on, sccs = {}, {}, [], set(), []
    counter = [0]

    def strong(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                strong(w)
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
                sccs.append(sorted(comp))

    for v in graph:
        if v not in index:
            strong(v)
    assert not sccs, f"import cycles: {sccs}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_size(module):
    n = len(MODULES[module].read_text(encoding="utf-8").splitlines())
    assert n <= MAX_MODULE_LINES, f"{_rel(MODULES[module])} has {n} lines"


def test_function_sizes_and_parameters():
    bad = []
    for module, tree in TREES.items():
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                a = node.args
                n_params = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + bool(a.vararg) + bool(a.kwarg)
                if a.args and a.args[0].arg in ("self", "cls"):
                    n_params -= 1
                lines = node.end_lineno - node.lineno + 1
                where = f"{_rel(MODULES[module])}:{node.lineno} {node.name}"
                if n_params > MAX_PARAMETERS:
                    bad.append(f"{where}: {n_params} parameters")
                if lines > MAX_FUNCTION_LINES:
                    bad.append(f"{where}: {lines} lines")
    assert not bad, "\n".join(bad)


def test_no_private_name_imported_across_modules():
    bad = []
    for module in MODULES:
        for target, name, line in _imports(module):
            if name is None or not name.startswith("_") or name.startswith("__"):
                continue
            if target.split(".")[0] in PACKAGES:
                bad.append(f"{_rel(MODULES[module])}:{line} imports {name} from {target}")
    assert not bad, "\n".join(bad)


def test_the_checks_see_a_cycle_and_a_private_import(tmp_path, monkeypatch):
    """The rules above can fail: a two-module cycle and a private import are both caught."""
    fake = {"camtrack.x": tmp_path / "x.py", "camtrack.y": tmp_path / "y.py"}
    fake["camtrack.x"].write_text("from camtrack.y import _hidden\n")
    fake["camtrack.y"].write_text("def f():\n    from camtrack.x import g\n")
    monkeypatch.setattr(__import__(__name__), "MODULES", {**fake})
    monkeypatch.setitem(TREES, "camtrack.x", ast.parse(fake["camtrack.x"].read_text()))
    monkeypatch.setitem(TREES, "camtrack.y", ast.parse(fake["camtrack.y"].read_text()))
    for m in list(TREES):
        if m not in fake:
            monkeypatch.delitem(TREES, m)
    graph = _graph()
    assert graph["camtrack.x"] == {"camtrack.y"} and graph["camtrack.y"] == {"camtrack.x"}
    with pytest.raises(AssertionError, match="import cycles"):
        test_no_import_cycle()
    with pytest.raises(AssertionError, match="imports _hidden"):
        test_no_private_name_imported_across_modules()
