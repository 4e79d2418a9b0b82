"""railquake_cli.bench: the benchmarks behind ``rq bench`` and ``rq bench study``.

- :mod:`~railquake_cli.bench.standard`: the standard train–bridge run (numba kernel, fixed-point
  iteration and numpy twin in the same invocation) and :func:`run_all`, what ``rq bench`` prints;
- :mod:`~railquake_cli.bench.measures`: the 15 measures and the response spectrum beside eqsig's;
- :mod:`~railquake_cli.bench.study`: the study engine (``rq bench study``: throughput, the
  reference grid's estimate, the writer's throughput; where a case's time goes; bisection vs
  Illinois).

``python -m railquake_cli.bench standard`` / ``python -m railquake_cli.bench measures`` print one
benchmark as a JSON document. Figures go to docs/performance.md. The package sits beside the
report, above the study layer: it imports study, reduce, results, model, measures and records;
nothing below imports it.
"""

from railquake_cli.bench.measures import bench_measures
from railquake_cli.bench.standard import (
    STANDARD_RECORD,
    bench_standard_run,
    machine,
    run_all,
    standard_case,
)
from railquake_cli.bench.study import (
    BENCH_STUDY,
    REFERENCE_PERIODS,
    REFERENCE_SPEEDS,
    bench_study,
    bench_study_text,
    methods,
    overhead,
    throughput,
    writer_throughput,
)

__all__ = [
    "BENCH_STUDY",
    "REFERENCE_PERIODS",
    "REFERENCE_SPEEDS",
    "STANDARD_RECORD",
    "bench_measures",
    "bench_standard_run",
    "bench_study",
    "bench_study_text",
    "machine",
    "methods",
    "overhead",
    "run_all",
    "standard_case",
    "throughput",
    "writer_throughput",
]
