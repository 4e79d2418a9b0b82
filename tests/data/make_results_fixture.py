"""Make tests/data/results-v3-before-checksums.h5: a complete results file (format version 3)
as rq wrote it before issue 25 added checksums, digests and record hashes. Run it with the rq
of that time on the path (it was made with main at fe9a7bf):

    PYTHONPATH=/path/to/old/checkout python tests/data/make_results_fixture.py OUT.h5
"""

from __future__ import annotations

import sys

import numpy as np

from railquake_cli.measures.definition import STORED_MEASURES, STORED_UNITS
from railquake_cli.records import RecordMeta
from railquake_cli.results import CASE_DONE, CaseResult, ResultsWriter


def main(out: str) -> None:
    records = [
        RecordMeta(id=f"REC{n}", source="peer:records", dt_s=0.01, npts=600) for n in range(3)
    ]
    w = ResultsWriter.create(
        out,
        "before-checksums",
        records,
        [300.0],
        [0.5, 1.0],
        STORED_MEASURES,
        STORED_UNITS,
        "name: before-checksums\n",
        "cd" * 32,
        config_canonical='{"name": "before-checksums"}',
        record_pga_g=[0.3, 0.4, 0.5],
        max_evaluations=4,
        command_line="rq run before-checksums.yaml",
    )
    rng = np.random.default_rng(25)
    for i in range(3):
        for k in range(2):
            acc = rng.normal(size=600)
            w.write_case(
                i,
                0,
                k,
                CaseResult(
                    state=CASE_DONE,
                    limit_pga_g=0.1 + 0.05 * i + 0.01 * k,
                    max_qp_at_limit=0.7,
                    measures={
                        m: float(0.01 * (1 + i) * (1 + n)) for n, m in enumerate(STORED_MEASURES)
                    },
                    track_accel_mps2=acc,
                    track_velocity_mps=np.cumsum(acc) * 0.01,
                    track_displacement_m=np.cumsum(np.cumsum(acc)) * 1e-4,
                    track_rel_accel_mps2=acc * 0.5,
                    track_rel_velocity_mps=np.cumsum(acc) * 0.005,
                    track_rel_displacement_m=np.cumsum(np.cumsum(acc)) * 5e-5,
                    track_dt_s=0.01,
                    history=np.array([[0.1, 0.5, 0.0], [0.2, 1.1, 1.0]]),
                    n_evaluations=2,
                    wall_s=0.5,
                    limit_mode="wheel_lift",
                ),
            )
    w.set_status("complete")
    w.close()


if __name__ == "__main__":
    main(sys.argv[1])
