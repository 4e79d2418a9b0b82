"""One output helper for every command: rich table on a terminal, ``--json`` or ``--csv``.

JSON goes to stdout as one document and nothing else goes to stdout; progress, logs and
warnings go to stderr.
"""

from __future__ import annotations

import csv
import io
import json
import sys
from collections.abc import Callable, Sequence
from typing import Any

import click

from railquake_cli.report.documents import jsonable
from railquake_cli.report.tables import Table, format_value

json_option = click.option("--json", "as_json", is_flag=True, help="Print one JSON document.")
csv_option = click.option("--csv", "as_csv", is_flag=True, help="Print the table as CSV.")


def print_json(data: Any) -> None:
    """Write ``data`` as one JSON document on stdout (NaN/inf become null)."""
    click.echo(json.dumps(jsonable(data), indent=2, allow_nan=False))


def print_csv(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([jsonable(v) for v in row])
    click.echo(buf.getvalue(), nl=False)


def print_table(
    header: Sequence[str],
    rows: Sequence[Sequence[Any]],
    title: str | None = None,
    fmt: Callable[[Any], str] | None = None,
) -> None:
    """A readable table on stdout (rich)."""
    from rich.console import Console
    from rich.table import Table

    fmt = fmt or format_value
    table = Table(title=title)
    for name in header:
        table.add_column(str(name), overflow="fold")
    for row in rows:
        table.add_row(*[fmt(v) for v in row])
    # Off a terminal (a pipe, a log file, cron) rich would assume 80 columns and cut cells.
    width = None if sys.stdout.isatty() else 200
    Console(soft_wrap=True, width=width).print(table)


def print_text(blocks: Sequence[Table | str]) -> None:
    """Tables (:class:`~railquake_cli.report.tables.Table`) and lines of text, in order."""
    for block in blocks:
        if isinstance(block, str):
            click.echo(block)
        else:
            print_table(block.header, block.rows, title=block.title)


def warn(message: str) -> None:
    """A warning line on stderr."""
    click.echo(f"rq: warning: {message}", err=True)


def info(message: str) -> None:
    click.echo(message, err=True)
