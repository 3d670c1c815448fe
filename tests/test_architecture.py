"""The layers of docs/architecture.md, enforced: every import of an alcpso module, at module level or
inside a function, points to the same layer or a lower one, and no two modules import each other
through any chain (no cycles)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "alcpso"

# Bottom to top: the folders of each layer. A module's layer is the layer of its top folder under alcpso/.
LAYERS = (
    ("base", ("base",)),
    ("schema", ("schema",)),
    ("models", ("models",)),
    ("task", ("task",)),
    ("solvers", ("solvers",)),
    ("services", ("study", "pareto", "report", "recording", "peers")),
    ("interface", ("cli", "reproduce", "ros")),
)
LOOSE = ("", "__main__")    # alcpso/__init__.py and python -m alcpso: the public face, in the interface layer
MAX_LINES = 400


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer_of(name: str) -> int:
    if name in LOOSE:
        return len(LAYERS) - 1
    folder = name.split(".")[0]
    for rank, (_, folders) in enumerate(LAYERS):
        if folder in folders:
            return rank
    raise AssertionError(f"alcpso.{name} is in no layer's folder of tests/test_architecture.py "
                         "(and docs/architecture.md)")


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The alcpso modules ``name`` imports, anywhere in its file (resolved to modules that exist)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".") if package else []
                base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                target = ".".join(base + ([node.module] if node.module else []))
            elif node.module and (node.module == "alcpso" or node.module.startswith("alcpso.")):
                target = node.module[len("alcpso."):] if node.module != "alcpso" else ""
            else:
                continue
            candidates = [f"{target}.{a.name}".strip(".") for a in node.names] + [target]
        elif isinstance(node, ast.Import):
            candidates = [a.name[len("alcpso."):] for a in node.names if a.name.startswith("alcpso.")]
        else:
            continue
        for c in candidates:
            if c in known:
                found.add(c)
                break
    found.discard(name)
    return found


GRAPH = {name: imports(name, path, set(modules())) for name, path in modules().items()}


@pytest.mark.parametrize("name", sorted(GRAPH))
def test_imports_point_down(name):
    up = [t for t in GRAPH[name] if layer_of(t) > layer_of(name)]
    assert not up, (f"alcpso.{name} ({LAYERS[layer_of(name)][0]}) imports a higher layer: "
                    + ", ".join(f"alcpso.{t} ({LAYERS[layer_of(t)][0]})" for t in sorted(up)))


def test_no_import_cycles():
    # a package's __init__ that imports its own submodules is not a cycle; anything else that comes back is
    graph = {n: {t for t in ts if not (n and t.startswith(n + ".") and modules()[n].name == "__init__.py")}
             for n, ts in GRAPH.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> None:
        state[n] = 1
        stack.append(n)
        for t in sorted(graph[n]):
            if state.get(t) == 1:
                cycle = stack[stack.index(t):] + [t]
                raise AssertionError("import cycle: " + " -> ".join(f"alcpso.{c}" for c in cycle))
            if t not in state:
                visit(t)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n)


def test_every_module_sits_in_a_layer_folder():
    loose = [n for n in modules() if "." not in n and n not in LOOSE and not modules()[n].name == "__init__.py"]
    assert not loose, f"modules at alcpso/'s top, in no layer's folder: {loose}"
    for name in modules():
        layer_of(name)


@pytest.mark.parametrize("name", sorted(modules()))
def test_modules_stay_short(name):
    lines = len(modules()[name].read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_LINES, f"alcpso.{name} has {lines} lines (at most {MAX_LINES}): split it by job"
