"""From a study's results to design limits: ``rq rank``, ``rq limits``, ``rq check``,
``rq track``, ``rq plot``.

Each command loads the results file through :mod:`railquake_cli.results`, hands the arrays
to :mod:`railquake_cli.reduce` and prints through :mod:`railquake_cli.cli.output`. The
definitions of every number are in docs/reduce.md.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from railquake_cli.cli.outpath import force_option, guard_output, guard_outputs
from railquake_cli.cli.output import (
    csv_option,
    format_value,
    info,
    json_option,
    print_csv,
    print_json,
    print_table,
    warn,
)
from railquake_cli.errors import InputError, RecordError, ResultsError
from railquake_cli.report.documents import (
    _interp_note,
    _measure_at,
    _within_record_cov,
    limits_document,
    limits_selection,
    rank_document,
    reduce_results,
    stored_study,
)
from railquake_cli.report.documents import selection_chart_data as _selection_chart_data

if TYPE_CHECKING:
    from railquake_cli.records import SeriesKind
    from railquake_cli.results import StudyResults

RANK_EXAMPLE = "\b\nExample:\n  rq rank results.h5\n  rq rank results.h5 --speed 300 --json\n  rq rank results.h5 --csv > cov.csv"
LIMITS_EXAMPLE = "\b\nExample:\n  rq limits --period 0.7 --results results.h5\n  rq limits --period 0.8 --speed 350 --json\n  rq limits --period 1.5 --measure PD --markdown > limits.md"
CHECK_EXAMPLE = "\b\nExample:\n  rq check bridge_track.AT2 --period 0.7 --speed 350 --results results.h5\n  rq check deck.csv --units m/s2 --period 0.8 --speed 300 --fail-on-exceed --json"
TRACK_EXAMPLE = "\b\nExample:\n  rq track results.h5 --record RSN953_a --speed 300 --period 0.7 -o track.AT2 --velocity track.VT2 --displacement track.DT2\n  rq check track.AT2 --velocity track.VT2 --displacement track.DT2 --period 0.7 --speed 300 --results results.h5"
PLOT_EXAMPLE = "\b\nExample:\n  rq plot results.h5 --out figures\n  rq plot results.h5 --out figures --fragility-speed 350 --fragility-period 0.9"

DEFAULT_RESULTS = "results.h5"
RESULTS_ENV = "RQ_RESULTS"


# --- shared helpers ------------------------------------------------------------------------


def resolve_results_path(option: str | None) -> Path:
    """``--results``, else ``$RQ_RESULTS``, else ``./results.h5`` (CLI.md); must exist."""
    if option:
        path, origin = Path(option), "--results"
    elif os.environ.get(RESULTS_ENV):
        path, origin = Path(os.environ[RESULTS_ENV]), f"${RESULTS_ENV}"
    else:
        path, origin = Path(DEFAULT_RESULTS), "the default ./results.h5"
    if not path.exists():
        if origin == "the default ./results.h5":
            raise ResultsError(
                f"{path}: no results file (no --results given, ${RESULTS_ENV} not set, and "
                f"./{DEFAULT_RESULTS} does not exist); pass --results OUT.h5 or run "
                "`rq run STUDY.yaml -o results.h5` first"
            )
        raise ResultsError(f"{path}: no such results file (from {origin})")
    return path


def load_results(path: str | Path) -> StudyResults:
    """Read a results file (ResultsError, exit 2, when it is missing or not one)."""
    from railquake_cli.results import read_results

    res = read_results(path)
    _warn_about_cases(res)
    return res


def _warn_about_cases(res: StudyResults) -> None:
    from railquake_cli.results import CASE_DONE, CASE_FAILED, CASE_PENDING

    n_pending = res.count(CASE_PENDING)
    if n_pending:
        warn(
            f"{res.path}: the study is partial ({n_pending} of {res.cases_total} cases not run "
            "yet); the reductions use the finished cases"
        )
    n_failed = res.count(CASE_FAILED)
    if n_failed:
        warn(f"{res.path}: {n_failed} failed case(s) left out (see `rq status {res.path}`)")
    if res.count(CASE_DONE) == 0:
        warn(f"{res.path}: no case ended in a limit; there is nothing to reduce")


def bootstrap_option(help_text: str) -> Any:
    """``--bootstrap N``: record resamples (rq rank, rq report)."""
    return click.option(
        "--bootstrap",
        "n_bootstrap",
        type=click.IntRange(min=0, max=100_000),
        default=2000,
        show_default=True,
        metavar="N",
        help=help_text,
    )


def seed_option(help_text: str) -> Any:
    """``--seed S``: the resampling's seed (rq rank, rq report)."""
    return click.option(
        "--seed",
        "seed",
        type=click.IntRange(min=0),
        default=0,
        show_default=True,
        metavar="S",
        help=help_text,
    )


def _finite_positive(name: str):
    def check(ctx: click.Context, param: click.Parameter, value: float | None) -> float | None:
        if value is None:
            return None
        if not (math.isfinite(value) and value > 0):
            raise click.BadParameter(f"{value!r}: must be a finite number > 0", param_hint=name)
        return value

    return check


period_option = click.option(
    "--period",
    "period_s",
    type=float,
    required=True,
    callback=_finite_positive("--period"),
    metavar="T",
    help="Fundamental lateral period of the bridge T1 [s] (linear interpolation between studied "
    "periods; refused outside them).",
)
results_option = click.option(
    "--results",
    "results_opt",
    metavar="RESULTS",
    default=None,
    help=f"Results file of `rq run` [default: ${RESULTS_ENV}, then ./{DEFAULT_RESULTS}].",
)
measure_option = click.option(
    "--measure",
    "measure",
    default=None,
    metavar="M",
    help="Use this measure instead of the recommended band's (PA PV PD Sa0.2 Sa1.0 SaT1 SvT1 "
    "SdT1 PSA PSV PSD AI CAV VSI HI).",
)
max_bands_option = click.option(
    "--max-bands",
    "max_bands",
    type=click.IntRange(min=1),
    default=3,
    show_default=True,
    metavar="K",
    help="Most period bands to recommend.",
)


# --- rq rank -------------------------------------------------------------------------------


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
    import numpy as np

    _exclusive(as_json=as_json, as_csv=as_csv)
    res = load_results(results)
    red = reduce_results(
        res, speed_kmh=speed_kmh, max_bands=max_bands, n_bootstrap=n_bootstrap, seed=seed
    )
    cov, rk, bands = red.cov, red.ranking, red.bands
    speeds, periods, measures = cov.speeds_kmh, cov.periods_s, cov.measures
    counts = cov.counts
    boot = red.bootstrap

    if as_json:
        print_json(rank_document(res, red, max_bands))
        return
    wc = _within_record_cov(res, speeds)

    if as_csv:
        rows = []
        for j, v in enumerate(speeds):
            for k, t in enumerate(periods):
                for i, m in enumerate(measures):
                    rows.append(
                        [
                            v,
                            t,
                            m,
                            cov.cov[j, k, i],
                            red.ranks[j, k, i],
                            int(rk.position[k, i]),
                            rk.mean_cov[k, i],
                            cov.mean[j, k, i],
                            res.units.get(m, ""),
                            int(counts.n_used[j, k]),
                            int(counts.n_censored[j, k]),
                            int(counts.n_failed[j, k]),
                        ]
                        + (
                            [
                                boot.cov_ci[j, k, i, 0],
                                boot.cov_ci[j, k, i, 1],
                                boot.p_best[j, k, i],
                                bool(boot.tied[j, k, i]),
                                boot.p_best_period[k, i],
                                bool(boot.tied_period[k, i]),
                            ]
                            if boot is not None
                            else []
                        )
                    )
        print_csv(
            [
                "speed_kmh",
                "period_s",
                "measure",
                "cov",
                "rank_at_speed",
                "rank_at_period",
                "mean_cov_over_speeds",
                "mean_value",
                "unit",
                "n_used",
                "n_censored",
                "n_failed",
            ]
            + (
                [
                    "cov_ci90_lo",
                    "cov_ci90_hi",
                    "p_best_at_speed",
                    "tied_at_speed",
                    "p_best_at_period",
                    "tied_at_period",
                ]
                if boot is not None
                else []
            ),
            rows,
        )
        return

    header = ["measure"] + [f"{t:g} s" for t in periods]
    for j, v in enumerate(speeds):
        rows = []
        for i, m in enumerate(measures):
            cells: list[Any] = [m]
            for k in range(len(periods)):
                text = format_value(cov.cov[j, k, i])
                if boot is not None and math.isfinite(cov.cov[j, k, i]):
                    lo, hi = boot.cov_ci[j, k, i]
                    text += f" ({format_value(lo)}-{format_value(hi)})"
                best = int(red.ranks[j, k].argmin()) == i and math.isfinite(cov.cov[j, k, i])
                cells.append(f"[bold]{text}[/bold]" if best else text)
            rows.append(cells)
        rows.append(["n used"] + [int(n) for n in counts.n_used[j]])
        if counts.n_censored[j].any() or counts.n_failed[j].any():
            rows.append(["n censored"] + [int(n) for n in counts.n_censored[j]])
            rows.append(["n failed"] + [int(n) for n in counts.n_failed[j]])
        if counts.n_unsafe_at_zero[j].any():
            rows.append(["n unsafe at 0"] + [int(n) for n in counts.n_unsafe_at_zero[j]])
        ci_note = (
            f", 90 % interval over {boot.n_resamples} record resamples in brackets"
            if boot is not None
            else ""
        )
        print_table(header, rows, title=f"COV over records at {v:g} km/h (bold: smallest{ci_note})")

    rows = []
    for pos in range(len(measures)):
        row: list[Any] = [str(pos + 1)]
        for k in range(len(periods)):
            i = int(rk.order[k, pos])
            c = rk.mean_cov[k, i]
            cell = f"{measures[i]} {format_value(c)}" if math.isfinite(c) else measures[i]
            if boot is not None and boot.p_best_period[k, i] >= 0.005:
                cell += f" p={boot.p_best_period[k, i]:.2f}"
            row.append(cell)
        rows.append(row)
    over = "all speeds" if len(speeds) > 1 else f"{speeds[0]:g} km/h"
    print_table(
        ["rank"] + [f"{t:g} s" for t in periods],
        rows,
        title=f"Ranking per period by mean COV over {over} (measure, mean COV"
        + (", p = chance of ranking first)" if boot is not None else ")"),
    )
    if wc is not None:
        wrows: list[list[Any]] = []
        for i, m in enumerate(measures):
            cells_w: list[Any] = [m]
            for k in range(len(periods)):
                between = float(np.nanmean(cov.cov[:, k, i]))
                within = float(np.nanmean(wc[:, k, i]))
                flag = " !" if math.isfinite(within) and between <= within else ""
                cells_w.append(f"{format_value(between)} / {format_value(within)}{flag}")
            wrows.append(cells_w)
        print_table(
            ["measure"] + [f"{t:g} s" for t in periods],
            wrows,
            title=f"Between-record COV / mean within-record COV over {res.realizations} "
            "realizations (mean over speeds; !: between not above within, the ranking reads "
            "noise)",
        )
    if boot is not None:
        verdicts = []
        for k, t in enumerate(periods):
            tie = boot.ties(k)
            if not tie:
                verdicts.append(f"{t:g} s -")
            elif len(tie) == 1:
                verdicts.append(
                    f"{t:g} s best: {tie[0]} (p = {boot.p_best_period[k, measures.index(tie[0])]:.2f})"
                )
            else:
                verdicts.append(f"{t:g} s tie: {', '.join(tie)}")
        click.echo("Best per period over the record resamples: " + "; ".join(verdicts))

    band_rows: list[list[Any]] = []
    for b in bands.bands:
        with_data = [
            k
            for k in range(b.first_index, b.last_index + 1)
            if bands.per_period_best[k] is not None
        ]
        i = measures.index(b.measure)
        score = (
            sum(bands.scores[k, i] for k in with_data) / len(with_data) if with_data else math.nan
        )
        band_rows.append(
            [
                f"{b.from_s:g}-{b.to_s:g} s",
                b.measure,
                ", ".join(f"{t:g}" for t in b.periods_s),
                score,
            ]
            + ([boot.band_p_best[len(band_rows)]] if boot is not None else [])
        )
    if not band_rows:
        click.echo(
            "No recommended bands: no (speed, period) has a COV (it needs at least 2 records "
            "whose search ended in a limit); rq limits --measure M still gives limits."
        )
        return
    print_table(
        ["band", "measure", "studied periods (s)", "mean COV/best COV"]
        + (["p best over the band"] if boot is not None else []),
        band_rows,
        title=f"Recommended measures per period band (at most {max_bands})",
    )
    per_best = ", ".join(
        f"{t:g} s {b or '-'}" for t, b in zip(periods, bands.per_period_best, strict=True)
    )
    click.echo(f"Per-period best: {per_best}")


# --- rq limits -----------------------------------------------------------------------------


@click.command("limits", epilog=LIMITS_EXAMPLE)
@period_option
@click.option(
    "--speed",
    "speed_kmh",
    type=float,
    default=None,
    callback=_finite_positive("--speed"),
    metavar="V",
    help="Only this train speed [km/h]; between studied speeds the governing (smaller) "
    "neighbour's limit is used.",
)
@measure_option
@results_option
@max_bands_option
@json_option
@csv_option
@click.option("--markdown", "as_markdown", is_flag=True, help="Print a Markdown table.")
def limits_command(
    period_s: float,
    speed_kmh: float | None,
    measure: str | None,
    results_opt: str | None,
    max_bands: int,
    as_json: bool,
    as_csv: bool,
    as_markdown: bool,
) -> None:
    """The design limit of the recommended measure at bridge period T, per train speed.

    The limit is the minimum over records of the measure's limit-state value (reference study
    Section 5); the 5th and 16th percentiles, the median and a lognormal fragility fit
    (theta = exp(mean ln x), beta = std(ln x, ddof 1)) are given beside it. The measure is the
    recommended band's at T (`rq rank`), or --measure. Between studied periods every statistic is
    interpolated linearly; outside them the command refuses (exit 2).
    """
    _exclusive(as_json=as_json, as_csv=as_csv, as_markdown=as_markdown)
    res = load_results(resolve_results_path(results_opt))
    red = reduce_results(res, max_bands=max_bands)
    name, origin, at, picked = limits_selection(red, period_s, measure, speed_kmh)
    unit = at.unit
    note = _interp_note(at, red.limits.periods_s)

    for s in picked:
        if not math.isfinite(s.minimum):
            warn(
                f"no limit at {s.speed_kmh:g} km/h and {period_s:g} s: no record ended in a limit "
                "there (censored, failed or not run)"
            )

    if as_json:
        print_json(limits_document(res, red, period_s, name, origin, at, picked))
        return

    header = ["speed_kmh", "limit", "p05", "p16", "median", "theta", "beta", "n_records"]
    rows = [
        [s.speed_kmh, s.minimum, s.p05, s.p16, s.median, s.theta, s.beta, s.n_values]
        for s in picked
    ]
    if as_csv:
        print_csv(
            ["period_s", "measure", "unit"] + header + ["governing_speed_kmh"],
            [
                [period_s, name, unit] + r + [s.governing_speed_kmh]
                for r, s in zip(rows, picked, strict=True)
            ],
        )
        return
    title = f"{name} limit ({unit}) at T1 = {period_s:g} s ({origin})"
    rules = [
        f"{s.speed_kmh:g} km/h is {s.rule}"
        for s in picked
        if not s.speed_kmh == s.governing_speed_kmh
    ]
    if as_markdown:
        click.echo(f"**{title}**" + (f"; {note}" if note else ""))
        click.echo("")
        md_header = ["speed [km/h]", f"limit [{unit}]", "p05", "p16", "median", "θ", "β", "records"]
        click.echo("| " + " | ".join(md_header) + " |")
        click.echo("|" + "|".join("---:" for _ in md_header) + "|")
        for r in rows:
            click.echo("| " + " | ".join(format_value(x) for x in r) + " |")
        for rule in rules:
            click.echo("")
            click.echo(f"Note: {rule}.")
        return
    if note:
        info(f"note: {note}")
    for rule in rules:
        info(f"note: {rule}")
    print_table(
        ["speed (km/h)", f"limit ({unit})", "p05", "p16", "median", "θ", "β", "records"],
        rows,
        title=title + (f"; {note}" if note else ""),
    )


# --- rq check ------------------------------------------------------------------------------


def read_time_accel_csv(path: Path, units: str) -> tuple[Any, float]:
    """A two-column CSV (time [s], acceleration) -> (accel [m/s²], dt [s]).

    A first line that is not numeric is a header; ``#`` starts a comment. The time step must be
    uniform (within 1e-6 relative); RecordError names the file and line otherwise.
    """
    import numpy as np

    from railquake_cli import G_MPS2

    times: list[float] = []
    values: list[float] = []
    first = True
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordError(f"{path}: cannot be read ({exc})") from None
    for n, raw in enumerate(lines, start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = [p.strip() for p in line.replace(";", ",").split(",")]
        if len(parts) == 1:
            parts = line.split()
        header_allowed, first = first, False
        try:
            t, a = (float(parts[0]), float(parts[1])) if len(parts) >= 2 else (None, None)
        except ValueError:
            if header_allowed:  # the first line may name the columns
                continue
            raise RecordError(
                f"{path}:{n}: {raw.strip()!r} is not two numbers; expected 'time, acceleration'"
            ) from None
        if t is None or a is None or len(parts) != 2:
            raise RecordError(
                f"{path}:{n}: expected two columns 'time [s], acceleration'; got {raw.strip()!r}"
            )
        if not (math.isfinite(t) and math.isfinite(a)):
            raise RecordError(f"{path}:{n}: non-finite value in {raw.strip()!r}")
        times.append(t)
        values.append(a)
    if len(times) < 2:
        raise RecordError(f"{path}: fewer than two samples; expected 'time, acceleration' rows")
    t_arr = np.asarray(times)
    steps = np.diff(t_arr)
    dt = float(steps.mean())
    if dt <= 0 or np.max(np.abs(steps - dt)) > 1e-6 * dt:
        bad = int(np.argmax(np.abs(steps - dt))) + 2
        raise RecordError(
            f"{path}: the time column is not uniformly spaced (sample {bad}); expected a constant "
            "time step"
        )
    accel = np.asarray(values, dtype=np.float64)
    if units == "g":
        accel = accel * G_MPS2
    return accel, dt


def read_track_record(path_text: str, units: str | None) -> tuple[Any, float, str, str]:
    """(accel [m/s²], dt [s], description, AT2 title or "") of an AT2 or CSV record."""
    from railquake_cli import G_MPS2
    from railquake_cli.records import read_at2

    path = Path(path_text)
    if not path.is_file():
        raise RecordError(f"{path}: no such file")
    if path.suffix.lower() == ".csv":
        if units is None:
            raise InputError(
                f"{path}: a CSV record needs --units g or --units m/s2 for its acceleration column"
            )
        accel, dt = read_time_accel_csv(path, units)
        return accel, dt, f"{path} (CSV, {units})", ""
    if units not in (None, "g"):
        raise InputError(f"{path}: AT2 files are in g; --units {units} applies to CSV records only")
    rec = read_at2(path)
    if rec.npts < 2:
        raise RecordError(f"{path}: line 4: NPTS = {rec.npts}; expected at least 2 samples")
    return rec.accel_g * G_MPS2, float(rec.meta.dt_s), f"{path} (AT2, g)", rec.meta.title or ""


def read_velocity_displacement(
    velocity_path: str | None, displacement_path: str | None, npts: int, dt_s: float
) -> tuple[Any | None, Any | None]:
    """(velocity [m/s], displacement [m]) from PEER VT2 (cm/s) and DT2 (cm) files matching the
    acceleration record's samples, or (None, None) when neither is given."""
    import numpy as np

    from railquake_cli.records import read_peer_series

    if velocity_path is None and displacement_path is None:
        return None, None
    if velocity_path is None or displacement_path is None:
        raise InputError(
            "--velocity and --displacement go together: give both files (VT2 and DT2) or neither"
        )
    out = []
    pairs: tuple[tuple[str, SeriesKind], ...] = (
        (velocity_path, "velocity"),
        (displacement_path, "displacement"),
    )
    for path_text, kind in pairs:
        path = Path(path_text)
        if not path.is_file():
            raise RecordError(f"{path}: no such file")
        values, dt, _title = read_peer_series(path, kind)
        if values.size != npts or abs(dt - dt_s) > 1e-9 * dt_s:
            raise RecordError(
                f"{path}: {values.size} samples at DT = {dt:g} s; expected the acceleration "
                f"record's {npts} samples at DT = {dt_s:g} s"
            )
        out.append(np.asarray(values, dtype=np.float64) / 100.0)  # cm -> m
    return out[0], out[1]


TRACK_TITLE_PREFIX = "railquake limit-state track-surface lateral acceleration"
"""How `rq track` starts an exported file's title: its samples are already conditioned."""


def study_conditioning(res: StudyResults) -> tuple[Any | None, str]:
    """The study's track-acceleration conditioning (low-pass, resampling), or None."""
    study = stored_study(res)
    if study is None:
        return None, "none (the results file holds no study configuration)"
    from railquake_cli.measures.conditioning import Conditioning

    cond = Conditioning.from_config(study.config.measures)
    return cond, "as the study's measures: section, " + cond.describe()


def study_measure_options(res: StudyResults) -> tuple[Any, str]:
    """The measure options the study used (from its stored YAML), else the defaults."""
    from railquake_cli.measures import MeasureOptions

    study = stored_study(res)
    if study is None:
        return MeasureOptions(), "defaults (the results file holds no study configuration)"
    return study.measure_options, "as in the study's measures: section"


@click.command("check", epilog=CHECK_EXAMPLE)
@click.argument("track_record", metavar="TRACK_RECORD")
@period_option
@click.option(
    "--speed",
    "speed_kmh",
    type=float,
    required=True,
    callback=_finite_positive("--speed"),
    metavar="V",
    help="Train speed [km/h]; between studied speeds the governing (smaller) neighbour's limit "
    "is used, outside them the check is refused.",
)
@results_option
@measure_option
@click.option(
    "--units",
    type=click.Choice(["g", "m/s2"]),
    default=None,
    help="Unit of a CSV record's acceleration column (AT2 files are always in g).",
)
@click.option(
    "--condition",
    "condition",
    type=click.Choice(["auto", "study", "none"]),
    default="auto",
    show_default=True,
    help="Low-pass / resample the record as the study conditioned its track accelerations "
    "before measuring them (study), or not (none); auto: as the study, except files written by "
    "`rq track`, which are already conditioned.",
)
@click.option(
    "--velocity",
    "velocity_path",
    default=None,
    metavar="FILE.VT2",
    help="The record's velocity (PEER VT2, cm/s), with --displacement: PV and PD are then its "
    "peaks instead of the acceleration's integrals from rest.",
)
@click.option(
    "--displacement",
    "displacement_path",
    default=None,
    metavar="FILE.DT2",
    help="The record's displacement (PEER DT2, cm), with --velocity.",
)
@max_bands_option
@click.option("--fail-on-exceed", is_flag=True, help="Exit with code 3 when the limit is exceeded.")
@json_option
@click.pass_context
def check_command(
    ctx: click.Context,
    track_record: str,
    period_s: float,
    speed_kmh: float,
    results_opt: str | None,
    measure: str | None,
    units: str | None,
    condition: str,
    velocity_path: str | None,
    displacement_path: str | None,
    max_bands: int,
    fail_on_exceed: bool,
    as_json: bool,
) -> None:
    """Check a track-surface lateral acceleration record against the design limit.

    TRACK_RECORD is the absolute lateral acceleration of the track surface of your bridge under
    the design earthquake, over the whole ground motion (from its first sample, at rest, to its
    end and a few seconds of free vibration), as the study stores its limit states: a PEER .AT2
    file (in g) or a two-column CSV 'time [s], acceleration' with --units. PV and PD are the
    peaks of the acceleration's integrals from rest, or of --velocity / --displacement when
    given. Its measure (the recommended band's at T, with T1 = T, computed with the study's
    measure options) is compared with the limit at that speed and period. The limit is the
    largest amplitude found safe, so a value equal to it passes: exceeded means
    value/limit > 1 + 1e-6.
    """
    from rich.markup import escape

    from railquake_cli.measures import intensity_measures
    from railquake_cli.reduce import check_against_limit, limits_at_period

    res = load_results(resolve_results_path(results_opt))
    red = reduce_results(res, max_bands=max_bands)
    name, origin = _measure_at(red, period_s, measure)
    at = limits_at_period(red.limits, period_s, name)
    lim = at.at_speed(speed_kmh)
    accel, dt, described, title = read_track_record(track_record, units)
    vel, disp = read_velocity_displacement(velocity_path, displacement_path, accel.size, dt)
    options, options_note = study_measure_options(res)
    cond, cond_note = study_conditioning(res)
    exported = title.startswith(TRACK_TITLE_PREFIX)
    if condition == "none" or (condition == "auto" and exported):
        cond = None
        cond_note = "none" + (" (exported by `rq track`: already conditioned)" if exported else "")
    if cond is not None:
        from railquake_cli.measures.conditioning import condition_motion

        if vel is not None and disp is not None:
            (accel, vel, disp), dt = condition_motion((accel, vel, disp), dt, cond)
        else:
            (accel,), dt = condition_motion((accel,), dt, cond)
    values = intensity_measures(accel, dt, period_s, options, velocity_mps=vel, displacement_m=disp)
    verdict = check_against_limit(values[name], lim.minimum)
    note = _interp_note(at, red.limits.periods_s)
    import numpy as np

    from railquake_cli.reduce.bootstrap import derailment_probability

    pd = derailment_probability(
        red.used_values,
        int(np.flatnonzero(red.limits.speeds_kmh == lim.governing_speed_kmh)[0]),
        (at.point.lower_index, at.point.upper_index),
        at.point.weight,
        red.limits.measure_index(name),
        float(values[name]),
    )

    if as_json:
        print_json(
            {
                "measure": name,
                "value": verdict.value,
                "limit": verdict.limit,
                "ratio": verdict.ratio,
                "exceeded": verdict.exceeded,
                "p_derailment": pd.p,
                "p_derailment_ci90": list(pd.ci90),
                "fragility_theta": pd.theta,
                "fragility_beta": pd.beta,
                "unit": at.unit,
                "period_s": period_s,
                "speed_kmh": speed_kmh,
                "governing_speed_kmh": lim.governing_speed_kmh,
                "measure_from": origin,
                "interpolated": at.point.interpolated,
                "record": str(track_record),
                "dt_s": dt,
                "npts": int(len(accel)),
                "measure_options": options_note,
                "conditioning": cond_note,
                "velocity_displacement": "given" if vel is not None else "integrated from rest",
                "results": str(res.path),
            }
        )
    else:
        if note:
            info(f"note: limit {note}")
        if lim.speed_kmh != lim.governing_speed_kmh:
            info(f"note: {lim.speed_kmh:g} km/h is {lim.rule}")
        verdict_text = (
            "[bold red]EXCEEDED[/bold red]" if verdict.exceeded else "[bold green]OK[/bold green]"
        )
        print_table(
            ["", "value"],
            [
                ["record", escape(described)],
                ["conditioning", escape(cond_note)],
                ["measure", f"{name} ({origin})"],
                ["value", f"{format_value(verdict.value)} {at.unit}"],
                ["limit", f"{format_value(verdict.limit)} {at.unit}"],
                ["ratio", f"{verdict.ratio:.4f}"],
                [
                    "P(derailment)",
                    f"{pd.p:.3g} (90 %: {pd.ci90[0]:.3g}-{pd.ci90[1]:.3g}; lognormal over the "
                    f"records, θ {format_value(pd.theta)}, β {pd.beta:.3g})",
                ],
                ["verdict", verdict_text],
            ],
            title=f"Check at T1 = {period_s:g} s, {speed_kmh:g} km/h",
        )
    if verdict.exceeded and fail_on_exceed:
        ctx.exit(3)


# --- rq track ------------------------------------------------------------------------------


@click.command("track", epilog=TRACK_EXAMPLE)
@click.argument("results", metavar="RESULTS")
@click.option("--record", "record_id", required=True, metavar="ID", help="Record ID of the case.")
@click.option(
    "--speed", "speed_kmh", type=float, required=True, metavar="V", help="Studied speed [km/h]."
)
@click.option(
    "--period", "period_s", type=float, required=True, metavar="T", help="Studied period T1 [s]."
)
@click.option(
    "-o",
    "--output",
    "output",
    required=True,
    metavar="FILE.AT2",
    help="The AT2 file to write (in g).",
)
@click.option(
    "--velocity",
    "velocity_out",
    default=None,
    metavar="FILE.VT2",
    help="Also write the absolute velocity (PEER VT2, cm/s).",
)
@click.option(
    "--displacement",
    "displacement_out",
    default=None,
    metavar="FILE.DT2",
    help="Also write the absolute displacement (PEER DT2, cm).",
)
@force_option
@json_option
def track_command(
    results: str,
    record_id: str,
    speed_kmh: float,
    period_s: float,
    output: str,
    velocity_out: str | None,
    displacement_out: str | None,
    force: bool,
    as_json: bool,
) -> None:
    """Export one case's limit-state track-surface lateral motion as PEER AT2 (and VT2, DT2).

    The absolute lateral motion of the track surface at the observation point at the case's
    limit amplitude (the largest found safe), over the whole ground motion from its first sample
    plus the free-vibration tail, as the study measured it (conditioned). The acceleration goes
    to the AT2 file in g; --velocity and --displacement write the velocity (cm/s) and
    displacement (cm), which are the ground's own plus the bridge's relative response. `rq
    check` on the three files reproduces the case's stored measures; on the AT2 alone PV and PD
    come from integrating it from rest and agree closely but not exactly.
    """
    import numpy as np

    from railquake_cli import G_MPS2
    from railquake_cli.records import write_at2, write_peer_series
    from railquake_cli.results import CASE_DONE, STATE_NAMES

    guard_outputs(
        (("-o", output), ("--velocity", velocity_out), ("--displacement", displacement_out)),
        force=force,
    )
    res = load_results(results)
    i, j, k = res.case_index(record_id, speed_kmh, period_s)
    state = int(res.state[i, j, k])
    if state != CASE_DONE:
        reason = {
            2: "safe up to the search's upper bound, so it has no limit state",
        }.get(state, "it has no limit state")
        msg = res.messages.get((i, j, k))
        raise ResultsError(
            f"{res.path}: case {record_id} at {speed_kmh:g} km/h, {period_s:g} s is "
            f"{STATE_NAMES.get(state, str(state))}: {reason}" + (f" ({msg})" if msg else "")
        )
    accel, vel, disp, dt = res.track_motion(i, j, k)
    if accel.size == 0 or not math.isfinite(dt):
        raise ResultsError(
            f"{res.path}: case {record_id} at {speed_kmh:g} km/h, {period_s:g} s holds no "
            "track-surface acceleration"
        )
    title = (
        f"{TRACK_TITLE_PREFIX} (absolute, conditioned as measured), study {res.name}, "
        f"record {record_id}, {speed_kmh:g} km/h, T1 {period_s:g} s, "
        f"limit PGA {res.limit_pga_g[i, j, k]:.6g} g"
    )
    path = write_at2(output, accel / G_MPS2, dt, title=title)
    written = {"acceleration": str(path)}
    targets: tuple[tuple[str | None, SeriesKind, Any], ...] = (
        (velocity_out, "velocity", vel),
        (displacement_out, "displacement", disp),
    )
    for target, kind, values in targets:
        if target is None:
            continue
        if not bool(np.all(np.isfinite(values))):
            raise ResultsError(f"{res.path}: case {record_id} holds no track {kind}")
        title_k = title.replace("lateral acceleration", f"lateral {kind}", 1)
        written[kind] = str(write_peer_series(target, values * 100.0, dt, kind, title=title_k))
    stored = {m: float(res.measure_values[i, j, k, q]) for q, m in enumerate(res.measures)}
    if as_json:
        print_json(
            {
                "path": str(path),
                "files": written,
                "record": record_id,
                "speed_kmh": float(res.speeds_kmh[j]),
                "period_s": float(res.periods_s[k]),
                "npts": int(accel.size),
                "dt_s": dt,
                "limit_pga_g": float(res.limit_pga_g[i, j, k]),
                "max_qp_at_limit": float(res.max_qp_at_limit[i, j, k]),
                "measures": stored,
                "units": {m: res.units.get(m, "") for m in res.measures},
            }
        )
        return
    info(
        f"wrote {path}: {accel.size} samples at dt = {dt:g} s, peak "
        f"{float(abs(accel).max()) / G_MPS2:.4g} g (limit PGA {res.limit_pga_g[i, j, k]:.4g} g, "
        f"max Q/P {res.max_qp_at_limit[i, j, k]:.3f})"
    )
    for kind in ("velocity", "displacement"):
        if kind in written:
            info(f"wrote {written[kind]}: the track {kind}")
    vd = (
        f" --velocity {written['velocity']} --displacement {written['displacement']}"
        if "velocity" in written and "displacement" in written
        else ""
    )
    info(
        f"check it with: rq check {path}{vd} --period {period_s:g} --speed {speed_kmh:g} "
        f"--results {res.path}"
    )


# --- rq plot -------------------------------------------------------------------------------


def selection_chart_data(res: StudyResults) -> tuple[list[Any], str, Any]:
    """:func:`railquake_cli.report.documents.selection_chart_data`, its warning printed."""
    return _selection_chart_data(res, on_warning=warn)


def _own_figures(folder: Path, names: list[str]) -> list[Path]:
    """The figure files in ``folder`` an earlier `rq plot` wrote (matplotlib's signature in
    their first or last bytes): replaced without --force; any other existing file is not."""
    own = []
    for name in names:
        path = folder / name
        try:
            with open(path, "rb") as fh:
                head = fh.read(8192)
                fh.seek(max(path.stat().st_size - 8192, 0))
                tail = fh.read(8192)
        except OSError:
            continue
        if b"matplotlib" in (head + tail).lower():
            own.append(path)
    return own


@click.command("plot", epilog=PLOT_EXAMPLE)
@click.argument("results", metavar="RESULTS")
@click.option(
    "--out",
    "out_dir",
    required=True,
    metavar="DIR",
    help="Folder for the figures (created if needed).",
)
@click.option(
    "--fragility-speed",
    type=float,
    default=None,
    metavar="V",
    help="Studied speed of the fragility figure [km/h] (default: the middle one).",
)
@click.option(
    "--fragility-period",
    type=float,
    default=None,
    metavar="T",
    help="Studied period of the fragility figure [s] (default: the middle one).",
)
@click.option(
    "--format",
    "formats",
    default="png,pdf",
    show_default=True,
    help="Comma-separated file formats.",
)
@max_bands_option
@force_option
@json_option
def plot_command(
    results: str,
    out_dir: str,
    fragility_speed: float | None,
    fragility_period: float | None,
    formats: str,
    max_bands: int,
    force: bool,
    as_json: bool,
) -> None:
    """Draw the study's figures: record selection, COV vs speed (Fig. 7), ranking heat map
    (Fig. 8), band limits vs period (Fig. 9), fragility curves of one case.

    Files written to DIR: selection, cov, ranking, limits, fragility, each as PNG and PDF
    (--format). The fragility case is (--fragility-speed, --fragility-period), by default the
    middle studied speed and period, for that period's band measure.
    """
    from railquake_cli.reduce.limits import locate_period, locate_speed
    from railquake_cli.report import plots

    fmts = tuple(f.strip().lower() for f in formats.split(",") if f.strip())
    bad = [f for f in fmts if f not in ("png", "pdf", "svg")]
    if bad or not fmts:
        raise InputError(f"--format {formats!r}: expected a comma-separated list of png, pdf, svg")
    figure_dir = Path(out_dir)
    if figure_dir.exists() and not figure_dir.is_dir():
        raise InputError(f"--out {out_dir}: is a file, expected a folder for the figures")
    own = _own_figures(figure_dir, [f"{n}.{f}" for n in plots.FIGURE_NAMES for f in fmts])
    for name in plots.FIGURE_NAMES:
        for fmt in fmts:
            guard_output(
                figure_dir / f"{name}.{fmt}", "--out", force=force, own=own, make_parent=True
            )
    res = load_results(results)
    red = reduce_results(res, max_bands=max_bands, n_bootstrap=2000, seed=0)
    speeds, periods = red.cov.speeds_kmh, red.cov.periods_s
    jv = len(speeds) // 2
    kt = len(periods) // 2
    if fragility_speed is not None:
        try:
            sp = locate_speed(speeds, fragility_speed)
        except InputError:
            sp = None
        if sp is None or not sp.studied:
            raise InputError(
                f"--fragility-speed {fragility_speed:g}: not a studied speed "
                f"({', '.join(f'{v:g}' for v in speeds)} km/h)"
            )
        jv = sp.lower_index
    if fragility_period is not None:
        try:
            pt = locate_period(periods, fragility_period)
        except InputError:
            pt = None
        if pt is None or pt.interpolated:
            raise InputError(
                f"--fragility-period {fragility_period:g}: not a studied period "
                f"({', '.join(f'{t:g}' for t in periods)} s)"
            )
        kt = pt.lower_index
    points, distance_label, bins = selection_chart_data(res)
    written = plots.write_figures(
        Path(out_dir),
        red,
        records=points,
        bins=bins,
        distance_label=distance_label,
        fragility_case=(jv, kt),
        formats=fmts,
        title=res.name,
        subtitle=plots.study_caption(res.name, [r.source for r in res.records]),
    )
    if as_json:
        print_json({"out": str(out_dir), "files": [str(p) for p in written]})
        return
    for p in written:
        click.echo(str(p))


def _exclusive(**flags: bool) -> None:
    on = [name for name, value in flags.items() if value]
    if len(on) > 1:
        names = ", ".join("--" + n.removeprefix("as_") for n in on)
        raise click.UsageError(f"{names}: choose one output format")


def register(group: click.Group) -> None:
    """Add this module's commands to the ``rq`` group."""
    for command in (rank_command, limits_command, check_command, track_command, plot_command):
        group.add_command(command)
