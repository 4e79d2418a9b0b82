"""PEER velocity (.VT2) and displacement (.DT2) files: write_peer_series / read_peer_series."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from railquake_cli.errors import RecordError
from railquake_cli.records import (
    SeriesKind,
    read_at2,
    read_peer_series,
    write_at2,
    write_peer_series,
)

PEER_DATA = Path(__file__).parent / "data" / "peer"
REAL_VT2 = PEER_DATA / "RSN1633_MANJIL_ABBAR--L.VT2"
REAL_DT2 = PEER_DATA / "RSN1633_MANJIL_ABBAR--L.DT2"

KINDS: tuple[SeriesKind, ...] = ("acceleration", "velocity", "displacement")
LINE3 = {
    "acceleration": "ACCELERATION TIME SERIES IN UNITS OF G",
    "velocity": "VELOCITY TIME SERIES IN UNITS OF CM/S",
    "displacement": "DISPLACEMENT TIME SERIES IN UNITS OF CM",
}
EXT = {"acceleration": ".AT2", "velocity": ".VT2", "displacement": ".DT2"}

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
positive_dt = st.floats(min_value=0.0, max_value=1e300, allow_nan=False, exclude_min=True)


def _bits_equal(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))


# --------------------------------------------------------------------------------------------
# write -> read is exact


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from(KINDS),
    values=st.lists(finite, min_size=1, max_size=23),
    dt=positive_dt,
    title=st.text(max_size=20),
)
def test_round_trip_bit_exact(tmp_path_factory, kind, values, dt, title):
    path = tmp_path_factory.mktemp("rt") / f"RSN7_TEST{EXT[kind]}"
    arr = np.array(values, dtype=np.float64)
    assert write_peer_series(path, arr, dt, kind, title=title) == path
    raw = path.read_bytes()
    assert raw.count(b"\r\n") == raw.count(b"\n")  # CRLF only
    back, dt_back, title_back = read_peer_series(path, kind, check_bounds=False)
    assert back.dtype == np.float64
    assert _bits_equal(back, arr)  # including the sign of zero
    assert dt_back == dt
    assert title_back == (" ".join(title.split()) or "railquake export")


@pytest.mark.parametrize("kind", KINDS)
def test_layout_and_edge_values(tmp_path, kind):
    arr = np.array(
        [0.0, -0.0, 5e-324, -np.finfo(float).max, np.finfo(float).tiny, 0.1, 1 / 3, -2.5e-17]
    )
    for n in (1, 5, 6, 8):
        path = write_peer_series(tmp_path / f"e{n}{EXT[kind]}", arr[:n], 0.005, kind, "Q, 1")
        lines = path.read_bytes().decode("ascii").split("\r\n")
        assert lines[:4] == [
            "PEER NGA STRONG MOTION DATABASE RECORD",
            "Q, 1",
            LINE3[kind],
            f"NPTS= {n:6d}, DT= 0.005 SEC",
        ]
        assert len(lines) == 4 + math.ceil(n / 5) + 1 and lines[-1] == ""
        assert all(len(line.split()) == 5 for line in lines[4:-2])
        back, dt, title = read_peer_series(path, kind, check_bounds=False)
        assert _bits_equal(back, arr[:n]) and dt == 0.005 and title == "Q, 1"


def test_write_at2_is_the_acceleration_kind(tmp_path):
    accel = np.linspace(-0.3, 0.4, 13)
    a = write_at2(tmp_path / "a.AT2", accel, 0.01, "T")
    b = write_peer_series(tmp_path / "b.AT2", accel, 0.01, "acceleration", "T")
    assert a.read_bytes() == b.read_bytes()
    rec = read_at2(b)
    assert _bits_equal(rec.accel_g, accel)


def test_writer_refuses_bad_input(tmp_path):
    out = tmp_path / "bad.VT2"
    for values, dt, kind in [
        ([], 0.01, "velocity"),
        ([[1.0, 2.0]], 0.01, "velocity"),
        ([1.0, math.nan], 0.01, "displacement"),
        ([1.0], 0.0, "velocity"),
        (["a"], 0.01, "displacement"),
        ([1.0], 0.01, "speed"),
    ]:
        with pytest.raises(RecordError, match="bad.VT2"):
            write_peer_series(out, values, dt, kind)  # type: ignore[arg-type]
    assert not out.exists()


# --------------------------------------------------------------------------------------------
# refusals


def _write_text(
    tmp_path: Path, name: str, kind: SeriesKind, n: int = 12, line3: str | None = None
) -> Path:
    path = write_peer_series(tmp_path / name, np.linspace(-1.0, 2.0, n), 0.01, kind, "T, 1")
    if line3 is not None:
        text = path.read_text().replace(LINE3[kind], line3)
        path.write_bytes(text.encode("ascii"))
    return path


def test_wrong_kind_refused(tmp_path):
    vt2 = _write_text(tmp_path, "vel.VT2", "velocity")
    with pytest.raises(RecordError) as info:
        read_peer_series(vt2, "displacement")
    message = str(info.value)
    assert "vel.VT2" in message and "line 3" in message
    assert "displacement" in message and "CM" in message  # what was expected
    dt2 = _write_text(tmp_path, "disp.DT2", "displacement")
    with pytest.raises(RecordError, match=r"disp.DT2: line 3: .*not a velocity history"):
        read_peer_series(dt2, "velocity")
    at2 = _write_text(tmp_path, "acc.AT2", "acceleration")
    with pytest.raises(RecordError, match=r"acc.AT2: line 3: .*expected a .VT2 file"):
        read_peer_series(at2, "velocity")
    # a velocity file given as acceleration: refused, by read_at2 as before
    for reader in (lambda p: read_peer_series(p, "acceleration"), read_at2):
        with pytest.raises(RecordError, match=r"vel.VT2: line 3: .*not an acceleration"):
            reader(vt2)
    with pytest.raises(RecordError, match=r"disp.DT2: line 3"):
        read_at2(dt2)
    blank = _write_text(tmp_path, "blank.VT2", "velocity", line3="")
    with pytest.raises(RecordError, match=r"blank.VT2: line 3: .*not a velocity history"):
        read_peer_series(blank, "velocity")
    with pytest.raises(RecordError, match=r"vel.VT2: kind 'speed' is not a PEER series kind"):
        read_peer_series(vt2, "speed")  # type: ignore[arg-type]


def test_wrong_units_refused(tmp_path):
    ins = _write_text(
        tmp_path, "ins.VT2", "velocity", line3="VELOCITY TIME SERIES IN UNITS OF IN/S"
    )
    with pytest.raises(RecordError) as info:
        read_peer_series(ins, "velocity")
    message = str(info.value)
    assert "ins.VT2: line 3" in message and "IN/S" in message and "CM/S" in message
    mm = _write_text(
        tmp_path, "mm.DT2", "displacement", line3="DISPLACEMENT TIME SERIES IN UNITS OF MM"
    )
    with pytest.raises(RecordError, match=r"mm.DT2: line 3: .*units of MM, expected units of CM"):
        read_peer_series(mm, "displacement")
    nounits = _write_text(tmp_path, "nu.DT2", "displacement", line3="DISPLACEMENT TIME SERIES")
    with pytest.raises(RecordError, match=r"nu.DT2: line 3: .*does not give the units"):
        read_peer_series(nounits, "displacement")
    # the same unit spelled as older PEER files do is accepted
    cmsec = _write_text(
        tmp_path, "old.VT2", "velocity", line3="VELOCITY TIME HISTORY IN UNITS OF CM/SEC"
    )
    values, dt, _ = read_peer_series(cmsec, "velocity")
    assert values.size == 12 and dt == 0.01


@pytest.mark.parametrize("kind", ["velocity", "displacement"])
@pytest.mark.parametrize("n_values", [11, 13])
def test_count_mismatch_refused(tmp_path, kind, n_values):
    path = write_peer_series(tmp_path / f"n{EXT[kind]}", np.ones(n_values), 0.01, kind)
    text = path.read_text().replace(f"NPTS= {n_values:6d}", f"NPTS= {12:6d}")
    path.write_bytes(text.encode("ascii"))
    with pytest.raises(RecordError) as info:
        read_peer_series(path, kind)
    message = str(info.value)
    assert path.name in message and "NPTS = 12" in message
    assert ("missing" if n_values < 12 else "extra") in message


def test_existing_validation_applies(tmp_path):
    path = _write_text(tmp_path, "bad.DT2", "displacement")
    lines = path.read_text().split("\n")
    lines[5] = lines[5].replace(lines[5].split()[1], "1e999", 1)
    path.write_bytes("\n".join(lines).encode("ascii"))
    with pytest.raises(RecordError, match=r"bad.DT2: line 6: .*finite displacements in cm"):
        read_peer_series(path, "displacement")
    with pytest.raises(RecordError, match="nowhere.VT2.*no such file.*PEER .VT2 file"):
        read_peer_series(tmp_path / "nowhere.VT2", "velocity")


# --------------------------------------------------------------------------------------------
# real PEER NGA-West2 files (tests/data/peer/README.md)


def test_real_nga_west2_vt2_and_dt2():
    vel, dt_v, title_v = read_peer_series(REAL_VT2, "velocity")
    disp, dt_d, title_d = read_peer_series(REAL_DT2, "displacement")
    for values, dt, title in [(vel, dt_v, title_v), (disp, dt_d, title_d)]:
        assert values.shape == (2676,) and dt == 0.02
        assert title == "Manjil Iran, 6/20/1990, Abbar, L"
        assert values[0] == 0.0 and np.all(np.isfinite(values))
    assert vel[1] == float(".6953814E-01")
    assert vel[-1] == float(".1936880E-02") and disp[-1] == float(".1006461E-01")
    # each file is the wrong kind for the other reader
    with pytest.raises(RecordError, match="line 3"):
        read_peer_series(REAL_VT2, "displacement")
    with pytest.raises(RecordError, match="line 3"):
        read_peer_series(REAL_DT2, "velocity")
    with pytest.raises(RecordError, match="line 3"):
        read_at2(REAL_VT2)


def test_real_files_rewrite_exactly(tmp_path):
    vel, dt, title = read_peer_series(REAL_VT2, "velocity")
    out = write_peer_series(tmp_path / "copy.VT2", vel, dt, "velocity", title)
    back, dt_back, title_back = read_peer_series(out, "velocity")
    assert _bits_equal(back, vel) and dt_back == dt and title_back == title
