"""The package's import graph follows the pipeline (issue 23; CONTRIBUTING.md has the diagram).

Read from the code's own imports (every ``import`` and ``from ... import``, at the top of a module or inside a
function): no module imports a module of a higher layer, no two modules import each other directly or through a
circle, and no module imports another package's private (``_name``) names.
"""
from __future__ import annotations

import ast
from pathlib import Path

import scone_py

PACKAGE = Path(scone_py.__file__).parent

#: the layers, lowest first: text -> property tree -> typed components -> compiled plant, controller and measures ->
#: batched simulation -> optimiser -> analysis -> API -> studies -> command line
LAYERS = ["core", "dsl", "scenario", "model", "devices", "plant", "controllers", "measures", "simulation", "optim",
          "analysis", "api", "studies", "playback", "docs", "cli"]


def modules() -> dict[str, Path]:
    out = {}
    for p in PACKAGE.rglob("*.py"):
        if "_data" in p.parts:
            continue
        parts = p.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


def imports(name: str, path: Path, known: dict[str, Path]) -> list[tuple[str, str | None, int]]:
    """(imported module, imported name or None, line) for each scone_py import of a module."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, None, node.lineno) for a in node.names if a.name.startswith("scone_py")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("scone_py"):
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                out.append((sub, None, node.lineno) if sub in known else (target, a.name, node.lineno))
    return out


def layer(module: str) -> int | None:
    """The layer of a module: its first name below scone_py (scone_py itself, the package's front door, is above
    all)."""
    parts = module.split(".")
    if len(parts) == 1:
        return len(LAYERS)
    return LAYERS.index(parts[1])


def graph() -> dict[str, list[tuple[str, str | None, int]]]:
    known = modules()
    return {name: imports(name, path, known) for name, path in known.items()}


def test_every_module_has_a_layer():
    unknown = sorted(m for m in modules() if "." in m and m.split(".")[1] not in LAYERS)
    assert not unknown, f"modules outside the layers (add them to LAYERS and CONTRIBUTING.md): {unknown}"


def test_no_module_imports_a_higher_layer():
    upward = [f"{m}:{line} imports {t}" for m, edges in graph().items() for t, _, line in edges
              if layer(t) > layer(m)]
    assert not upward, "\n".join(upward)


def test_no_private_names_cross_packages():
    def package(m: str) -> str:
        return ".".join(m.split(".")[:2])

    crossing = [f"{m}:{line} imports {t}.{n}" for m, edges in graph().items() for t, n, line in edges
                if n is not None and n.startswith("_") and not n.startswith("__") and package(t) != package(m)]
    assert not crossing, "\n".join(crossing)


def test_no_import_circles():
    """Tarjan's strongly connected components of the module graph (a package's __init__ counts as a module)."""
    g = {m: sorted({t for t, _, _ in edges if t != m}) for m, edges in graph().items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in g.get(v, []):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(g):
        if v not in index:
            visit(v)
    assert not circles, circles


def test_the_checks_catch_what_they_look_for(tmp_path):
    """The graph reader sees function-local and relative imports (a check that cannot fail checks nothing)."""
    pkg = tmp_path / "scone_py" / "optim"
    pkg.mkdir(parents=True)
    (pkg / "x.py").write_text("def f():\n    from scone_py.cli import main\n    from . import y\n"
                              "    from .y import _private\n")
    (pkg / "y.py").write_text("")
    known = {"scone_py.optim.x": pkg / "x.py", "scone_py.optim.y": pkg / "y.py", "scone_py.cli": Path()}
    edges = imports("scone_py.optim.x", pkg / "x.py", known)
    assert ("scone_py.cli", "main", 2) in edges and layer("scone_py.cli") > layer("scone_py.optim.x")
    assert ("scone_py.optim.y", None, 3) in edges and ("scone_py.optim.y", "_private", 4) in edges


def test_the_command_line_goes_through_the_api():
    """scone_py/cli/ imports the API, the layers above it (studies, playback, docs), its own modules and core's
    errors, file helpers and version; never the pipeline's inner layers."""
    allowed = ("scone_py.api", "scone_py.studies", "scone_py.playback", "scone_py.docs", "scone_py.cli",
               "scone_py.core", "scone_py")
    inner = [f"{m}:{line} imports {t}" for m, edges in graph().items() if m.startswith("scone_py.cli")
             for t, _, line in edges if not any(t == a or t.startswith(a + ".") for a in allowed)]
    assert not inner, "\n".join(inner)


def test_the_runtime_reads_declared_settings_as_typed_fields():
    """Issue 23 item 2: below the scenario layer's declarations, blocks are read through ``Component.settings``
    (typed attributes made from the declaration), not by ``values["..."]`` string lookups."""
    import re

    runtime = ("plant", "controllers", "measures", "simulation", "devices", "optim", "analysis", "studies", "api")
    lookup = re.compile(r"\.values\[|\.values\.get\(|^\s*\w+ = [\w.\[\]]+\.values$", re.M)
    found = [f"{p.relative_to(PACKAGE)}:{text[:m.start()].count(chr(10)) + 1}"
             for p in sorted(PACKAGE.rglob("*.py")) if p.relative_to(PACKAGE).parts[0].removesuffix(".py") in runtime
             for text in [p.read_text()] for m in lookup.finditer(text)]
    assert not found, found
