"""The study's ground-motion input beyond the records themselves (DESIGN §2.7): each record's
vertical component (``ground.vertical: record``) and the given motions of the supports
(``ground.spatial.support_records``), resolved when the study is read so that a missing or
misnamed file is refused at its key before anything runs."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from railquake_cli.errors import InputError

if TYPE_CHECKING:
    from railquake_cli.study.config import StudyConfig, StudyRecord
    from railquake_cli.study.yamlmap import Source

SUPPORT_INDEX = re.compile(r"(\d+)$")
"""A support's file is named by its index: the digits that end its name's stem (``S07.AT2``,
``pier-7.at2``)."""


def pair_verticals(
    config: StudyConfig, records: Sequence[StudyRecord], src: Source, base_dir: Path
) -> tuple[tuple[StudyRecord, ...], tuple[str, ...]]:
    """Each record with the vertical component of its recording (``ground.vertical: record``;
    :meth:`~railquake_cli.records.PeerFolderSource.vertical_of`), or the records left out for
    having none (``ground.missing_vertical: skip``)."""
    from railquake_cli.records import open_source

    sources: dict[tuple[str, str | None], Any] = {}
    out: list[StudyRecord] = []
    skipped: list[str] = []
    entry_of = {e.source: n for n, e in enumerate(config.records)}
    for r in records:
        n = entry_of.get(r.source, 0)
        entry = config.records[n]
        where: tuple[str | int, ...] = ("records", n)
        if entry.ids is not None and r.meta.id in entry.ids:
            where = (*where, "ids", entry.ids.index(r.meta.id))
        key = (r.source, entry.catalogue)
        try:
            if key not in sources:
                sources[key] = open_source(r.source, catalogue=entry.catalogue, base_dir=base_dir)
            finder = getattr(sources[key], "vertical_of", None)
            vid = finder(r.meta) if finder is not None else None
        except InputError as exc:
            raise src.error(where, str(exc)) from None
        if vid is None:
            if config.ground.missing_vertical == "skip":
                skipped.append(f"{r.source}/{r.meta.id}")
                continue
            raise src.error(
                where,
                f"record {r.meta.id} of {r.source} has no vertical component of its recording "
                "(ground.vertical: record); expected the vertical's file beside it (PEER names it "
                "…-UP, …-V, …DWN, …UD), or ground.missing_vertical: skip",
            )
        out.append(dataclasses.replace(r, vertical_id=vid))
    if not out:
        raise src.error(
            ("ground", "missing_vertical"),
            "every record was left out for having no vertical component; expected records "
            "whose sources hold the verticals of their recordings",
        )
    return tuple(out), tuple(skipped)


def resolve_support_records(
    config: StudyConfig, records: Sequence[StudyRecord], src: Source, base_dir: Path
) -> tuple[StudyRecord, ...]:
    """Each record with its supports' given motions (``ground.spatial.support_records: DIR``):
    ``DIR/<record id>/`` holds one PEER AT2 file per support 0 … n_spans, each named by its
    index (:data:`SUPPORT_INDEX`); the bridge's ``n_spans`` must be given, since the files fix
    the supports. The samples are read and checked against the record when it is loaded
    (``study.plan.load_records``)."""
    key = ("ground", "spatial", "support_records")
    n_spans = config.bridge.get("n_spans")
    if not isinstance(n_spans, int) or isinstance(n_spans, bool):
        raise src.error(
            key,
            "given support records need the bridge's spans fixed: expected bridge.n_spans "
            "(the supports are its n_spans + 1, abutments included)",
        )
    folder = (base_dir / str(config.ground.spatial.support_records)).resolve()
    if not folder.is_dir():
        raise src.error(key, f"{folder}: not a folder; expected DIR/<record id>/ per record")
    out: list[StudyRecord] = []
    for r in records:
        d = folder / r.meta.id
        files = sorted(p for p in d.glob("*") if p.suffix.lower() == ".at2") if d.is_dir() else []
        if not files:
            raise src.error(
                key,
                f"{d}: no support records for record {r.meta.id}; expected one AT2 file per "
                f"support 0 … {n_spans}, named by its index (S00.AT2 …)",
            )
        by_index: dict[int, Path] = {}
        for f in files:
            m = SUPPORT_INDEX.search(f.stem)
            if m is None:
                raise src.error(key, f"{f}: its name does not end in the support's index")
            i = int(m.group(1))
            if i in by_index:
                raise src.error(key, f"{f} and {by_index[i].name}: two files for support {i}")
            by_index[i] = f
        expected = set(range(n_spans + 1))
        if set(by_index) != expected:
            missing = sorted(expected - set(by_index))
            extra = sorted(set(by_index) - expected)
            what = f"missing support(s) {missing[:5]}" if missing else f"no support(s) {extra[:5]}"
            raise src.error(
                key,
                f"{d}: {what}; expected one file per support 0 … {n_spans} "
                f"(bridge.n_spans = {n_spans})",
            )
        out.append(
            dataclasses.replace(
                r, support_files=tuple(str(by_index[i]) for i in range(n_spans + 1))
            )
        )
    return tuple(out)


def support_accelerations(record: Any, files: Sequence[str], reference: int, where: str) -> Any:
    """The given supports' accelerations [g] (n_supports, n), each padded with zeros to the
    longest; every file at the record's sample interval, the reference support's the record's
    own samples (zeros after them allowed). Raises RecordError naming the file otherwise."""
    import numpy as np

    from railquake_cli.errors import RecordError
    from railquake_cli.records.at2 import read_at2

    rows = []
    for i, f in enumerate(files):
        try:
            rec = read_at2(f)
        except InputError as exc:
            raise RecordError(f"{where}: support {i}: {exc}") from None
        if abs(rec.dt_s - record.dt_s) > 1e-9 * record.dt_s:
            raise RecordError(
                f"{where}: support {i}'s {f} is sampled at dt = {rec.dt_s} s, the record at "
                f"{record.dt_s} s; expected every support at the record's step"
            )
        rows.append(np.asarray(rec.accel_g, dtype=np.float64))
    ref = rows[reference]
    own = np.asarray(record.accel_g, dtype=np.float64)
    peak = float(np.max(np.abs(own)))
    if (
        ref.size < own.size
        or float(np.max(np.abs(ref[: own.size] - own))) > 1e-9 * peak
        or (ref.size > own.size and float(np.max(np.abs(ref[own.size :]))) > 0.0)
    ):
        raise RecordError(
            f"{where}: the reference support {reference}'s {files[reference]} is not the record's "
            "motion; expected the study's record at the reference support (the middle span's "
            "left support, n_spans // 2)"
        )
    n = max(r.size for r in rows)
    out = np.zeros((len(rows), n))
    for i, r in enumerate(rows):
        out[i, : r.size] = r
    return out
