"""PEER ``.AT2`` acceleration files (and ``.VT2``/``.DT2`` series): a strict reader, an exact writer.

File layout (DESIGN.md §3): four header lines, then the samples in g, usually five a line,
CRLF line ends, the last line partial. Line 4 gives the count and the sample interval in one of
three variants::

    NPTS=  16396, DT=   0.005 SEC        NGA-West2
    4164  0.0100  NPTS, DT               NGA-West1
    NPTS=  4000, DT= .01000 SEC          PEER-2000 (the NGA-West2 pattern with other spacing)

The reader validates everything it can: the header is there, NPTS ≥ 1, 0 < DT < ∞, every value
is a number (Fortran ``D`` exponents and the exponent-without-``E`` form ``0.1234-100`` are
accepted), every value is finite and the number of values equals NPTS exactly. Anything else
raises :class:`~railquake_cli.errors.RecordError` with a message naming the file and the line.
No sample is ever dropped or invented.

The writer produces NGA-West2-style files with each value written as the shortest decimal that
reads back to the same float64 (``repr``), so ``read_at2(write_at2(a, dt)) == (a, dt)`` bit for
bit.

PEER velocity (``.VT2``, cm/s) and displacement (``.DT2``, cm) files have the same layout, line 3
naming the quantity and its units::

    ACCELERATION TIME SERIES IN UNITS OF G       .AT2   (g)
    VELOCITY TIME SERIES IN UNITS OF CM/S        .VT2   (cm/s; CM/SEC is read as the same unit)
    DISPLACEMENT TIME SERIES IN UNITS OF CM      .DT2   (cm)

:func:`write_peer_series` and :func:`read_peer_series` handle all three kinds with the same
validation and the same bit-exact round trip; :func:`read_at2` still refuses velocity and
displacement files.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from railquake_cli.errors import RecordError
from railquake_cli.files import write_text_atomically
from railquake_cli.records.types import Record, RecordMeta

HEADER_LINES = 4
DT_BOUNDS_S = (1e-4, 1.0)
"""Time steps a ground-motion record may have [s] (docs/records.md)."""
MAX_NPTS = 10_000_000
"""Most samples a record may have."""
MAX_ABS_VALUE = {"acceleration": 100.0, "velocity": 1e5, "displacement": 1e6}
"""Largest magnitude of a sample (g, cm/s, cm): anything beyond is not a ground motion."""
"""Number of header lines before the first sample."""

VALUES_PER_LINE = 5
"""Values per line in files written by :func:`write_at2` (as PEER files)."""

_NUM = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eEdD][+-]?\d+|[+-]\d{3})?"
"""A Fortran-style real: optional exponent with E/D, or a bare three-digit signed exponent."""

_NUM_RE = re.compile(_NUM)
_LINE_RE = re.compile(rf"[ \t]*(?:{_NUM}[ \t]+)*(?:{_NUM})?[ \t]*")
_WEST2_RE = re.compile(
    rf"^\s*NPTS\s*=\s*(?P<npts>[+-]?\d+)\s*,?\s*DT\s*=\s*(?P<dt>{_NUM})\s*(?:SEC\w*)?",
    re.IGNORECASE,
)
_WEST1_RE = re.compile(
    rf"^\s*(?P<npts>[+-]?\d+)\s*,?\s+(?P<dt>{_NUM})\s*,?\s*NPTS\s*,?\s*DT\b", re.IGNORECASE
)
_FORTRAN_RE = re.compile(r"[dD]|[\d.][+-]\d{3}")
_NONFINITE_RE = re.compile(r"[+-]?(nan|inf)", re.IGNORECASE)
_BARE_EXP_RE = re.compile(r"(\d|\.)([+-]\d{3})(?!\d)")
_DATE_RE = re.compile(r"(?<!\d)(\d{1,2})/(\d{1,2})/(\d{4}|\d{2})(?!\d)")
_RSN_RE = re.compile(r"^RSN(\d+)(?:[_\-.]|$)", re.IGNORECASE)
_NOT_ACCEL_RE = re.compile(r"\b(VELOCITY|DISPLACEMENT)\b", re.IGNORECASE)
_UNITS_RE = re.compile(r"UNITS\s+OF\s+([A-Z0-9/*.^-]+)", re.IGNORECASE)
_QUANTITY_RE = re.compile(r"\b(ACCELERATION|VELOCITY|DISPLACEMENT)\b", re.IGNORECASE)

SeriesKind = Literal["acceleration", "velocity", "displacement"]
"""The quantity of a PEER time-series file: ``.AT2`` (g), ``.VT2`` (cm/s) or ``.DT2`` (cm)."""

SERIES_KINDS: tuple[SeriesKind, ...] = get_args(SeriesKind)
"""The accepted values of :data:`SeriesKind`, in file-extension order AT2, VT2, DT2."""


@dataclass(frozen=True)
class _KindSpec:
    word: str  # the quantity as line 3 names it
    units: str  # the units as line 3 writes them
    aliases: frozenset[str]  # spellings of the same units accepted on reading (upper case)
    ext: str  # the usual file extension
    unit_text: str  # the units in messages
    plural: str  # "accelerations" etc., for messages


_KIND_SPECS: dict[str, _KindSpec] = {
    "acceleration": _KindSpec("ACCELERATION", "G", frozenset({"G"}), ".AT2", "g", "accelerations"),
    "velocity": _KindSpec(
        "VELOCITY", "CM/S", frozenset({"CM/S", "CM/SEC"}), ".VT2", "cm/s", "velocities"
    ),
    "displacement": _KindSpec(
        "DISPLACEMENT", "CM", frozenset({"CM"}), ".DT2", "cm", "displacements"
    ),
}


def _kind_spec(kind: str, where: str) -> _KindSpec:
    spec = _KIND_SPECS.get(kind) if isinstance(kind, str) else None
    if spec is None:
        raise RecordError(
            f"{where}: kind {kind!r} is not a PEER series kind; expected one of "
            + ", ".join(repr(k) for k in SERIES_KINDS)
        )
    return spec


@dataclass(frozen=True)
class At2Header:
    """What the four header lines of an AT2 file say.

    Attributes
    ----------
    npts : int
        Declared number of samples.
    dt_s : float
        Sample interval [s].
    title : str
        Line 2 (event, date, station, component).
    variant : str
        ``"NGA-West2"``, ``"NGA-West1"`` or ``"PEER-2000"`` (the NGA-West2 pattern, told apart
        by line 1, ``PEER STRONG MOTION DATABASE RECORD`` without ``NGA``).
    event, year, station, component : str, int or None
        Parsed from the title where it follows the PEER pattern, else None.
    """

    npts: int
    dt_s: float
    title: str
    variant: str
    event: str | None = None
    year: int | None = None
    station: str | None = None
    component: str | None = None


def rsn_from_name(name: str) -> int | None:
    """The record sequence number in a PEER file name (``RSN953_NORTHR_MUL009.AT2`` -> 953)."""
    match = _RSN_RE.match(Path(name).name)
    return int(match.group(1)) if match else None


def _read_text(path: Path, ext: str = ".AT2") -> str:
    try:
        if path.is_dir():
            raise RecordError(f"{path}: is a directory, expected a PEER {ext} file")
        data = path.read_bytes()
    except RecordError:
        raise
    except FileNotFoundError:
        raise RecordError(f"{path}: no such file (expected a PEER {ext} file)") from None
    except OSError as exc:
        raise RecordError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    return _decode(data, path)


def _decode(data: bytes, path: Path) -> str:
    """UTF-8 (with or without BOM), UTF-16 (with a BOM, or recognised by its zero bytes), else
    Latin-1; a file of zero bytes that is none of these is refused with what to do."""
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        encodings: tuple[str, ...] = ("utf-16",)
    elif data[:400].count(0) * 4 >= len(data[:400]) > 0:  # every other byte zero: UTF-16
        head = data[:400]
        even, odd = head[0::2].count(0), head[1::2].count(0)
        encodings = ("utf-16-le",) if odd > even else ("utf-16-be",)
    else:
        encodings = ("utf-8-sig",)
    for encoding in encodings:
        try:
            text = data.decode(encoding)
        except UnicodeDecodeError:
            continue
        if encoding == "utf-8-sig" or "\x00" not in text:
            return text
    if encodings != ("utf-8-sig",):
        raise RecordError(
            f"{path}: UTF-16 text that does not decode (or binary data); save it as "
            "ASCII/UTF-8 text"
        )
    return data.decode("latin-1")


_LINE_END_RE = re.compile(r"\r*\n|\r")


def _split_lines(text: str) -> list[str]:
    # Only CR, LF, CRLF and CR CR LF (some PEER downloads) end lines (str.splitlines would also
    # split on \f, \x1c, \u2028 ...).
    return _LINE_END_RE.split(text)


def _shorten(text: str, n: int = 40) -> str:
    text = text.strip()
    return repr(text if len(text) <= n else text[:n] + "…")


def _to_float(token: str) -> float:
    token = token.replace("d", "e").replace("D", "e")
    if "e" not in token and "E" not in token:
        token = _BARE_EXP_RE.sub(r"\1e\2", token)
    return float(token)


def _parse_title(title: str) -> tuple[str | None, int | None, str | None, str | None]:
    """(event, year, station, component) from a PEER title line, None where it does not parse.

    NGA-West2: ``Northridge-01, 1/17/1994, Beverly Hills - 14145 Mulhol, 9``;
    NGA-West1 and PEER-2000: ``NORTHRIDGE 01/17/94 1231, BEVERLY HILLS - 14145 MULHOL, 009``.
    Two-digit years are read as 19yy for yy ≥ 30, else 20yy.
    """
    parts = [p.strip() for p in title.split(",")]
    for i, part in enumerate(parts):
        match = _DATE_RE.search(part)
        if match is None:
            continue
        year_text = match.group(3)
        year = int(year_text)
        if len(year_text) == 2:
            year += 1900 if year >= 30 else 2000
        event_bits = [*parts[:i], part[: match.start()].strip()]
        event = ", ".join(b for b in event_bits if b) or None
        rest = [p for p in parts[i + 1 :]]
        component = rest[-1] if len(rest) >= 2 and rest[-1] else None
        station = ", ".join(rest[:-1]) if len(rest) >= 2 else (rest[0] if rest else None)
        return event, year, station or None, component
    return None, None, None, None


def _check_line3(units_line: str, kind: str, where: str) -> None:
    """Refuse a line 3 that does not name the quantity ``kind`` in its PEER units."""
    spec = _KIND_SPECS[kind]
    if kind == "acceleration":
        # read_at2's rule, kept as it was: lenient where line 3 names nothing.
        if _NOT_ACCEL_RE.search(units_line) and "ACCELERATION" not in units_line.upper():
            raise RecordError(
                f"{where}: line 3: {_shorten(units_line)} is not an acceleration history "
                "(expected an .AT2 file, acceleration in g)"
            )
        units = _UNITS_RE.search(units_line)
        if units and units.group(1).upper().rstrip(".") != "G":
            raise RecordError(
                f"{where}: line 3: acceleration in units of {units.group(1)}, expected units of G"
            )
        return
    expected = f"{spec.word} TIME SERIES IN UNITS OF {spec.units}"
    named = {m.upper() for m in _QUANTITY_RE.findall(units_line)}
    if named != {spec.word}:
        raise RecordError(
            f"{where}: line 3: {_shorten(units_line)} is not a {kind} history "
            f"(expected a {spec.ext} file, {kind} in {spec.unit_text}: line 3 like {expected!r})"
        )
    units = _UNITS_RE.search(units_line)
    if units is None:
        raise RecordError(
            f"{where}: line 3: {_shorten(units_line)} does not give the units; expected "
            f"{expected!r}"
        )
    if units.group(1).upper().rstrip(".") not in spec.aliases:
        raise RecordError(
            f"{where}: line 3: {kind} in units of {units.group(1)}, expected units of {spec.units}"
        )


def _parse_header(lines: list[str], where: str, kind: str = "acceleration") -> At2Header:
    spec = _KIND_SPECS[kind]
    nonblank = sum(1 for line in lines if line.strip())
    if nonblank == 0:
        raise RecordError(f"{where}: file is empty, expected a PEER {spec.ext} file")
    n_lines = len(lines) - (1 if lines and lines[-1] == "" else 0)
    if n_lines < HEADER_LINES:
        raise RecordError(
            f"{where}: line {n_lines}: missing header, the file ends after {n_lines} line"
            f"{'s' if n_lines != 1 else ''}; expected 4 header lines, line 4 like "
            "'NPTS=  16396, DT=   0.005 SEC', then the values"
        )
    if not lines[HEADER_LINES - 1].strip():
        raise RecordError(
            f"{where}: line 4: missing header, line 4 is blank; expected it like "
            "'NPTS=  16396, DT=   0.005 SEC'"
        )
    _check_line3(lines[2], kind, where)
    line4 = lines[HEADER_LINES - 1]
    match = _WEST2_RE.match(line4)
    nga = "NGA" in lines[0].upper() or "STRONG MOTION" not in lines[0].upper()
    variant = "NGA-West2" if nga else "PEER-2000"
    if match is None:
        match = _WEST1_RE.match(line4)
        variant = "NGA-West1"
    if match is None:
        raise RecordError(
            f"{where}: line 4: {_shorten(line4)} is not an NPTS/DT header; expected "
            "'NPTS=  16396, DT=   0.005 SEC' or '4164  0.0100  NPTS, DT'"
        )
    npts = int(match.group("npts"))
    dt = _to_float(match.group("dt"))
    if npts < 1:
        raise RecordError(f"{where}: line 4: NPTS = {npts}, expected at least 1 sample")
    if not (math.isfinite(dt) and dt > 0):
        raise RecordError(f"{where}: line 4: DT = {match.group('dt')}, expected a time step > 0 s")
    title = lines[1].strip()
    event, year, station, component = _parse_title(title)
    return At2Header(npts, dt, title, variant, event, year, station, component)


def _parse_body(
    lines: list[str], npts: int, where: str, kind: str = "acceleration"
) -> NDArray[np.float64]:
    spec = _KIND_SPECS[kind]
    body = lines[HEADER_LINES:]
    counts = np.zeros(len(body), dtype=np.int64)
    tokens: list[str] = []
    for i, line in enumerate(body):
        if _LINE_RE.fullmatch(line) is None:
            lineno = i + HEADER_LINES + 1
            for token in line.split():
                if _NUM_RE.fullmatch(token) is None:
                    what = "a finite number" if _NONFINITE_RE.match(token) else "a number"
                    raise RecordError(
                        f"{where}: line {lineno}: {_shorten(token)} is not {what} "
                        f"(expected {kind} values in {spec.unit_text})"
                    )
            raise RecordError(
                f"{where}: line {lineno}: unreadable characters in {_shorten(line)} "
                "(expected numbers separated by blanks)"
            )
        parts = line.split()
        counts[i] = len(parts)
        tokens.extend(parts)
    n = len(tokens)
    if n != npts:
        filled = np.flatnonzero(counts)
        if filled.size == 0:
            held = "no values follow the header"
        else:
            first = int(filled[0]) + HEADER_LINES + 1
            last = int(filled[-1]) + HEADER_LINES + 1
            lines_text = f"line {first} holds" if first == last else f"lines {first}-{last} hold"
            held = f"{lines_text} {n} value{'' if n == 1 else 's'}"
        raise RecordError(
            f"{where}: line 4 declares NPTS = {npts} but {held} "
            f"({'missing' if n < npts else 'extra'} samples: the file is truncated or corrupt)"
        )
    fortran = any(_FORTRAN_RE.search(line) for line in body)
    convert = _to_float if fortran else float
    values = np.fromiter(map(convert, tokens), dtype=np.float64, count=n)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        k = int(bad[0])
        line_index = int(np.searchsorted(np.cumsum(counts), k, side="right"))
        raise RecordError(
            f"{where}: line {line_index + HEADER_LINES + 1}: value {tokens[k]!r} overflows to "
            f"{values[k]}; expected finite {spec.plural} in {spec.unit_text}"
        )
    return values


def _check_ground_motion(
    header: At2Header, values: NDArray[np.float64] | None, lines: list[str], where: str, kind: str
) -> None:
    """Refuse what a file may hold but no ground motion is (docs/records.md, Bounds): a time
    step outside DT_BOUNDS_S, more than MAX_NPTS samples, a sample beyond MAX_ABS_VALUE. The
    files rq reads are checked; :func:`parse_at2` itself reads any finite values exactly."""
    if not DT_BOUNDS_S[0] <= header.dt_s <= DT_BOUNDS_S[1]:
        raise RecordError(
            f"{where}: line 4: DT = {header.dt_s:g} s, outside {DT_BOUNDS_S[0]:g} to "
            f"{DT_BOUNDS_S[1]:g} s; expected the time step of a ground-motion record"
        )
    if header.npts > MAX_NPTS:
        raise RecordError(
            f"{where}: line 4: NPTS = {header.npts}, expected at most {MAX_NPTS} samples"
        )
    if values is None:
        return
    spec = _KIND_SPECS[kind]
    limit = MAX_ABS_VALUE[kind]
    big = np.flatnonzero(np.abs(values) > limit)
    if big.size:
        k = int(big[0])
        seen, lineno = 0, HEADER_LINES
        for line in lines[HEADER_LINES:]:
            lineno += 1
            seen += len(line.split())
            if seen > k:
                break
        raise RecordError(
            f"{where}: line {lineno}: value {values[k]:g} is beyond ±{limit:g} {spec.unit_text}; "
            f"expected {spec.plural} of a ground motion in {spec.unit_text}"
        )


def parse_at2(text: str, where: str = "<string>") -> tuple[At2Header, NDArray[np.float64]]:
    """Parse the text of an AT2 file.

    Parameters
    ----------
    text : str
        The whole file.
    where : str
        How to name the file in error messages.

    Returns
    -------
    header : At2Header
    accel_g : ndarray, shape (npts,)
        Acceleration [g].

    Raises
    ------
    RecordError
        For any malformed input; the message names ``where`` and the line.
    """
    return _parse_series(text, where, "acceleration")


def _parse_series(text: str, where: str, kind: str) -> tuple[At2Header, NDArray[np.float64]]:
    lines = _split_lines(text)
    header = _parse_header(lines, where, kind)
    return header, _parse_body(lines, header.npts, where, kind)


def _meta_from_header(path: Path, header: At2Header, source: str | None) -> RecordMeta:
    return RecordMeta(
        id=path.stem,
        source=source if source is not None else f"peer:{path.parent}",
        dt_s=header.dt_s,
        npts=header.npts,
        rsn=rsn_from_name(path.name),
        event=header.event,
        year=header.year,
        station=header.station,
        component=header.component,
        title=header.title,
        path=str(path),
    )


def read_at2_header(path: str | os.PathLike[str], source: str | None = None) -> RecordMeta:
    """Read only the header of an AT2 file (fast; the samples are not parsed or checked).

    Parameters
    ----------
    path : path-like
        The ``.AT2`` file.
    source : str, optional
        The source spec to record in the metadata (default ``peer:<its folder>``).
    """
    p = Path(path)
    lines = _split_lines(_read_text(p))
    header = _parse_header(lines, str(p))
    _check_ground_motion(header, None, lines, str(p), "acceleration")
    return _meta_from_header(p, header, source)


def read_at2(
    path: str | os.PathLike[str], source: str | None = None, *, check_bounds: bool = True
) -> Record:
    """Read a PEER ``.AT2`` file (any of the three header variants), validating it fully.

    Parameters
    ----------
    path : path-like
        The ``.AT2`` file.
    source : str, optional
        The source spec to record in the metadata (default ``peer:<its folder>``).

    Returns
    -------
    Record
        ``meta.id`` is the file stem, ``meta.rsn`` the RSN in the file name (if any),
        ``accel_g`` the samples [g].

    Raises
    ------
    RecordError
        Missing or unreadable file, a directory, missing header, NPTS < 1, DT ≤ 0, a value that
        is not a finite number, or a count that differs from NPTS; the message names the file
        and the line. With ``check_bounds`` (the default) also a DT, NPTS or sample no ground
        motion has (DT_BOUNDS_S, MAX_NPTS, MAX_ABS_VALUE; docs/records.md); without, any
        finite values are read exactly.
    """
    p = Path(path)
    lines = _split_lines(_read_text(p))
    header = _parse_header(lines, str(p))
    values = _parse_body(lines, header.npts, str(p))
    if check_bounds:
        _check_ground_motion(header, values, lines, str(p), "acceleration")
    return Record(_meta_from_header(p, header, source), values)


def read_peer_series(
    path: str | os.PathLike[str], kind: SeriesKind, *, check_bounds: bool = True
) -> tuple[NDArray[np.float64], float, str]:
    """Read a PEER time-series file of the given kind (``.AT2``, ``.VT2`` or ``.DT2``).

    The layout and the validation are those of :func:`read_at2` (any of the three header
    variants; NPTS ≥ 1, 0 < DT < ∞, every value a finite number, exactly NPTS values). Line 3
    must also name the quantity ``kind`` and its PEER units: ``... IN UNITS OF CM/S`` (or
    ``CM/SEC``) for velocity, ``... IN UNITS OF CM`` for displacement. For acceleration the rule
    of :func:`read_at2` applies (a line 3 naming velocity or displacement, or units other than
    G, is refused).

    Parameters
    ----------
    path : path-like
        The file.
    kind : {"acceleration", "velocity", "displacement"}
        The quantity the file must hold.

    Returns
    -------
    values : ndarray, shape (npts,)
        The samples in the file's units: acceleration [g], velocity [cm/s] or
        displacement [cm].
    dt_s : float
        Sample interval [s].
    title : str
        Header line 2 (PEER: ``event, date, station, component``), stripped.

    Raises
    ------
    RecordError
        An unknown ``kind``; a missing or unreadable file; a line 3 naming another quantity or
        other units (the message names the file, line 3 and what was expected); or any of the
        faults :func:`read_at2` refuses. The message names the file and the line.
    """
    p = Path(path)
    spec = _kind_spec(kind, str(p))
    lines = _split_lines(_read_text(p, spec.ext))
    header = _parse_header(lines, str(p), kind)
    values = _parse_body(lines, header.npts, str(p), kind)
    if check_bounds:
        _check_ground_motion(header, values, lines, str(p), kind)
    return values, header.dt_s, header.title


def _format_series(values_in: ArrayLike, dt_s: float, kind: str, title: str, where: str) -> str:
    spec = _kind_spec(kind, where)
    try:
        values = np.asarray(values_in, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise RecordError(f"{where}: {spec.plural} are not numbers ({exc})") from None
    if values.ndim != 1 or values.size == 0:
        raise RecordError(f"{where}: expected a non-empty 1-D {kind} array, got {values.shape}")
    if not np.all(np.isfinite(values)):
        k = int(np.flatnonzero(~np.isfinite(values))[0])
        raise RecordError(f"{where}: sample {k} is {values[k]}, expected finite values")
    dt = float(dt_s)
    if not (math.isfinite(dt) and dt > 0):
        raise RecordError(f"{where}: DT = {dt_s!r}, expected a time step > 0 s")
    title_line = " ".join(str(title).split()) or "railquake export"
    texts = [repr(v) for v in values.tolist()]
    lines = [
        "PEER NGA STRONG MOTION DATABASE RECORD",
        title_line,
        f"{spec.word} TIME SERIES IN UNITS OF {spec.units}",
        f"NPTS= {values.size:6d}, DT= {dt!r} SEC",
    ]
    for i in range(0, len(texts), VALUES_PER_LINE):
        lines.append("".join(f"{v:>25s}" for v in texts[i : i + VALUES_PER_LINE]))
    return "\r\n".join(lines) + "\r\n"


def format_at2(
    accel_g: ArrayLike,
    dt_s: float,
    title: str = "railquake export",
    where: str = "<AT2 output>",
) -> str:
    """The text of an NGA-West2-style AT2 file (CRLF line ends), exact to the last bit.

    Raises
    ------
    RecordError
        If ``accel_g`` is not a non-empty 1-D array of finite numbers or ``dt_s`` is not > 0.
    """
    return _format_series(accel_g, dt_s, "acceleration", title, where)


def write_peer_series(
    path: str | os.PathLike[str],
    values: ArrayLike,
    dt_s: float,
    kind: SeriesKind,
    title: str = "railquake export",
) -> Path:
    """Write a time series as an NGA-West2-style PEER ``.AT2``, ``.VT2`` or ``.DT2`` file.

    Four header lines (line 3 e.g. ``VELOCITY TIME SERIES IN UNITS OF CM/S``), line 4
    ``NPTS= n, DT= dt SEC``, five values a line, CRLF line ends. Each value is written as the
    shortest decimal that reads back to the same float64, so :func:`read_peer_series` returns
    exactly ``values`` and ``dt_s``. The file name is not checked against ``kind``.

    Parameters
    ----------
    path : path-like
        Output file (replaced: written beside it, then renamed over it).
    values : array_like, shape (n,)
        The samples, finite, n ≥ 1: acceleration [g], velocity [cm/s] or displacement [cm],
        as ``kind`` says.
    dt_s : float
        Sample interval [s], > 0.
    kind : {"acceleration", "velocity", "displacement"}
        The quantity; sets line 3 and the units.
    title : str
        Header line 2 (PEER: ``event, date, station, component``); newlines become blanks.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    RecordError
        An unknown ``kind``, ``values`` not a non-empty 1-D array of finite numbers, ``dt_s``
        not > 0; nothing is written.
    InputError, RunFailure
        The file cannot be written (``railquake_cli.files.write_error``: a read-only folder, a
        full disk); an existing file of that name is left as it was.
    """
    p = Path(path)
    text = _format_series(values, dt_s, kind, title, where=str(p))
    return write_text_atomically(p, text)  # beside the file, renamed into place


def peer_series_text(
    values: ArrayLike, dt_s: float, kind: str, title: str, where: str = "series"
) -> str:
    """The text :func:`write_peer_series` writes (``where`` names the file in its errors), for
    a caller that writes several files together (``railquake_cli.files``)."""
    return _format_series(values, dt_s, kind, title, where=where)


def write_at2(
    path: str | os.PathLike[str],
    accel_g: ArrayLike,
    dt_s: float,
    title: str = "railquake export",
) -> Path:
    """Write an acceleration history as an NGA-West2-style PEER ``.AT2`` file.

    Values are written as the shortest decimal that reads back to the same float64, so
    :func:`read_at2` returns exactly ``accel_g`` and ``dt_s``. The same as
    ``write_peer_series(path, accel_g, dt_s, "acceleration", title)``.

    Parameters
    ----------
    path : path-like
        Output file (overwritten).
    accel_g : array_like, shape (n,)
        Acceleration [g], finite, n ≥ 1.
    dt_s : float
        Sample interval [s], > 0.
    title : str
        Header line 2 (PEER: ``event, date, station, component``); newlines become blanks.

    Returns
    -------
    Path
        The file written.
    """
    return write_peer_series(path, accel_g, dt_s, "acceleration", title)
