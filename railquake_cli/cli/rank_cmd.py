"""``rq rank``: the COV of every measure per (speed, period), the ranking per period, the
recommended bands, and how sure each is (:mod:`railquake_cli.reduce`; docs/reduce.md)."""

from __future__ import annotations

import click

from railquake_cli.cli.options import (
    bootstrap_option,
    exclusive,
    load_results,
    max_bands_option,
    seed_option,
)
from railquake_cli.cli.output import (
    csv_option,
    json_option,
    print_csv,
    print_json,
    print_text,
)
from railquake_cli.report.documents import rank_document, reduce_results
from railquake_cli.report.tables import rank_csv, rank_text

RANK_EXAMPLE = "\b\nExample:\n  rq rank results.h5\n  rq rank results.h5 --speed 300 --json\n  rq rank results.h5 --csv > cov.csv"


@click.command("rank", epilog=RANK_EXAMPLE)
@click.argument("results", metavar="RESULTS")
@click.option(
    "--speed",
    "speed_kmh",
    type=float,
    default=None,
    metavar="V",
    help="Only this studied speed [km/h] (rankings and bands then use it alone).",
)
@max_bands_option
@bootstrap_option(
    "Record resamples for the 90 % COV intervals, the chance of ranking first and the ties "
    "(0: none)."
)
@seed_option("Seed of the resampling (the same seed gives the same intervals).")
@json_option
@csv_option
def rank_command(
    results: str,
    speed_kmh: float | None,
    max_bands: int,
    n_bootstrap: int,
    seed: int,
    as_json: bool,
    as_csv: bool,
) -> None:
    """COV of every measure per (speed, period), the ranking per period, recommended bands,
    and how sure each is.

    COV = sample standard deviation (ddof 1) / mean of a measure's limit-state values over the
    records whose search ended in a limit (censored and failed cases are left out and counted).
    The ranking per period orders the measures by their mean COV over speeds (ties: mean rank),
    as the reference study's Figure 8. The bands split the studied periods into at most K
    contiguous bands, one measure each, minimising the summed COV / best COV (exact dynamic
    programming); band edges are midpoints between studied periods. Resampling the records
    (--bootstrap) gives every COV a 90 % interval (BCa), each measure its chance of ranking
    first, and the measures not distinguishable from the best ("tie: A, B"). See docs/reduce.md.
    """
    exclusive(as_json=as_json, as_csv=as_csv)
    res = load_results(results)
    red = reduce_results(
        res, speed_kmh=speed_kmh, max_bands=max_bands, n_bootstrap=n_bootstrap, seed=seed
    )
    if as_json:
        print_json(rank_document(res, red, max_bands))
    elif as_csv:
        table = rank_csv(res, red)
        print_csv(table.header, table.rows)
    else:
        print_text(rank_text(res, red, max_bands))


def register(group: click.Group) -> None:
    """Add ``rank`` to the ``rq`` group."""
    group.add_command(rank_command)
