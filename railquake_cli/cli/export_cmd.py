"""``rq export``: a study's results as a labelled dataset (netCDF) or tidy CSV tables.

The dataset and the CSV columns are built by :mod:`railquake_cli.results.export` and documented
in docs/results-format.md ("Export").
"""

from __future__ import annotations

from pathlib import Path

import click

from railquake_cli.cli.outpath import force_option, guard_output
from railquake_cli.cli.output import json_option, print_json
from railquake_cli.errors import InputError

EXPORT_EXAMPLE = (
    "\b\nExample:\n  rq export results.h5 --netcdf results.nc\n"
    "  rq export results.h5 --csv results-csv --json\n"
    "  python -c \"import xarray as xr; print(xr.open_dataset('results.nc', engine='h5netcdf'))\""
)


@click.command("export", epilog=EXPORT_EXAMPLE)
@click.argument("results", metavar="RESULTS")
@click.option(
    "--netcdf",
    "netcdf_out",
    default=None,
    metavar="FILE.nc",
    help="Write the dataset (record × speed × period × measure) as netCDF-4 (h5netcdf).",
)
@click.option(
    "--csv",
    "csv_dir",
    default=None,
    metavar="DIR",
    help="Write cases.csv and records.csv (and realizations.csv) into DIR (created if needed).",
)
@force_option
@json_option
def export_command(
    results: str, netcdf_out: str | None, csv_dir: str | None, force: bool, as_json: bool
) -> None:
    """Export a results file as a labelled dataset for xarray, pandas or a spreadsheet.

    --netcdf writes one netCDF-4 file: every case's limit PGA, state, search bracket, limit
    mode, runs and the 15 limit-state measures over record × speed × period × measure (and
    realization), the record metadata as coordinates, units as attributes. --csv writes
    cases.csv (one row per case, one column per measure named with its unit, e.g. PA_g) and
    records.csv (the record metadata). Give exactly one of the two.
    """
    from railquake_cli.cli.options import load_results
    from railquake_cli.results import CASE_CENSORED, CASE_DONE, CASE_FAILED, export

    if (netcdf_out is None) == (csv_dir is None):
        raise InputError(
            "rq export: give exactly one of --netcdf FILE.nc or --csv DIR"
            + (" (not both)" if netcdf_out is not None else "")
        )
    if netcdf_out is not None:
        guard_output(netcdf_out, "--netcdf", force=force)
    else:
        assert csv_dir is not None
        folder = Path(csv_dir)
        if folder.exists() and not folder.is_dir():
            raise InputError(f"--csv {csv_dir}: is a file, expected a folder for the CSV files")
    res = load_results(results)
    if csv_dir is not None:
        # every file an export may write, also realizations.csv when this study has none: a
        # stale one from another export would be read as this study's (write_csv removes it)
        for name in export.ALL_CSV_FILES:
            guard_output(Path(csv_dir) / name, "--csv", force=force, make_parent=True)
    summary: dict[str, object] = {}
    if netcdf_out is not None:
        written = [export.write_netcdf(res, netcdf_out)]
        summary["netcdf"] = str(written[0])
    else:
        assert csv_dir is not None
        written = export.write_csv(res, csv_dir)
        summary["csv"] = str(csv_dir)
    n_rec, n_v, n_t = res.shape
    summary.update(
        {
            "files": [str(p) for p in written],
            "records": n_rec,
            "speeds": n_v,
            "periods": n_t,
            "measures": len(res.measures),
            "realizations": int(res.realizations),
            "cases": res.cases_total,
            "cases_done": res.count(CASE_DONE),
            "cases_censored": res.count(CASE_CENSORED),
            "cases_failed": res.count(CASE_FAILED),
        }
    )
    if as_json:
        print_json(summary)
        return
    for p in written:
        click.echo(str(p))


def register(group: click.Group) -> None:
    """Add this module's command to the ``rq`` group."""
    group.add_command(export_command)
