"""How closely a result must match numbers committed from another machine (docs/results-format.md,
"Reproducibility"): one tolerance per family, with the evidence it rests on.

Within one machine and one build rq's results are bit-identical whatever the worker count, the
backend or a resume, and the tests that compare two runs of one session say so and compare bit for
bit. Across machines they are not: the kernels are compiled by numba for the host CPU with
reassociating fast-math (``fastmath={"reassoc", "contract"}``: the order of a sum and the use of
FMA follow the instruction set), and numpy and OpenBLAS pick their SIMD paths when they start. A
test that checks a committed number computed elsewhere uses these.

Evidence (docs/results-format.md, "Reproducibility", has the runs): the example study (48 cases,
384 model runs) on an AMD EPYC without AVX-512 gives the 48 limits the development VM (AVX-512)
committed, bit for bit, but stored measures whose sha256 differs; on that machine, kernels
compiled for ``generic`` x86-64 against the host's give the same limits and verdicts, and max
Q/P and measures that differ within the figures quoted below.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

MEASURE_RTOL = 2.0**-22
"""A stored measure against a committed one, relative: two float32 ulps (2⁻²² ≈ 2.4e-7). The
measures are computed from the stored float32 track records (docs/results-format.md), so a
float64 difference of 1e-12 that moves one sample across a float32 rounding boundary moves a
peak measure (PA, PV, PD and their relative twins) by one float32 ulp of the peak, up to 2⁻²³ ≈
1.2e-7: the bound a CPU's last bits can reach. Measured on the example (864 values): kernels
compiled for generic x86-64 vs the host (AMD EPYC, AVX2) worst 3.1e-9 (Sa0.2; the peaks
unchanged); kernel changes that reorder sums, limits unchanged, 1.7e-9 .. 6.6e-8
(docs/performance.md). A model change moves measures by far more and is recommitted."""

RUN_PEAK_RTOL = 1e-7
"""A run's peak response (max Q/P, max ΔP/P0, max wheelset force |H|; float64 throughout) against
a committed one, relative. Measured across instruction sets: the example's 384 runs, generic vs
host kernels, max Q/P worst 1.3e-9; tests/test_lateral_bumpstop.py's committed run (development
VM) against the AMD EPYC AVX2 host's kernels 7.4e-11, against generic x86-64 kernels 1.1e-10;
kernel changes that reorder sums 8.8e-9 (docs/performance.md). 1e-7 leaves an order of
magnitude over the latter; a model change moves them by far more."""

QP_VERDICT_MARGIN = 1e-6
"""A run's max Q/P within this distance of the Q/P limit, relative to the limit, could be judged
the other way on another machine: its case's limit may then move by one final bracket. Measured
across instruction sets: a run's max Q/P moves by far less (generic vs host kernels, the example's
384 runs: worst 1.3e-9; kernel changes that reorder sums: 8.8e-9, docs/performance.md); the
example's closest run sits 1.8e-5 from 0.8 (an unsafe run's first exceedance; the closest safe
run 5.0e-4), and in the 2 747 done cases of the committed reference grid the closest limit-state
run 3.3e-6 — so every committed limit of these studies is compared exactly, and the allowance
exists for a study whose search happens to graze the limit."""


def search_margins(history: NDArray[np.float64], qp_limit: float) -> float:
    """The smallest |max Q/P − ``qp_limit``| / ``qp_limit`` over a case's search history
    (``StudyResults.history``: rows of PGA, max Q/P, unsafe); ``inf`` when no run has a finite Q/P
    (a diverged run, counted unsafe, has max Q/P ``inf``: nothing near the limit)."""
    qp = np.asarray(history, dtype=np.float64)[:, 1]
    qp = qp[np.isfinite(qp)]
    return float(np.min(np.abs(qp - qp_limit)) / qp_limit) if qp.size else float("inf")


def limit_matches(got_g: float, committed_g: float, margin: float, bracket_g: float) -> bool:
    """A case's limit against a committed one: equal (the bisection's brackets are discrete: the
    same verdicts give the same bits on any machine), or, only where the case's search ran within
    :data:`QP_VERDICT_MARGIN` of the Q/P limit (``margin`` from :func:`search_margins`), one final
    bracket (``bracket_g``) either way."""
    if got_g == committed_g:
        return True
    return margin < QP_VERDICT_MARGIN and abs(got_g - committed_g) <= bracket_g * (1 + 1e-12)


def numbers_equal(a: object, b: object, path: str = "") -> None:
    """Two JSON documents (a reduction's output) the same but for a float's last bits (relative
    1e-9): a reduction recomputed from committed per-case tables sums in another order when numpy
    picks another SIMD path."""
    import math

    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), path
        for k in a:
            numbers_equal(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            numbers_equal(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, (int, float)):
        assert math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12), path
    else:
        assert a == b, path
