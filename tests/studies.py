"""The tiny real study the reduction, report, export and reproduction tests run (3 far-field
records × 1 speed × 2 periods, 1-car train, 3 halvings, a 2-s window: seconds), and the helper
that runs a study text through the real engine into a results file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

TINY_STUDY = """\
name: {name}
records:
  - source: fema-p695:farfield
    ids: [RSN953_a, RSN953_b, RSN960_a]
speeds_kmh: [300]
periods_s: [0.3, 0.5]
train:
  cars: 1
search:
  steps: 3
  pga_max_g: 2.0
window:
  start_s: 2.0
  duration_s: 2.0
"""


def tiny_study(name: str) -> str:
    """The tiny study's text, named ``name``."""
    return TINY_STUDY.format(name=name)


def run_study_text(folder: Path, text: str, name: str, min_done: int = 0) -> Path:
    """Write ``text`` to ``folder/name.yaml``, run it with the real engine into
    ``folder/name.h5`` and return that path; with ``min_done``, fail unless that many cases
    ended in a limit (the tests need limits to reduce)."""
    import pytest

    from railquake_cli.results import CASE_DONE, read_results
    from railquake_cli.study.config import load_study
    from railquake_cli.study.engine import run_study

    path = folder / f"{name}.yaml"
    path.write_text(text)
    out = folder / f"{name}.h5"
    run_study(load_study(path), out)
    if min_done:
        state = read_results(out).state
        if np.count_nonzero(state == CASE_DONE) < min_done:
            pytest.fail(f"the tiny study should find limits; states {state.ravel().tolist()}")
    return out
