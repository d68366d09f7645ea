"""The package layout is the architecture: imports point only down the layers of
docs/design.md §2, and there is no import cycle."""

import ast
import functools
from pathlib import Path

import ncf

ROOT = Path(ncf.__file__).parent
LAYERS = [
    {"errors", "config", "cache"},
    {"geometry"},
    {"bop"},
    {"render"},
    {"synth"},
    {"models"},
    {"datasets"},
    {"runs"},
    {"inference"},
    {"eval"},
    {"methods"},
    {"training"},
    {"viz"},
    {"app"},
]
LEVEL = {name: level for level, names in enumerate(LAYERS) for name in names}


def package_of(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "ncf" and len(parts) > 1 else None


def imports(path: Path) -> set[str]:
    """The ncf modules a file imports (``from ncf.bop import images`` imports ncf.bop.images;
    ``from ncf.bop import BopDataset`` imports ncf.bop)."""
    known = set(modules())
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if sub in known else node.module)
        elif isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
    return {m for m in found if m.startswith("ncf")}


@functools.cache
def modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        relative = path.relative_to(ROOT.parent).with_suffix("")
        name = ".".join(relative.parts).removesuffix(".__init__")
        out[name] = path
    return out


def test_imports_point_only_down_the_layers():
    upward = []
    for name, path in modules().items():
        own = package_of(name)
        if own is None or own == "__main__":
            continue
        for target in imports(path):
            other = package_of(target)
            if other is None or other == own:
                continue
            if LEVEL.get(other, len(LAYERS)) > LEVEL.get(own, -1):
                upward.append(f"{name} imports {target}")
    assert upward == []


def test_there_is_no_import_cycle_between_modules():
    graph = {name: {t for t in imports(path) if t in modules()} for name, path in modules().items()}
    state: dict[str, int] = {}

    def visit(node: str, trail: list[str]) -> list[str] | None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if nxt == node or nxt == "ncf":
                continue
            if state.get(nxt) == 1:
                return [*trail, node, nxt]
            if nxt not in state and (cycle := visit(nxt, [*trail, node])):
                return cycle
        state[node] = 2
        return None

    for name in sorted(graph):
        if name not in state and (cycle := visit(name, [])):
            raise AssertionError(" → ".join(cycle))


def test_only_the_run_module_knows_the_run_folder_files():
    offenders = []
    for name, path in modules().items():
        text = path.read_text(encoding="utf-8")
        names = ('"state.safetensors"', '"weights.safetensors"')
        if name != "ncf.runs.folder" and any(n in text for n in names):
            offenders.append(name)
    assert offenders == []
