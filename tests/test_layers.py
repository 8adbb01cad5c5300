"""The layering of the package, read from the imports of its source files.

Layers, bottom to top (the table of :mod:`pgr`): a module imports only modules of its own layer or of
the layers below. In particular the numerics (every layer below ``config``) never import the
configuration, I/O, plotting, the reproduction or the CLI, and nothing outside the CLI imports it.
Imports inside functions count as imports. The package graph has no cycles.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "pgr"

LAYERS = [
    ("errors", "params", "_backend", "limits", "native"),
    ("geometry", "models"),
    ("laws",),
    ("analysis",),
    ("hybrid",),
    ("estimation",),
    ("engines", "baselines"),
    ("batch",),
    ("mission",),
    ("config",),
    ("io",),
    ("plotting",),
    ("reproduction",),
    ("cli", "__main__"),
]
LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}
EDGE = ("config", "io", "plotting", "reproduction", "cli", "__main__")

#: the one upward import: the convenience constructor that reads a scenario file
ALLOWED = {("hybrid.regulator", "config.scenario"): "Regulator.from_scenario reads a scenario file"}


def module_name(path: Path, root: Path = SRC) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = [p for p in rel.parts if p != "__init__"]
    return ".".join(parts)


def imports_of(path: Path, root: Path = SRC) -> set[str]:
    """The pgr modules a file imports (relative to the package, e.g. ``hybrid.rules``), anywhere in it."""
    mod = module_name(path, root)
    is_pkg = path.name == "__init__.py"
    here = mod.split(".") if mod else []
    pkg = here if is_pkg else here[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - (node.level - 1)] if node.level > 1 else pkg
                target = ".".join(base + ([node.module] if node.module else []))
            elif (node.module or "").startswith("pgr"):
                target = node.module[4:] if node.module != "pgr" else ""
            else:
                continue
            names = [a.name for a in node.names]
            subs = [f"{target}.{n}" if target else n for n in names]
            hit = [
                s
                for s in subs
                if (root / s.replace(".", "/")).with_suffix(".py").exists()
                or (root / s.replace(".", "/") / "__init__.py").exists()
            ]
            out.update(hit or [target])
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("pgr."):
                    out.add(a.name[4:])
    out.discard(mod)
    return out


def graph(root: Path = SRC) -> dict[str, set[str]]:
    return {module_name(p, root): imports_of(p, root) for p in root.rglob("*.py")}


def top(mod: str) -> str:
    return mod.split(".")[0] if mod else ""


def test_every_subpackage_has_a_layer():
    tops = {top(m) for m in graph()} - {""}
    assert tops <= set(LAYER), f"no layer for {sorted(tops - set(LAYER))}: add it to the table in pgr/__init__.py"


def upward_imports(g: dict[str, set[str]]) -> list[str]:
    bad = []
    for mod, deps in g.items():
        if not mod:  # pgr/__init__.py: the public API, checked below
            continue
        for dep in deps:
            if dep == "" or (mod, dep) in ALLOWED:
                continue
            if LAYER[top(dep)] > LAYER[top(mod)]:
                bad.append(f"{mod} -> {dep}")
    return sorted(bad)


def test_no_module_imports_a_layer_above_its_own():
    bad = upward_imports(graph())
    assert not bad, "imports of a higher layer:\n" + "\n".join(bad)


def test_the_numerics_never_import_the_edge():
    bad = []
    for mod, deps in graph().items():
        if top(mod) in EDGE or not mod:
            continue
        for dep in deps:
            if top(dep) in EDGE and (mod, dep) not in ALLOWED:
                bad.append(f"{mod} -> {dep}")
        assert "" not in deps or top(mod) in EDGE, f"{mod} imports the package root"
    assert not bad, "\n".join(bad)


def test_nothing_imports_the_cli_and_the_root_imports_only_the_core():
    g = graph()
    assert not [m for m, deps in g.items() if top(m) not in ("cli", "__main__") and any(top(d) == "cli" for d in deps)]
    assert not [d for d in g[""] if top(d) in EDGE + ("estimation", "batch", "mission")]


def test_the_package_graph_has_no_cycles():
    g = graph()
    edges = {(top(m), top(d)) for m, deps in g.items() for d in deps if m and d and top(m) != top(d)}
    edges -= {(top(a), top(b)) for a, b in ALLOWED}
    nodes = {a for a, _ in edges} | {b for _, b in edges}
    state: dict[str, int] = {}

    def visit(n, path):
        state[n] = 1
        for a, b in edges:
            if a == n:
                if state.get(b) == 1:
                    raise AssertionError(" -> ".join(path + [n, b]))
                if b not in state:
                    visit(b, path + [n])
        state[n] = 2

    for n in sorted(nodes):
        if n not in state:
            visit(n, [])


def test_the_layer_test_can_fail(tmp_path):
    """A core module that imports the CLI is caught (in a copy of the package)."""
    import shutil

    root = tmp_path / "pgr"
    shutil.copytree(SRC, root, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    (root / "hybrid" / "_probe.py").write_text("def f():\n    from ..cli import main\n")
    assert "hybrid._probe -> cli" in upward_imports(graph(root))
    assert not upward_imports(graph())
