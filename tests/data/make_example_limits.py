"""Write the stored measures of an example run into tests/data/example-limits-84889d1.json.

The file holds configs/example.yaml's 48 limits (``float.hex``) and states as rq at 84889d1 wrote
them on the development VM (2026-12-21), with the sha256 of that run's stored measures. A digest
cannot be compared with a tolerance, and the measures' last bits follow the machine
(docs/results-format.md, "Reproducibility"), so the measures themselves are stored beside it
(``measure_values``, ``float.hex``, shape records × speeds × periods × measures) from a run of
the same study, same rq, on another machine::

    git archive 84889d1 | tar -x -C /tmp/rq-84889d1
    PYTHONPATH=/tmp/rq-84889d1 .venv/bin/rq run /tmp/rq-84889d1/configs/example.yaml -o OUT.h5
    PYTHONPATH=. .venv/bin/python tests/data/make_example_limits.py OUT.h5 "at 84889d1, MACHINE"

The run must be of the committed study (its ``config_sha256``) and give the committed states and
limits bit for bit; the script refuses it otherwise and leaves the file unchanged.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

REFERENCE = Path(__file__).resolve().parent / "example-limits-84889d1.json"
WHAT = (
    "configs/example.yaml's 48 states and limits and the sha256 of its stored measures, written"
    " by rq at 84889d1 (before train presets) on the development VM (AMD EPYC, AVX-512) on"
    " 2026-12-21; measure_values: the stored measures of the same study run by the same rq on"
    " the machine named in measure_values_from (its states and limits bit for bit those above;"
    " tests/data/make_example_limits.py). tests/test_presets.py reruns the example naming"
    " train.preset crh2-liu2021 and compares to the tolerances of tests/tolerances.py"
    " (docs/results-format.md, Reproducibility)"
)


def main(results: str, machine: str) -> None:
    from railquake_cli.results import read_results

    ref = json.loads(REFERENCE.read_text())
    r = read_results(results)
    if r.config_sha256 != ref["config_sha256"]:
        sys.exit(f"{results}: not the committed study (config_sha256 {r.config_sha256})")
    if [m.id for m in r.records] != ref["records"] or list(r.measures) != ref["measures"]:
        sys.exit(f"{results}: other records or measures")
    if r.state.tolist() != ref["state"]:
        sys.exit(f"{results}: other case states")
    limits = [[[float(x).hex() for x in row] for row in plane] for plane in r.limit_pga_g]
    if limits != ref["limit_pga_g"]:
        sys.exit(f"{results}: other limits")
    values = np.asarray(r.measure_values, dtype=np.float64)
    ref["measure_values"] = [
        [[[float(x).hex() for x in case] for case in row] for row in plane] for plane in values
    ]
    ref["what"] = WHAT
    ref["measure_values_from"] = f"rq {r.rq_version}: {machine}"
    REFERENCE.write_text(json.dumps(ref, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
