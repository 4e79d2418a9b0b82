"""The study's ground-motion input beyond the records themselves (DESIGN §2.7): each record's
vertical component (``ground.vertical: record``) and the given motions of the supports
(``ground.spatial.support_records``), resolved when the study is read so that a missing or
misnamed file is refused at its key before anything runs."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from pydantic import Field, model_validator

from railquake_cli.errors import InputError
from railquake_cli.study.strict import StrictModel

if TYPE_CHECKING:
    from railquake_cli.study.config import StudyConfig, StudyRecord
    from railquake_cli.study.yamlmap import Source

# --------------------------------------------------------------------------------------------
# the ground: section of the study file


class SpatialConfig(StrictModel):
    """``ground.spatial``: the transverse motion varying along the bridge (DESIGN §2.7)."""

    apparent_velocity_mps: float | None = Field(default=None, gt=0)
    """The wave's apparent velocity along the bridge [m/s]; null: every support at once."""
    wave_direction: Literal["with_train", "against_train"] = "with_train"
    coherency: Literal["none", "harichandran-vanmarcke", "luco-wong"] = "none"
    seed: int = Field(default=0, ge=0, le=2**32 - 1)
    """The conditional simulation's seed (with a coherency model)."""
    window: Literal["train", "reference"] = "train"
    """Under a travelling wave, the criterion window as the train meets the record's window
    (``train``) or the record's window at the reference support (``reference``)."""
    support_records: str | None = Field(default=None, min_length=1)
    """A folder of given support motions (a site-response analysis): ``DIR/<record id>/`` with
    one AT2 file per support, named by its index (``study.ground``)."""

    @model_validator(mode="after")
    def _given_or_generated(self) -> SpatialConfig:
        if self.support_records is not None and (
            self.apparent_velocity_mps is not None or self.coherency != "none"
        ):
            raise ValueError(
                "support_records gives every support's motion: expected no "
                "apparent_velocity_mps or coherency beside it"
            )
        return self

    def spatial_input(self) -> Any:
        """The model's ``SpatialInput`` for this section (None for the uniform input)."""
        if self.uniform:
            return None
        from railquake_cli.model.spatial_input import SpatialInput

        return SpatialInput(
            self.apparent_velocity_mps,
            self.wave_direction,
            self.coherency,
            self.seed,
            window=self.window,
            given=self.support_records is not None,
        )

    @property
    def uniform(self) -> bool:
        """Whether this is the uniform input (the record at every support at once)."""
        return (
            self.apparent_velocity_mps is None
            and self.coherency == "none"
            and self.support_records is None
        )


class GroundConfig(StrictModel):
    """What reaches the bridge (DESIGN §2.7): the transverse component at every support, and
    with ``vertical: record`` the vertical of the same recording beside it (uniform vertical
    support motion, scaled by the horizontal's factor)."""

    vertical: Literal["none", "record"] = "none"
    vertical_scale: float = Field(default=1.0, gt=0, le=5)
    """Multiplies the recording's vertical (1: as recorded; e.g. a code's V/H over the
    recording's own)."""
    missing_vertical: Literal["error", "skip"] = "error"
    spatial: SpatialConfig = SpatialConfig()
    """A record whose source holds no vertical of its recording: an error at its line, or left
    out of the study (named in a warning when the run starts)."""


# --------------------------------------------------------------------------------------------
# resolving it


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
