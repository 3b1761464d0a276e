"""The shape of the Python package.

- No import circles among vibrobox's modules, not even lazy ones: every ``import`` in a module
  counts, at module level or inside a function, except those under ``if TYPE_CHECKING:``
  (they never run). A circle means two modules that cannot be understood, or changed, apart.
- The reproduction's derived tables and claims can be checked without matplotlib: importing
  them (and the runner) leaves matplotlib unloaded.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import vibrobox

PACKAGE = Path(vibrobox.__file__).parent


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST, module: str, is_package: bool,
             known: set[str] | frozenset[str] = frozenset()) -> set[str]:
    """Every module name imported anywhere in ``tree``, ``TYPE_CHECKING`` blocks left out.

    ``from P import m`` where ``P.m`` is one of the ``known`` modules imports ``P.m``; ``from P
    import name`` of anything else imports ``P``."""
    found: set[str] = set()
    package = module if is_package else module.rpartition(".")[0]

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                # `from vibrobox import sweep` imports the module vibrobox.sweep.
                found.add(sub if sub in known else target)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def import_graph() -> dict[str, set[str]]:
    """Module -> the vibrobox modules it imports."""
    modules = _modules()
    # The compiled engine is a module too (a leaf: it imports nothing of vibrobox).
    compiled = {f"vibrobox.{p.name.split('.')[0]}" for p in PACKAGE.iterdir()
                if p.suffix in (".so", ".pyd")} | {"vibrobox._core"}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        targets = _imports(tree, name, path.name == "__init__.py", set(modules) | compiled)
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    stack: list[str] = []

    def walk(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                cycle = walk(nxt)
                if cycle:
                    return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            cycle = walk(node)
            if cycle:
                return cycle
    return None


def test_the_graph_sees_every_kind_of_import() -> None:
    """The parser itself: function-level and relative imports count, TYPE_CHECKING ones not."""
    source = (
        "from typing import TYPE_CHECKING\n"
        "import vibrobox.config\n"
        "from vibrobox import sweep\n"
        "from . import result\n"
        "if TYPE_CHECKING:\n"
        "    from vibrobox.simulation import Simulation\n"
        "def f():\n"
        "    from vibrobox.io.writers import write_result\n"
    )
    found = _imports(ast.parse(source), "vibrobox.cli.run", is_package=False,
                     known={"vibrobox.sweep", "vibrobox.cli.result"})
    assert {"vibrobox.config", "vibrobox.sweep", "vibrobox.cli.result",
            "vibrobox.io.writers"} <= found
    assert "vibrobox.simulation" not in found
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_circles() -> None:
    graph = import_graph()
    assert len(graph) > 30  # every module of the package was found
    cycle = _find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle or [])


def test_claims_and_tables_load_without_matplotlib() -> None:
    targets = ("fig1", "fig2", "fig3", "fig4", "convergence", "tc", "gap", "rough", "width",
               "gamma")
    code = (
        "import sys\n"
        "import vibrobox.reproduction\n"
        + "".join(f"import vibrobox.reproduction.{t}\n" for t in targets)
        + "import vibrobox.reproduction.context, vibrobox.reproduction.plotting\n"
        "import vibrobox.cli\n"
        "loaded = sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib')\n"
        "assert not loaded, loaded\n"
        "from vibrobox.reproduction.fig1 import claims, tables\n"
        "print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def test_every_target_has_tables_claims_and_draw() -> None:
    from vibrobox.reproduction import TARGET_NAMES, TARGETS

    assert set(TARGETS) == set(TARGET_NAMES)
    for name, module in TARGETS.items():
        for function in ("tables", "claims", "draw"):
            assert callable(getattr(module, function, None)), f"{name}.{function}"
