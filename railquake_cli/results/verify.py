"""``rq verify``: read every array and attribute of a results file and say, per case, whether
its data is intact (docs/results-format.md, "Integrity").

Every dataset is read block by block along its chunks over the case axes (record, speed,
period), so a damaged chunk (a failed fletcher32 checksum, a chunk that does not decompress)
is pinned to the cases it holds; every attribute of every object is read; the arrays written
once (``axes/``, ``records/``) are compared with their stored sha256; the case states and the
stored values are checked by the readers' own rules (:func:`~railquake_cli.results.integrity.check_states`,
:func:`~railquake_cli.results.integrity.value_problems`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from railquake_cli.errors import ResultsError
from railquake_cli.results.integrity import (
    damage_reason,
    digest_problems,
    layout_problems,
    read_dataset,
    value_problems,
)
from railquake_cli.results.reader import open_read, read_header, read_results
from railquake_cli.results.schema import STATE_NAMES


@dataclass(frozen=True)
class CaseDamage:
    """What is wrong with one case: the arrays (``cases/track_accel_mps2``) and why."""

    index: tuple[int, int, int]
    problems: tuple[tuple[str, str], ...]  # (array, why)


@dataclass(frozen=True)
class VerifyReport:
    """The outcome of :func:`verify_results`."""

    path: Path
    format_version: int
    checksums: bool  # the case arrays carry fletcher32 checksums (files from issue 25 on)
    record_hashes: bool
    cases_total: int
    record_ids: tuple[str, ...]
    speeds_kmh: tuple[float, ...]
    periods_s: tuple[float, ...]
    state: Any  # (n_rec, n_v, n_T) int8, or None when unreadable
    damaged: tuple[CaseDamage, ...]
    file_problems: tuple[tuple[str, str], ...] = field(default_factory=tuple)  # (what, why)

    @property
    def ok(self) -> bool:
        return not self.damaged and not self.file_problems


def verify_results(path: Path | str) -> VerifyReport:
    """Read everything in the results file ``path`` and report what is damaged.

    Raises
    ------
    ResultsError
        The file cannot be opened as a results file at all (missing, truncated, not HDF5, not a
        railquake results file, a format version this rq does not read).
    """
    path = Path(path)
    header = read_header(path)  # not ours / unreadable: ResultsError
    per_case: dict[tuple[int, int, int], list[tuple[str, str]]] = {}
    file_problems: list[tuple[str, str]] = []
    with open_read(path) as f:
        shape = tuple(int(n) for n in f["cases"]["state"].shape) if _has_state(f) else None
        checksums = bool(shape) and all(
            getattr(ds, "fletcher32", False) for ds in _datasets(f, "cases")
        )

        def visit(name: str, obj: Any) -> None:
            try:
                for key in obj.attrs:
                    obj.attrs[key]  # noqa: B018 - reading it is the check
            except (OSError, RuntimeError, KeyError, ValueError, TypeError):
                file_problems.append((f"{name} (attributes)", "unreadable"))
            if not hasattr(obj, "shape"):
                return
            for cases, why in _read_blocks(obj, shape if name.startswith("cases/") else None):
                if cases is None:
                    file_problems.append((name, why))
                else:
                    for idx in cases:
                        per_case.setdefault(idx, []).append((name, why))

        try:
            for key in f.attrs:
                f.attrs[key]  # noqa: B018
        except (OSError, RuntimeError, KeyError, ValueError, TypeError):
            file_problems.append(("/ (attributes)", "unreadable"))
        try:
            f.visititems(visit)
        except (OSError, RuntimeError, KeyError) as exc:  # the structure itself is damaged
            file_problems.append(("(file structure)", str(exc).splitlines()[0] if str(exc) else ""))
        for name in digest_problems(f):
            file_problems.append((name, "checksum mismatch"))
        layout = layout_problems(f)  # a dataset of another kind or shape, or a missing one
        file_problems.extend(layout)
    res = None
    unusable = {name for name, _ in layout}  # read by no reader: not read here either
    if not unusable and (
        not file_problems or all(p[0].startswith("cases/") for p in file_problems)
    ):
        try:
            res = read_results(path, check_values=False)
        except ResultsError as exc:
            if not per_case:
                file_problems.append(("(reading the file)", str(exc).split(": ", 1)[-1]))
    state = None
    if res is not None:
        state = res.state
        for p in value_problems(res):
            per_case.setdefault(p.index, []).append((p.array, p.what))
    elif shape is not None and "cases/state" not in unusable:
        try:
            with open_read(path) as f:
                state = np.asarray(read_dataset(path, f["cases"]["state"]), dtype=np.int8)
        except (OSError, RuntimeError, ResultsError):
            state = None
    if state is not None:
        unknown = ~np.isin(state, list(STATE_NAMES))
        for idx in zip(*np.nonzero(unknown), strict=True):
            ijk = (int(idx[0]), int(idx[1]), int(idx[2]))
            per_case.setdefault(ijk, []).append(
                ("cases/state", f"unknown state code {int(state[ijk])}")
            )
    ids, speeds, periods = _axes(path, shape)
    return VerifyReport(
        path=path,
        format_version=int(header["format_version"]),
        checksums=checksums,
        record_hashes=header.get("record_sha256") is not None,
        cases_total=int(np.prod(shape)) if shape else 0,
        record_ids=ids,
        speeds_kmh=speeds,
        periods_s=periods,
        state=state,
        damaged=tuple(
            CaseDamage(idx, tuple(dict.fromkeys(per_case[idx]))) for idx in sorted(per_case)
        ),
        file_problems=tuple(dict.fromkeys(file_problems)),
    )


def _has_state(f: Any) -> bool:
    try:
        return "cases" in f and "state" in f["cases"]
    except (OSError, RuntimeError, KeyError):
        return False


def _datasets(f: Any, group: str) -> list[Any]:
    try:
        return [ds for ds in f[group].values() if hasattr(ds, "shape")] if group in f else []
    except (OSError, RuntimeError, KeyError):
        return []


def _read_blocks(ds: Any, case_shape: tuple[int, ...] | None) -> Any:
    """Read ``ds`` in blocks; yield (cases, why) for each block that fails: ``cases`` the case
    indices the block holds (a dataset over cases), None for any other dataset."""
    over_cases = (
        case_shape is not None
        and len(ds.shape) >= 3
        and tuple(ds.shape[:3]) == tuple(case_shape)
        and ds.chunks is not None
    )
    if not over_cases:
        try:
            ds[()]
        except (OSError, RuntimeError, ValueError, TypeError):
            yield None, damage_reason(ds)
        return
    steps = ds.chunks[:3]
    ranges = [range(0, n, c) for n, c in zip(ds.shape[:3], steps, strict=True)]
    for start in itertools.product(*ranges):
        block = tuple(
            slice(s, min(s + c, n)) for s, c, n in zip(start, steps, ds.shape[:3], strict=True)
        )
        try:
            ds[block]
        except (OSError, RuntimeError, ValueError, TypeError):
            cases = list(itertools.product(*(range(b.start, b.stop) for b in block)))
            yield cases, damage_reason(ds)


def _axes(
    path: Path, shape: tuple[int, ...] | None
) -> tuple[tuple[str, ...], tuple[float, ...], tuple[float, ...]]:
    """Record IDs, speeds and periods as far as they can be read (placeholders otherwise)."""
    from railquake_cli.results.schema import decode_text

    n = shape or (0, 0, 0)
    ids: tuple[str, ...] = tuple(f"#{i}" for i in range(n[0]))
    speeds: tuple[float, ...] = tuple(float("nan") for _ in range(n[1]))
    periods: tuple[float, ...] = tuple(float("nan") for _ in range(n[2]))
    try:
        with open_read(path) as f:
            axes = f["axes"]
            got = tuple(decode_text(v) for v in axes["record"][()])
            ids = got if len(got) == n[0] else ids
            sp = tuple(float(v) for v in axes["speed_kmh"][()])
            speeds = sp if len(sp) == n[1] else speeds
            pe = tuple(float(v) for v in axes["period_s"][()])
            periods = pe if len(pe) == n[2] else periods
    except (OSError, RuntimeError, KeyError, ResultsError):
        pass
    return ids, speeds, periods


def case_label(report: VerifyReport, index: tuple[int, int, int]) -> str:
    """``record RSN953_a, speed 300 km/h, period 0.7 s`` (with its state when known)."""
    i, j, k = index
    state = ""
    if report.state is not None:
        code = int(report.state[index])
        state = f" ({STATE_NAMES.get(code, f'state {code}')})"
    return (
        f"record {report.record_ids[i]}, speed {report.speeds_kmh[j]:g} km/h, period "
        f"{report.periods_s[k]:g} s{state}"
    )


def report_document(report: VerifyReport) -> dict[str, Any]:
    """The report as ``rq verify --json`` prints it: one entry per case."""
    damaged = {d.index: d for d in report.damaged}
    cases = []
    n_rec, n_v, n_t = len(report.record_ids), len(report.speeds_kmh), len(report.periods_s)
    for i, j, k in itertools.product(range(n_rec), range(n_v), range(n_t)):
        d = damaged.get((i, j, k))
        state = None if report.state is None else STATE_NAMES.get(int(report.state[i, j, k]))
        cases.append(
            {
                "record": report.record_ids[i],
                "speed_kmh": report.speeds_kmh[j],
                "period_s": report.periods_s[k],
                "state": state,
                "status": "damaged" if d else "ok",
                "damaged": [{"array": a, "why": w} for a, w in d.problems] if d else [],
            }
        )
    return {
        "path": str(report.path),
        "ok": report.ok,
        "format_version": report.format_version,
        "checksums": report.checksums,
        "record_hashes": report.record_hashes,
        "cases_total": report.cases_total,
        "cases_damaged": len(report.damaged),
        "file_problems": [{"what": w, "why": y} for w, y in report.file_problems],
        "cases": cases,
    }
