"""``rq verify``: read every array and attribute of a results file, report per case
(:mod:`railquake_cli.results.verify`)."""

from __future__ import annotations

import click

from railquake_cli.cli.output import json_option, print_json
from railquake_cli.errors import ResultsError
from railquake_cli.results.verify import case_label, report_document, verify_results

_VERIFY_EPILOG = """\b
Example:
  rq verify out/example.h5
  rq verify out/example.h5 --json
"""


@click.command("verify", epilog=_VERIFY_EPILOG)
@click.argument("results", metavar="OUT.h5", type=click.Path(dir_okay=False))
@json_option
def verify_command(results: str, as_json: bool) -> None:
    """Check a results file's integrity: read every stored array and attribute, verify the
    checksums (fletcher32 on the case arrays, sha256 of the axes and records), the case states
    and the stored values (no ±inf, no negative or missing limit or measure), and report each
    case ok or damaged, naming the arrays. Exit 0 when all is well, 2 when anything is damaged
    (as every other command given that file), with one error line on stderr. Works on a file
    being written or left by a killed run."""
    report = verify_results(results)
    if as_json:
        print_json(report_document(report))
    else:
        for what, why in report.file_problems:
            click.echo(f"{report.path}: damaged: {what} ({why})")
        for d in report.damaged:
            arrays = "; ".join(f"{a} ({w})" for a, w in d.problems)
            click.echo(f"{report.path}: damaged: {case_label(report, d.index)}: {arrays}")
        checks = (
            "checksums verified"
            if report.checksums
            else "no checksums in this file (written before rq stored them): what the "
            "compression's own check finds"
        )
        click.echo(
            f"{report.path}: {report.cases_total} cases, {len(report.damaged)} damaged, "
            f"{len(report.file_problems)} other problem(s); every array and attribute read, "
            f"{checks}"
        )
    if not report.ok:
        first = (
            f"{report.file_problems[0][0]} ({report.file_problems[0][1]})"
            if report.file_problems
            else f"{report.damaged[0].problems[0][0]} ({report.damaged[0].problems[0][1]})"
        )
        raise ResultsError(
            f"{report.path}: damaged data in {first}; {len(report.damaged)} of "
            f"{report.cases_total} cases damaged, {len(report.file_problems)} other problem(s): "
            "restore the file from a copy or rerun the study with `rq run --fresh`"
        )


def register(group: click.Group) -> None:
    """Add ``verify`` to the ``rq`` group."""
    group.add_command(verify_command)
