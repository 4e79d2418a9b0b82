"""Rerun a committed study's failed-by-divergence cases and splice them into its export.

The harmonic and near-field studies under docs/reproduction/sensitivity/ were run before
``search.on_diverged`` existed: a case whose first run (at the 1 g bound) diverged is recorded
there as failed (``RunFailure: run diverged ...``). Their results files are not kept, so the
cases are rerun in a study restricted to their records, speeds and periods (the study file
otherwise unchanged, so under the current default ``on_diverged: unsafe``), exported with
``rq export --csv``, and spliced in here:

    python -m research.diverged.splice check COMMITTED_DIR NEW_DIR [NEW_DIR ...]
    python -m research.diverged.splice splice COMMITTED_DIR NEW_DIR [NEW_DIR ...]

``check`` compares every case the new exports share with the committed one that the committed
one does not hold as failed by divergence: the state, limit, bracket, limit mode and run count
must be the same exactly, max Q/P and every committed measure to ``RTOL`` relative (the
restriction must change nothing for a case). ``splice`` runs the check, then replaces each
committed failed-by-divergence row by the new export's row of that case, in the committed
columns (a measure stored since, e.g. PD_rel, is left out), every other row byte for byte as
it was; it refuses when a failed case is missing from the new exports or still failed there.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from pathlib import Path

RTOL = 1e-8
EXACT = ("state", "limit_pga_g", "bracket_upper_pga_g", "limit_mode", "n_evaluations")
NOT_COMPARED = ("wall_s", "message")  # a run's time; the note (counts of diverged runs)


def _key(row: dict[str, str]) -> tuple[str, float, float]:
    return (row["record"], float(row["speed_kmh"]), round(float(row["period_s"]), 6))


def failed_by_divergence(row: dict[str, str]) -> bool:
    return row["state"] == "failed" and "diverged" in row["message"]


def read(folder: Path) -> tuple[list[str], list[dict[str, str]], list[str]]:
    """The header, the rows and the rows' raw lines of ``folder``/cases.csv."""
    text = (folder / "cases.csv").read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    rows = list(csv.DictReader(io.StringIO(text)))
    header = next(csv.reader(io.StringIO(lines[0])))
    # one physical line per row (no quoted newlines in rq's export)
    if len(lines) != len(rows) + 1:
        raise SystemExit(f"{folder}/cases.csv: a row spans several lines")
    return header, rows, lines[1:]


def _close(a: str, b: str) -> bool:
    if a == b:
        return True
    if not a or not b:
        return False
    x, y = float(a), float(b)
    return math.isclose(x, y, rel_tol=RTOL, abs_tol=0.0)


def check(committed: Path, news: list[Path]) -> tuple[list[str], int]:
    """Lines of the comparison and the number of mismatching cases."""
    header, rows, _ = read(committed)
    by_key = {_key(r): r for r in rows}
    out, bad = [], 0
    for new in news:
        for r in read(new)[1]:
            c = by_key.get(_key(r))
            if c is None or failed_by_divergence(c):
                continue
            diffs = [k for k in EXACT if c[k] != r[k]]
            others = [k for k in header if k not in (*EXACT, *NOT_COMPARED, "record",
                                                     "speed_kmh", "period_s")]  # fmt: skip
            worst = 0.0
            for k in others:
                if not _close(c[k], r[k]):
                    diffs.append(k)
                elif c[k] and r[k] and float(c[k]) != 0.0:
                    worst = max(worst, abs(float(r[k]) / float(c[k]) - 1.0))
            bad += bool(diffs)
            what = "differs in " + ", ".join(diffs) if diffs else "same"
            out.append(
                f"{r['record']} {float(r['speed_kmh']):g} km/h T1 {float(r['period_s']):g} s: "
                f"{c['state']} {c['limit_pga_g']} g; {what} (largest relative difference "
                f"{worst:.1e})"
            )
    return out, bad


def splice(committed: Path, news: list[Path]) -> list[str]:
    """Replace the committed failed-by-divergence rows; returns a line per replaced case."""
    header, rows, lines = read(committed)
    new_rows: dict[tuple[str, float, float], dict[str, str]] = {}
    for new in news:
        for r in read(new)[1]:
            new_rows[_key(r)] = r
    out = []
    for i, c in enumerate(rows):
        if not failed_by_divergence(c):
            continue
        found = new_rows.get(_key(c))
        if found is None or found["state"] == "failed":
            raise SystemExit(f"{_key(c)}: not in the new exports, or failed there too")
        r = found
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow([r[k] for k in header])
        lines[i] = buf.getvalue()
        out.append(
            f"{c['record']} {float(c['speed_kmh']):g} km/h T1 {float(c['period_s']):g} s: "
            f"failed -> {r['state']} {r['limit_pga_g']} g ({r['limit_mode']}; {r['message']})"
        )
    head = (committed / "cases.csv").read_text(encoding="utf-8").splitlines(keepends=True)[0]
    (committed / "cases.csv").write_text(head + "".join(lines), encoding="utf-8")
    return out


def main(argv: list[str]) -> int:
    if len(argv) < 3 or argv[0] not in ("check", "splice"):
        print(__doc__, file=sys.stderr)
        return 2
    committed, news = Path(argv[1]), [Path(a) for a in argv[2:]]
    lines, bad = check(committed, news)
    print("\n".join(lines))
    if bad:
        print(f"{bad} case(s) differ: not spliced", file=sys.stderr)
        return 1
    if argv[0] == "splice":
        print("\n".join(splice(committed, news)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
