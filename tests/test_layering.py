"""The architecture as the imports say it: every import runs downward, no cycles.

Layers of ``bottomfollow`` (lowest first). A module may import the layers below
its own and modules of its own layer, and the module graph has no cycle. This
is read from the source (the ``import`` statements, also those inside
functions), so it holds for every code path, not only the ones the tests run.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Folder of each subpackage in the repository (package-dir of pyproject.toml).
FOLDERS = {"bottomfollow": ROOT / "bottomfollow", "bottomfollow.designer": ROOT / "designer",
           "bottomfollow.codegen": ROOT / "codegen", "bottomfollow.examples": ROOT / "examples"}

#: Layers, lowest first.
LAYERS = [
    ["bottomfollow", "bottomfollow.examples"],
    ["bottomfollow.codegen"],
    ["bottomfollow.designer.config", "bottomfollow.designer.instruments"],
    ["bottomfollow.designer.model"],
    ["bottomfollow.designer.regulator"],
    ["bottomfollow.designer.design", "bottomfollow.designer.seabed"],
    ["bottomfollow.designer.controller"],
    ["bottomfollow.designer.sim"],
    ["bottomfollow.designer.tune"],
    ["bottomfollow.designer.report"],
    ["bottomfollow.designer.cli", "bottomfollow.__main__"],
]


def _modules() -> dict[str, Path]:
    out = {}
    for pkg, folder in FOLDERS.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            out[".".join([pkg, *parts])] = path
    return out


def _layer(module: str) -> int:
    best, rank = -1, -1
    for i, names in enumerate(LAYERS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and len(name) > best:
                best, rank = len(name), i
    assert rank >= 0, f"{module} is in no layer"
    return rank


def _imports(path: Path, module: str) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            base = node.module
            if node.level:
                pkg = module.split(".")[: -node.level] if path.name != "__init__.py" else \
                    module.split(".")[: len(module.split(".")) - node.level + 1]
                base = ".".join([*pkg, node.module])
            out.add(base)
            out |= {f"{base}.{a.name}" for a in node.names}
    return {m for m in out if m == "bottomfollow" or m.startswith("bottomfollow.")}


def test_imports_run_downward() -> None:
    mods = _modules()
    bad = []
    for mod, path in mods.items():
        for dep in _imports(path, mod):
            if dep not in mods and dep.rsplit(".", 1)[0] in mods:
                dep = dep.rsplit(".", 1)[0]  # from package import name
            if dep not in mods:
                continue
            if _layer(dep) > _layer(mod):
                bad.append(f"{mod} -> {dep}")
    assert not bad, "imports that run upward:\n" + "\n".join(sorted(bad))


def test_no_import_cycles() -> None:
    mods = _modules()
    graph: dict[str, set[str]] = {}
    for mod, path in mods.items():
        deps = set()
        for dep in _imports(path, mod):
            if dep not in mods and dep.rsplit(".", 1)[0] in mods:
                dep = dep.rsplit(".", 1)[0]
            # a package's __init__ re-exporting its modules is not a cycle
            if dep in mods and dep != mod and not mod.startswith(dep + "."):
                deps.add(dep)
        graph[mod] = deps
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                cycle = stack[stack.index(m):] + [m]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if m not in state:
                visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n)


def test_no_dynamic_imports_and_no_c_in_python() -> None:
    """No importlib/__import__ in the package; C lives in .c/.h files and templates."""
    for mod, path in _modules().items():
        text = path.read_text(encoding="utf-8")
        assert "import_module" not in text and "__import__" not in text, mod
        assert "#include" not in text, mod
