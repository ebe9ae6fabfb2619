"""The house's layout holds: every module imports only its own stage and the stages below it
(docs/architecture.md), no two modules import each other round a circle, and no module is over
500 lines."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "src" / "mocapclass"
# Bottom first; the stages of one floor may not import each other.
FLOORS = [("", "errors", "parameters", "_faces"), ("kernels",), ("body",), ("io",), ("recognition",),
          ("store", "outputs"), ("library",), ("api",), ("cli",), ("__main__",)]


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The package's modules ``name`` imports (relative or absolute, at any depth of the code)."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
            elif node.module and node.module.split(".")[0] == "mocapclass":
                base = []
            else:
                continue
            module = ".".join(base + ([m for m in (node.module or "").split(".") if m] if node.level else
                                      node.module.split(".")[1:]))
            for alias in node.names:
                candidate = f"{module}.{alias.name}" if module else alias.name
                found.add(candidate if candidate in known else module)
    return found & known


def _floor(module: str) -> tuple[int, str]:
    head = module.split(".")[0]
    for level, names in enumerate(FLOORS):
        if head in names:
            return level, head
    raise AssertionError(f"{module}: on no floor of docs/architecture.md")


def test_every_import_runs_down_and_none_round_a_circle():
    modules = _modules()
    graph = {name: _imports(name, path, set(modules)) - {name} for name, path in modules.items()}
    for name, targets in graph.items():
        level, head = _floor(name)
        for target in targets:
            target_level, target_head = _floor(target)
            assert target_level < level or target_head == head or target_head in ("",), \
                f"{name} imports {target}: up or across a floor"
    seen, done = set(), set()

    def visit(node, trail):
        if node in done:
            return
        assert node not in seen, f"a circle: {' -> '.join(trail + [node])}"
        seen.add(node)
        for target in sorted(graph[node]):
            visit(target, trail + [node])
        done.add(node)

    for name in sorted(graph):
        visit(name, [])


def test_no_module_is_over_500_lines():
    long = {name: n for name, path in _modules().items() if (n := len(path.read_text().splitlines())) > 500}
    assert not long, long
