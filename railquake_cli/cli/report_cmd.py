"""``rq report``: one self-contained HTML page of a study's results (issue 13)."""

from __future__ import annotations

import click

from railquake_cli.cli.options import (
    bootstrap_option,
    load_results,
    max_bands_option,
    seed_option,
)
from railquake_cli.cli.outpath import force_option, guard_output
from railquake_cli.cli.output import info, json_option, print_json, warn

REPORT_EXAMPLE = (
    "\b\nExample:\n  rq report out/example.h5 -o out/example-report.html\n"
    "  rq report results.h5 -o report.html --bootstrap 500 --seed 1 --force"
)


@click.command("report", epilog=REPORT_EXAMPLE)
@click.argument("results", metavar="RESULTS")
@click.option(
    "-o",
    "--output",
    "output",
    required=True,
    metavar="REPORT.html",
    help="The HTML page to write.",
)
@max_bands_option
@bootstrap_option(
    "Record resamples for the 90 % COV intervals, the chance of ranking first, the ties "
    "and the derailment-probability intervals (0: none); as `rq rank`."
)
@seed_option("Seed of the resampling (the same seed gives the same numbers as `rq rank`).")
@click.option("--no-figures", is_flag=True, help="Leave the figures out (a smaller page).")
@force_option
@json_option
def report_command(
    results: str,
    output: str,
    max_bands: int,
    n_bootstrap: int,
    seed: int,
    no_figures: bool,
    force: bool,
    as_json: bool,
) -> None:
    """Write one self-contained HTML page of a study: what was run, status, COVs with their
    intervals, ranking, bands, limits, fragility and the figures.

    The page holds the study file and resolved configuration (model parameters), the records
    with their metadata, provenance (rq version, config sha256, package versions, sessions), the
    case counts and every failed case with its reason, the COV table per speed x period x
    measure with 90 % intervals, the ranking per period with ties and p_best, the recommended
    bands, the limit table per speed and period (as `rq limits` at every studied period), the
    lognormal fragility fits, the limit modes and the figures of `rq plot`, embedded as PNG data
    URIs. It needs no network and no other file, and prints cleanly. The numbers are those of
    `rq status --json`, `rq rank --json` (same --bootstrap, --seed, --max-bands) and
    `rq limits --json`.
    """
    from railquake_cli.report import write_report

    target = guard_output(output, "-o", force=force)
    res = load_results(results)
    path, context = write_report(
        res,
        target,
        max_bands=max_bands,
        n_bootstrap=n_bootstrap,
        seed=seed,
        figures=not no_figures,
        on_warning=warn,
    )
    size = path.stat().st_size
    if as_json:
        print_json(
            {
                "path": str(path),
                "bytes": size,
                "figures": [f["name"] for f in context["figures"]],
                "study": res.name,
                "results": str(res.path),
            }
        )
        return
    info(f"wrote {path} ({size / 1024:.0f} KiB, {len(context['figures'])} figures)")
    click.echo(str(path))


def register(group: click.Group) -> None:
    """Add ``rq report`` to the ``rq`` group."""
    group.add_command(report_command)
