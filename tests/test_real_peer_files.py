"""Real PEER acceleration files from public repositories, read through rq's AT2 reader and
compared with an independent plain parse of the same bytes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from railquake_cli.records import load_record

DATA = Path(__file__).parent / "data" / "peer"


def _plain_parse(path: Path) -> tuple[int, float, np.ndarray]:
    lines = path.read_text().splitlines()
    head = lines[3].replace(",", " ").split()
    npts = int(head[head.index("NPTS=") + 1])
    dt = float(head[[h.lower() for h in head].index("dt=") + 1])
    values = np.array([float(v) for line in lines[4:] for v in line.split()])
    return npts, dt, values


def test_a_peer_2000_file_with_a_lower_case_dt_header():
    path = DATA / "ISE-WE.AT2"
    npts, dt, values = _plain_parse(path)
    assert (npts, dt, values.size) == (6557, 0.00244, 6557)
    rec = load_record(str(path))
    assert rec.meta.npts == npts and rec.meta.dt_s == dt
    assert np.array_equal(rec.accel_g, values)
    assert "LAZIO-ABRUZZO" in (rec.meta.title or "")
    assert float(np.max(np.abs(rec.accel_g))) == float(np.max(np.abs(values)))
