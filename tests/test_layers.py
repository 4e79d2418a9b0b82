"""The layering rule of docs/architecture.md: the CLI parses and prints, the library computes.

No module of the library (everything under railquake_cli/ outside railquake_cli/cli/, except the
``python -m railquake_cli`` entry point) imports the CLI layer or click, at the top or inside a
function.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "railquake_cli"
ALLOWED = {PACKAGE / "__main__.py"}
FORBIDDEN = ("railquake_cli.cli", "click")


def _forbidden(name: str) -> bool:
    return any(name == f or name.startswith(f + ".") for f in FORBIDDEN)


def _imported(tree: ast.AST, module: str) -> list[tuple[int, str]]:
    """(line, module) of every import in ``tree`` (relative imports resolved from ``module``)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = module.split(".")[: -node.level]
                base = ".".join(parent + ([base] if base else []))
            out.append((node.lineno, base))
            out += [(node.lineno, f"{base}.{alias.name}") for alias in node.names]
    return out


def _library_modules() -> list[Path]:
    return sorted(
        p for p in PACKAGE.rglob("*.py") if p not in ALLOWED and (PACKAGE / "cli") not in p.parents
    )


def test_library_does_not_import_the_cli_or_click():
    offenders = []
    for path in _library_modules():
        rel = path.relative_to(PACKAGE.parent)
        module = ".".join(rel.with_suffix("").parts)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for line, name in _imported(tree, module):
            if _forbidden(name):
                offenders.append(f"{rel}:{line} imports {name}")
    assert not offenders, "the library imports the CLI layer:\n" + "\n".join(sorted(set(offenders)))


def test_layer_check_sees_the_library():
    modules = {p.relative_to(PACKAGE).as_posix() for p in _library_modules()}
    assert {"report/build.py", "reduce/documents.py", "errors.py"} <= modules
    assert not any(m.startswith("cli/") for m in modules) and "__main__.py" not in modules


def test_layer_check_catches_imports():
    code = (
        "import click\n"
        "def f():\n"
        "    from railquake_cli.cli.output import warn\n"
        "    from ..cli import results_cmd\n"
        "    import railquake_cli.clinic\n"
    )
    found = [n for _, n in _imported(ast.parse(code), "railquake_cli.report.build")]
    bad = sorted({n for n in found if _forbidden(n)})
    assert bad == [
        "click",
        "railquake_cli.cli",
        "railquake_cli.cli.output",
        "railquake_cli.cli.output.warn",
        "railquake_cli.cli.results_cmd",
    ]
