"""The layering of the package, read from the imports of its source files.

Three tiers, bottom to top: ``pgr.library`` (the numerics), ``pgr.studies`` (what pgr measures with
them) and ``pgr.app`` (files, figures, the report, the CLI); each tier, and each layer inside it
(:data:`LAYERS`), imports only its own layer and the layers below. Imports inside functions count, and so
do imports under ``if TYPE_CHECKING``. Nothing imports the package root (the public face, which may
import any tier), and no pgr module is imported by a name in a string (``importlib``). The packages form
no cycle. There is no exception.

``python tests/test_layers.py`` prints the layer table of ``docs/architecture.md``, generated from
:data:`LAYERS` and the packages' own docstrings; a test holds the two equal.
"""

from __future__ import annotations

import ast
import re
import shutil
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "pgr"
DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"

#: (tier, layer, its packages and modules), bottom to top
LAYERS: list[tuple[str, str, tuple[str, ...]]] = [
    ("library", "foundation", ("library", "library.errors", "library.params", "library.resources", "library.native",
                               "library._backend", "library.results")),
    ("library", "geometry and models", ("library.geometry", "library.models")),
    ("library", "laws", ("library.laws",)),
    ("library", "analysis", ("library.analysis",)),
    ("library", "hybrid core", ("library.hybrid",)),
    ("library", "estimation and datasets", ("library.estimation", "library.datasets")),
    ("library", "simulation", ("library.simulation",)),
    ("studies", "studies", ("studies",)),
    ("app", "configuration", ("app.config",)),
    ("app", "writers", ("app.writers",)),
    ("app", "plotting", ("app.plotting",)),
    ("app", "report", ("app.report",)),
    ("app", "command line", ("app", "app.cli")),
    ("", "public face", ("", "__main__")),
]  # fmt: skip
UNITS = {unit: i for i, (_, _, units) in enumerate(LAYERS) for unit in units}


def module_name(path: Path, root: Path = SRC) -> str:
    rel = path.relative_to(root).with_suffix("")
    return ".".join(p for p in rel.parts if p != "__init__")


def unit_of(mod: str) -> str:
    """The longest entry of :data:`LAYERS` that ``mod`` (``library.hybrid.rules``) lies in."""
    parts = mod.split(".") if mod else []
    for k in range(len(parts), -1, -1):
        head = ".".join(parts[:k])
        if head in UNITS:
            return head
    raise KeyError(mod)


def _is_module(root: Path, dotted: str) -> bool:
    p = root.joinpath(*dotted.split(".")) if dotted else root
    return p.with_suffix(".py").exists() or (p / "__init__.py").exists()


def imports_of(path: Path, root: Path = SRC) -> set[str]:
    """The pgr modules a file imports (relative to the package, e.g. ``library.hybrid.rules``), anywhere in it."""
    mod = module_name(path, root)
    here = mod.split(".") if mod else []
    pkg = here if path.name == "__init__.py" else here[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - (node.level - 1)] if node.level > 1 else pkg
                target = ".".join(base + ([node.module] if node.module else []))
            elif node.module == "pgr" or (node.module or "").startswith("pgr."):
                target = node.module[4:]
            else:
                continue
            subs = [f"{target}.{a.name}" if target else a.name for a in node.names]
            hit = [s for s in subs if _is_module(root, s)]
            out.update(hit or [target])
        elif isinstance(node, ast.Import):
            out.update(a.name[4:] if a.name != "pgr" else "" for a in node.names if a.name.split(".")[0] == "pgr")
    out.discard(mod)
    return out


def graph(root: Path = SRC) -> dict[str, set[str]]:
    return {module_name(p, root): imports_of(p, root) for p in root.rglob("*.py")}


def test_every_module_has_a_layer():
    missing = []
    for m in graph():
        try:
            unit_of(m)
        except KeyError:
            missing.append(m)
    assert not missing, f"no layer for {missing}: add it to LAYERS"


def downward_violations(g: dict[str, set[str]]) -> list[str]:
    """Imports of a higher layer, and imports of the package root."""
    bad = []
    for mod, deps in g.items():
        for dep in deps:
            if dep == "" and mod != "":
                bad.append(f"{mod} -> pgr (the root: nothing imports it)")
            elif UNITS[unit_of(dep)] > UNITS[unit_of(mod)]:
                bad.append(f"{mod} -> {dep}")
    return sorted(bad)


def test_every_module_imports_only_its_own_layer_and_those_below():
    bad = downward_violations(graph())
    assert not bad, "imports of a higher layer:\n" + "\n".join(bad)


def test_the_tiers_in_order():
    """The library never reaches a study or the app; the studies never reach the app."""
    tier = {unit: t for t, _, units in LAYERS for unit in units}
    rank = {"library": 0, "studies": 1, "app": 2, "": 3}
    for mod, deps in graph().items():
        for dep in deps:
            assert rank[tier[unit_of(dep)]] <= rank[tier[unit_of(mod)]], f"{mod} -> {dep}"


def cycles(g: dict[str, set[str]], key=lambda m: m) -> list[list[str]]:
    """The cycles of the graph with nodes ``key(module)``."""
    edges: dict[str, set[str]] = {}
    for m, deps in g.items():
        for d in deps:
            a, b = key(m), key(d)
            if a != b:
                edges.setdefault(a, set()).add(b)
    found, state = [], {}

    def visit(n, path):
        state[n] = 1
        for b in sorted(edges.get(n, ())):
            if state.get(b) == 1:
                found.append(path[path.index(b) :] + [b] if b in path else path + [n, b])
            elif b not in state:
                visit(b, path + [b])
        state[n] = 2

    for n in sorted(edges):
        if n not in state:
            visit(n, [n])
    return found


def test_no_cycle_among_packages_or_modules():
    g = graph()
    package = lambda m: m.rsplit(".", 1)[0] if (m and not _is_package(m)) else m  # noqa: E731
    assert not cycles(g, package), cycles(g, package)
    assert not cycles(g), cycles(g)


def _is_package(mod: str) -> bool:
    return (SRC.joinpath(*mod.split(".")) / "__init__.py").exists()


def test_no_pgr_module_is_imported_by_name():
    """``importlib.import_module("pgr....")`` or ``require_extra("pgr....")`` would hide an edge from the graph."""
    bad = []
    for p in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
                name = getattr(node.func, "attr", getattr(node.func, "id", ""))
                arg = node.args[0].value
                if name in ("import_module", "__import__", "require_extra") and str(arg).startswith("pgr"):
                    bad.append(f"{p.relative_to(SRC)}: {name}({arg!r})")
    assert not bad, bad


def test_the_layer_test_can_fail(tmp_path):
    """A hybrid-core module that imports the CLI, a study that imports plotting and a library module that
    imports the root are caught (in a copy of the package)."""
    root = tmp_path / "pgr"
    shutil.copytree(SRC, root, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    (root / "library" / "hybrid" / "_probe.py").write_text("def f():\n    from pgr.app.cli import main\n")
    (root / "studies" / "_probe.py").write_text("from ..app.plotting import save\n")
    (root / "library" / "_probe.py").write_text("import pgr\n")
    bad = downward_violations(graph(root))
    assert "library.hybrid._probe -> app.cli" in bad
    assert "studies._probe -> app.plotting" in bad
    assert "library._probe -> pgr (the root: nothing imports it)" in bad
    assert not downward_violations(graph())
    (root / "library" / "models.py").write_text((SRC / "library" / "models.py").read_text() + "\nfrom . import laws\n")
    assert cycles(graph(root))


# -- the table of docs/architecture.md ------------------------------------------------------------------------------


def _summary(unit: str) -> str:
    """The first sentence of a package's (or module's) docstring, on one line."""
    p = SRC.joinpath(*unit.split(".")) if unit else SRC
    p = p / "__init__.py" if p.is_dir() else p.with_suffix(".py")
    doc = ast.get_docstring(ast.parse(p.read_text())) or ""
    first = " ".join(doc.split("\n\n")[0].split())
    first = re.sub(r":(?:mod|class|func|data):`~?\.?([^`]+)`", r"`\1`", first).replace("``", "`")
    return first.split(". ")[0].rstrip(".") if first else ""


def layer_table() -> str:
    """The layer table, bottom to top, as Markdown: tier, layer, the packages and what each holds."""
    rows = ["| tier | layer | package | what it holds |", "|---|---|---|---|"]
    for tier, layer, units in LAYERS:
        for unit in units:
            if unit in ("library", "app", "__main__"):
                continue
            name = f"`pgr.{unit}`" if unit else "`pgr`"
            rows.append(f"| {tier or 'top'} | {layer} | {name} | {_summary(unit)} |")
    return "\n".join(rows)


def test_the_architecture_doc_holds_the_enforced_table():
    assert layer_table() in DOC.read_text(), "docs/architecture.md: paste the output of python tests/test_layers.py"


if __name__ == "__main__":
    sys.stdout.write(layer_table() + "\n")
