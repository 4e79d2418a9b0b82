"""The results file: round trip, units and scales, crash safety of the writer, error messages."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

from railquake_cli.errors import ResultsError
from railquake_cli.records import RecordMeta
from railquake_cli.results import (
    CASE_CENSORED,
    CASE_DONE,
    CASE_FAILED,
    CASE_PENDING,
    CASE_UNSAFE_AT_ZERO,
    CaseResult,
    ResultsWriter,
    read_results,
)
from railquake_cli.results.schema import as_stored

MEASURES = ("PA", "PV", "HI")
UNITS = {"PA": "g", "PV": "m/s", "HI": "m"}


def _records(n: int = 2) -> list[RecordMeta]:
    out = [
        RecordMeta(
            id="RSN953_a",
            source="fema-p695:farfield",
            dt_s=0.01,
            npts=3000,
            rsn=953,
            magnitude=6.7,
            distance_rupture_km=17.2,
            vs30_mps=355.8,
            station="Beverly Hills",
        ),
        RecordMeta(id="mine", source="peer:records", dt_s=0.005, npts=4000),
        RecordMeta(id="third", source="peer:records", dt_s=0.02, npts=100, year=1999),
    ]
    return out[:n]


def _case(seed: int, state: int = CASE_DONE, n_acc: int = 500) -> CaseResult:
    rng = np.random.default_rng(seed)
    hist = np.column_stack([rng.uniform(0, 1, 5), rng.uniform(0, 2, 5), rng.integers(0, 2, 5)])
    return CaseResult(
        state=state,
        limit_pga_g=float(rng.uniform(0.05, 0.5)),
        max_qp_at_limit=float(rng.uniform(0.1, 0.8)),
        measures={m: float(abs(rng.normal())) for m in MEASURES},
        track_accel_mps2=rng.normal(size=n_acc),
        track_dt_s=0.01,
        history=hist,
        n_evaluations=5,
        wall_s=1.25,
        message="" if state != CASE_FAILED else "solver diverged at t = 3.2 s (ΔQ > 1 N)",
    )


def _create(path, n_rec=2):
    return ResultsWriter.create(
        path,
        "unit",
        _records(n_rec),
        [200.0, 300.0],
        [0.3, 0.7, 1.5],
        MEASURES,
        UNITS,
        "name: unit\n",
        "ab" * 32,
        config_canonical='{"name": "unit"}',
        record_pga_g=[0.52, 0.31][:n_rec] + [0.1] * max(0, n_rec - 2),
        max_evaluations=8,
        command_line="rq run unit.yaml",
    )


def test_round_trip_values_units_and_scales(tmp_path):
    path = tmp_path / "r.h5"
    w = _create(path)
    written = {
        (0, 0, 0): _case(1),
        (0, 1, 2): _case(2, CASE_CENSORED, n_acc=9000),
        (1, 0, 1): _case(3, CASE_FAILED, n_acc=0),
        (1, 1, 1): _case(4, CASE_UNSAFE_AT_ZERO, n_acc=0),
    }
    for (i, j, k), c in written.items():
        w.write_case(i, j, k, c)
    w.set_status("partial")
    w.close()

    res = read_results(path)
    assert res.shape == (2, 2, 3)
    assert res.name == "unit" and res.status == "partial"
    assert res.config_sha256 == "ab" * 32 and res.study_yaml == "name: unit\n"
    assert res.measures == MEASURES and res.units == UNITS
    np.testing.assert_array_equal(res.speeds_kmh, [200.0, 300.0])
    np.testing.assert_array_equal(res.periods_s, [0.3, 0.7, 1.5])
    assert res.records == _records(2)
    np.testing.assert_array_equal(res.record_pga_g, [0.52, 0.31])
    expected_state = np.zeros((2, 2, 3), np.int8)
    for idx, c in written.items():
        expected_state[idx] = c.state
    np.testing.assert_array_equal(res.state, expected_state)
    assert res.count(CASE_PENDING) == 8
    for idx, c in written.items():
        assert res.limit_pga_g[idx] == c.limit_pga_g
        assert res.max_qp_at_limit[idx] == c.max_qp_at_limit
        np.testing.assert_array_equal(res.measure_values[idx], [c.measures[m] for m in MEASURES])
        acc, dt = res.track_accel(*idx)
        np.testing.assert_array_equal(acc, as_stored(c.track_accel_mps2))
        assert dt == c.track_dt_s or (np.isnan(dt) and np.isnan(c.track_dt_s))
        np.testing.assert_array_equal(res.history(*idx), c.history)
    assert np.all(np.isnan(res.limit_pga_g[res.state == CASE_PENDING]))
    assert res.messages == {(1, 0, 1): written[(1, 0, 1)].message}
    assert res.case_index("mine", 300, 0.7) == (1, 1, 1)
    with pytest.raises(ResultsError, match="speed 250"):
        res.case_index("mine", 250, 0.7)
    assert len(res.sessions) == 1 and res.sessions[0].command_line == "rq run unit.yaml"
    assert res.sessions[0].status == "partial" and res.sessions[0].ended_at

    with h5py.File(path, "r") as f:  # a clean close leaves a plain HDF5 file
        assert f["cases/limit_pga_g"].attrs["units"] == "g"
        assert f["cases/measures"].dims[3][0][:].astype(str).tolist() == list(MEASURES)
        assert f["cases/state"].dims[1][0].attrs["units"] == "km/h"
        assert f["cases/track_accel_mps2"].compression == "gzip"
        for key in ("rq_version", "numpy_version", "numba_version", "h5py_version", "host"):
            assert f.attrs[key]


def test_resume_appends_a_session_and_keeps_cases(tmp_path):
    path = tmp_path / "r.h5"
    w = _create(path)
    w.write_case(0, 0, 0, _case(1))
    w.close()
    w = ResultsWriter.resume(path, command_line="rq run again")
    np.testing.assert_array_equal(np.flatnonzero(w.states()), [0])
    w.write_case(1, 1, 2, _case(7))
    w.set_status("partial")
    w.close()
    res = read_results(path)
    assert res.state[0, 0, 0] == CASE_DONE and res.state[1, 1, 2] == CASE_DONE
    assert [s.command_line for s in res.sessions] == ["rq run unit.yaml", "rq run again"]


_KILL_SCRIPT = textwrap.dedent(
    """
    import sys, os
    sys.path.insert(0, {tests!r})
    from test_results import _create, _case
    w = _create({path!r}, n_rec=3)
    n = 0
    for i in range(3):
        for j in range(2):
            for k in range(3):
                w.write_case(i, j, k, _case(100 + n, n_acc=3000 + 97 * n))
                print(n, flush=True)
                n += 1
    os.kill(os.getpid(), 9)
    """
)


@pytest.mark.parametrize("kill_after", [0.0, 1, 7, 17])
def test_killed_writer_leaves_readable_file_and_resume_rebuilds(tmp_path, kill_after):
    """A writer killed by SIGKILL (between or during case writes) leaves a file that opens and
    holds every case it reported written; resume rebuilds it into a clean file."""
    path = tmp_path / "r.h5"
    script = _KILL_SCRIPT.format(tests=os.path.dirname(__file__), path=str(path))
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=tmp_path
    )
    reported = -1
    assert proc.stdout is not None
    for line in proc.stdout:
        reported = int(line)
        if kill_after and reported >= kill_after - 1:
            proc.send_signal(signal.SIGKILL)
            break
    proc.wait()
    assert proc.returncode == -9
    if not path.exists():  # killed before the file was renamed into place: nothing was written
        assert reported == -1
        return
    with pytest.raises(OSError):  # HDF5's own "open for writing" flag is still set ...
        h5py.File(path, "r").close()
    res = read_results(path)  # ... but the railquake reader opens it
    done = np.flatnonzero(res.state.ravel() == CASE_DONE)
    assert len(done) >= reported + 1
    np.testing.assert_array_equal(done, np.arange(len(done)))
    for n in done:
        idx = np.unravel_index(n, res.shape)
        c = _case(100 + n, n_acc=3000 + 97 * n)
        assert res.limit_pga_g[idx] == c.limit_pga_g
        np.testing.assert_array_equal(res.track_accel(*idx)[0], as_stored(c.track_accel_mps2))
    w = ResultsWriter.resume(path, command_line="resume")
    w.close()
    with h5py.File(path, "r") as f:  # rebuilt: a plain HDF5 file again
        assert f["cases/state"].dims[0][0].shape == (3,)
    again = read_results(path)
    np.testing.assert_array_equal(again.state, res.state)
    np.testing.assert_array_equal(again.limit_pga_g, res.limit_pga_g)
    np.testing.assert_array_equal(again.measure_values, res.measure_values)
    assert again.sessions[0].status == "interrupted"
    assert not list(tmp_path.glob("*.tmp-*")) and not list(tmp_path.glob(".*.rq-tmp-*"))


def test_reader_errors_name_the_file(tmp_path):
    with pytest.raises(ResultsError, match="no such results file"):
        read_results(tmp_path / "missing.h5")
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all" * 100)
    with pytest.raises(ResultsError, match=r"junk\.h5: not a readable HDF5 file"):
        read_results(junk)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    with pytest.raises(ResultsError, match=r"other\.h5: not a railquake results file"):
        read_results(other)
    broken = tmp_path / "broken.h5"
    _create(broken).close()
    with h5py.File(broken, "r+") as f:
        del f["cases/limit_pga_g"]
    with pytest.raises(ResultsError, match=r"broken\.h5: corrupt"):
        read_results(broken)


def test_older_format_version_is_refused_with_what_to_do(tmp_path):
    """A version-1 file (windowed track records integrated from rest) is refused by name, with
    the command that makes a version-2 file; a newer one asks for a newer rq."""
    for version, hint in ((1, r"rerun the study with `rq run STUDY.yaml --fresh`"), (9, "upgrade")):
        old = tmp_path / f"v{version}.h5"
        _create(old).close()
        with h5py.File(old, "r+") as f:
            f.attrs["format_version"] = version
        with pytest.raises(
            ResultsError, match=rf"v{version}\.h5: results format version {version}"
        ):
            read_results(old)
        with pytest.raises(ResultsError, match=hint):
            read_results(old)
