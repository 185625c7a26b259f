"""The architecture as the imports say it: every import runs downward, no cycles.

Layers of ``bottomfollow`` (lowest first). A module may import the layers below
its own and modules of its own layer, and the module graph has no cycle. This
is read from the source (the ``import`` statements, also those inside
functions), so it holds for every code path, not only the ones the tests run.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Folder of each subpackage in the repository (package-dir of pyproject.toml).
FOLDERS = {"bottomfollow": ROOT / "bottomfollow", "bottomfollow.designer": ROOT / "designer",
           "bottomfollow.codegen": ROOT / "codegen", "bottomfollow.examples": ROOT / "examples"}

#: Layers, lowest first.
LAYERS = [
    ["bottomfollow", "bottomfollow.examples"],
    ["bottomfollow.codegen"],
    ["bottomfollow.designer.cache", "bottomfollow.designer.config",
     "bottomfollow.designer.instruments", "bottomfollow.designer.outdir",
     "bottomfollow.designer.strictjson"],
    ["bottomfollow.designer.model"],
    ["bottomfollow.designer.regulator"],
    ["bottomfollow.designer.design", "bottomfollow.designer.seabed"],
    ["bottomfollow.designer.controller"],
    ["bottomfollow.designer.sim"],
    ["bottomfollow.designer.bound"],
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


@functools.cache
def _parse(path: Path) -> ast.Module:
    """The syntax tree of a file (parsed once: the tests here walk the same files)."""
    return ast.parse(path.read_text(encoding="utf-8"))


@functools.cache
def _imports(path: Path, module: str) -> frozenset[str]:
    tree = _parse(path)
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
    return frozenset(m for m in out if m == "bottomfollow" or m.startswith("bottomfollow."))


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


def _folder_target(path: Path, level: int, module: str | None) -> Path:
    """Where a relative import points when the checkout's root is the package root."""
    base = path.parent
    for _ in range(level - 1):
        base = base.parent
    return base.joinpath(*module.split(".")) if module else base


def test_imports_inside_the_folders_resolve_in_the_checkout() -> None:
    """The folders are the import graph without an install (issue 22).

    Inside ``designer/`` and ``codegen/`` every import of the package is relative,
    and read with the checkout's root as the package (``designer/`` is
    ``bottomfollow.designer``) each one lands on a file or folder of the checkout:
    a tool that follows imports through the tree sees the layering above.
    """
    absolute, dangling = [], []
    for folder in ("designer", "codegen"):
        for path in (ROOT / folder).rglob("*.py"):
            for node in ast.walk(_parse(path)):
                if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and (
                        node.module.startswith(("bottomfollow.designer", "bottomfollow.codegen"))):
                    absolute.append(f"{path.relative_to(ROOT)}:{node.lineno}")
                elif isinstance(node, ast.Import):
                    absolute += [f"{path.relative_to(ROOT)}:{node.lineno}" for a in node.names
                                 if a.name.startswith("bottomfollow.")]
                elif isinstance(node, ast.ImportFrom) and node.level:
                    target = _folder_target(path, node.level, node.module)
                    names = [target / a.name for a in node.names] if not node.module else []
                    found = (target.with_suffix(".py").is_file()
                             or (target / "__init__.py").is_file()
                             or any(n.with_suffix(".py").is_file() or n.is_dir() for n in names))
                    if not found:
                        dangling.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not absolute, "absolute imports of the package inside its folders:\n" + "\n".join(
        absolute)
    assert not dangling, "relative imports that land on no file of the checkout:\n" + "\n".join(
        dangling)


#: Issue 22: no module of the package over this many lines.
MAX_MODULE_LINES = 600


def test_no_module_over_600_lines() -> None:
    too_long = {name: n for name, path in _modules().items()
                if (n := len(path.read_text().splitlines())) > MAX_MODULE_LINES}
    assert not too_long, too_long
