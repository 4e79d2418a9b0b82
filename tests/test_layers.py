"""The layer order of docs/architecture.md (DESIGN.md §5), checked on the code's imports.

Each layer of the library imports only the layers below it, at the top of a module or inside a
function:

    cli  →  report, bench  →  study  →  reduce  →  results  →  model, measures, records  →  files
         →  errors

(``files.py`` writes every output file beside its target and renames it into place; ``errors.py``
and the package's ``__init__`` — ``G_MPS2``, ``__version__`` — are the bottom;
layers on one tier do not import each other; ``__main__.py`` is the entry point above the CLI.)
Besides: click only in the CLI; matplotlib only inside functions (lazily); no name starting with
an underscore imported from another file of the package; the library never imports the research
beside it (``research/``), and the research imports only the library's public names.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "railquake_cli"
RESEARCH = ROOT / "research"

TIER = {
    "cli": 7,
    "report": 6,
    "bench": 6,
    "study": 5,
    "reduce": 4,
    "results": 3,
    "model": 2,
    "measures": 2,
    "records": 2,
    "files": 1,  # files.py: writing a file beside its target and renaming it into place
    "errors": 0,
    "": 0,  # railquake_cli/__init__.py: G_MPS2, __version__
}
ENTRY = {"__main__"}


def _imports(tree: ast.AST, module: str) -> list[tuple[int, str, bool]]:
    """(line, module, at top level) of every import in ``tree``; relative imports resolved from
    ``module``; ``from a import b`` gives ``a`` and ``a.b``."""
    top = {id(n) for n in getattr(tree, "body", [])}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name, id(node) in top) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = module.split(".")[: -node.level]
                base = ".".join(parent + ([base] if base else []))
            out.append((node.lineno, base, id(node) in top))
            out += [(node.lineno, f"{base}.{a.name}", id(node) in top) for a in node.names]
    return out


def _modules(root: Path) -> list[tuple[Path, str]]:
    return [
        (p, ".".join(p.relative_to(root.parent).with_suffix("").parts))
        for p in sorted(root.rglob("*.py"))
    ]


def layer_of(module: str) -> str | None:
    """The layer of a module name under railquake_cli (None: not the package's)."""
    parts = module.split(".")
    if parts[0] != "railquake_cli":
        return None
    return "" if len(parts) == 1 or parts[1] == "__init__" else parts[1]


def layer_offences(module: str, imported: str) -> str | None:
    """Why ``module`` may not import ``imported`` (None when it may)."""
    a, b = layer_of(module), layer_of(imported)
    if a is None or b is None or a in ENTRY:
        return None
    if b in ENTRY:
        return "imports the entry point"
    if b not in TIER:
        # a name imported from the package's __init__ (``from railquake_cli import G_MPS2``)
        if imported.count(".") == 1 and b not in TIER:
            return None
        return f"imports {imported}, a layer not in the order"
    if a == b:
        return None
    if TIER[b] >= TIER[a]:
        return f"({a}) imports {imported} ({b}): a layer imports only those below it"
    return None


def _parse(path: Path) -> ast.AST:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def test_every_layer_imports_only_those_below_it():
    offenders = []
    for path, module in _modules(PACKAGE):
        tree = _parse(path)
        for line, name, _ in _imports(tree, module):
            why = layer_offences(module, name)
            if why:
                offenders.append(f"{path.relative_to(ROOT)}:{line} {why}")
    assert not offenders, "layer order broken:\n" + "\n".join(sorted(set(offenders)))


def test_click_only_in_the_cli_and_matplotlib_only_lazily():
    offenders = []
    for path, module in _modules(PACKAGE):
        layer = layer_of(module)
        for line, name, top in _imports(_parse(path), module):
            head = name.split(".")[0]
            if head == "click" and layer not in ("cli", "__main__"):
                offenders.append(f"{path.relative_to(ROOT)}:{line} imports click")
            if head == "matplotlib" and top:
                offenders.append(f"{path.relative_to(ROOT)}:{line} imports matplotlib at the top")
    assert not offenders, "\n".join(offenders)


def _private_imports(root: Path) -> list[str]:
    """``from railquake_cli.x import _y`` (or research's) where _y lives in another file."""
    out = []
    for path, _ in _modules(root):
        for node in ast.walk(_parse(path)):
            if not isinstance(node, ast.ImportFrom) or node.level:
                continue
            src = node.module or ""
            if src.split(".")[0] not in ("railquake_cli", "research"):
                continue
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    out.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {src}.{alias.name}")
    return out


def test_no_private_name_crosses_a_file():
    assert not _private_imports(PACKAGE), "\n".join(_private_imports(PACKAGE))


def test_the_library_never_imports_the_research_or_the_scripts():
    offenders = []
    for path, module in _modules(PACKAGE):
        for line, name, _ in _imports(_parse(path), module):
            if name.split(".")[0] in ("research", "benchmarks", "scripts", "tests"):
                offenders.append(f"{path.relative_to(ROOT)}:{line} imports {name}")
    assert not offenders, "\n".join(offenders)


@pytest.mark.skipif(not RESEARCH.is_dir(), reason="no research/ folder")
def test_the_research_uses_public_names_only():
    offenders = _private_imports(RESEARCH)
    for path, module in _modules(RESEARCH) + [
        (p, p.stem) for p in sorted((ROOT / "scripts").glob("*.py"))
    ]:
        for line, name, _ in _imports(_parse(path), module):
            if any(part.startswith("_") and not part.startswith("__") for part in name.split(".")):
                if name.split(".")[0] == "railquake_cli":
                    offenders.append(f"{path.relative_to(ROOT)}:{line} imports {name}")
    assert not offenders, "\n".join(sorted(set(offenders)))


def test_the_order_check_catches_what_it_should():
    code = (
        "import click\n"
        "from railquake_cli.results import read_results\n"
        "def f():\n"
        "    from railquake_cli.cli.output import warn\n"
        "    from ..study import engine\n"
        "    from railquake_cli.model.run import prepare_case\n"
        "    from railquake_cli import G_MPS2\n"
    )
    found = [n for _, n, _ in _imports(ast.parse(code), "railquake_cli.reduce.cov")]
    bad = sorted({n for n in found if layer_offences("railquake_cli.reduce.cov", n)})
    assert bad == [
        "railquake_cli.cli.output",
        "railquake_cli.cli.output.warn",
        "railquake_cli.study",
        "railquake_cli.study.engine",
    ]
    # side by side: the model does not import the measures; the results do not import reduce
    assert layer_offences("railquake_cli.model.run", "railquake_cli.measures.spectrum")
    assert layer_offences("railquake_cli.results.reader", "railquake_cli.reduce.cov")
    assert layer_offences("railquake_cli.report.build", "railquake_cli.bench")
    assert not layer_offences("railquake_cli.cli.main", "railquake_cli.report.documents")
    tops = [t for _, n, t in _imports(ast.parse(code), "x") if n == "click"]
    assert tops == [True]


def test_the_check_sees_every_layer():
    layers = {layer_of(m) for _, m in _modules(PACKAGE)}
    assert set(TIER) | ENTRY >= layers, f"modules outside the order: {layers - set(TIER) - ENTRY}"
    assert {"cli", "report", "bench", "study", "reduce", "results", "model"} <= layers


# --- the picture in docs/architecture.md, drawn from the code ---------------------------------

PICTURE_BEGIN = (
    "<!-- layer picture: drawn from the code by `python tests/test_layers.py`; do not edit -->"
)
PICTURE_END = "<!-- end of layer picture -->"


def layer_picture() -> str:
    """The layers top to bottom, each with its modules and the layers it imports (read from the
    code's imports, top level and inside functions)."""
    modules: dict[str, list[str]] = {}
    uses: dict[str, set[str]] = {}
    for path, module in _modules(PACKAGE):
        layer = layer_of(module)
        assert layer is not None
        name = path.relative_to(PACKAGE).as_posix()
        modules.setdefault(layer, []).append(name)
        for _, imported, _ in _imports(_parse(path), module):
            other = layer_of(imported)
            if other is None or other == layer:
                continue
            if other not in TIER and imported.count(".") == 1:
                other = ""  # a name of the package's __init__
            uses.setdefault(layer, set()).add(other if other else "__init__")
    order = sorted(modules, key=lambda la: (-TIER.get(la, 99), la))
    lines = ["```"]
    for layer in order:
        shown = layer if layer else "(package)"
        below = ", ".join(sorted(uses.get(layer, set()), key=lambda la: (-TIER.get(la, 0), la)))
        tier = "entry" if layer in ENTRY else f"tier {TIER[layer]}"
        lines.append(f"{shown:<9} {tier:<7} imports: {below or '-'}")
        names = [m.split("/", 1)[1] if "/" in m else m for m in sorted(modules[layer])]
        row = "  "
        for n in names:
            if len(row) + len(n) + 1 > 100:
                lines.append(row.rstrip())
                row = "  "
            row += n + " "
        lines.append(row.rstrip())
    lines.append("```")
    return "\n".join(lines)


def test_the_picture_in_the_docs_is_drawn_from_the_code():
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    assert PICTURE_BEGIN in doc and PICTURE_END in doc, "docs/architecture.md lost its picture"
    shown = doc.split(PICTURE_BEGIN, 1)[1].split(PICTURE_END, 1)[0].strip()
    assert shown == layer_picture(), (
        "docs/architecture.md's layer picture is stale: python tests/test_layers.py prints it"
    )


if __name__ == "__main__":
    print(layer_picture())
