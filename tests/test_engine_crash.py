"""Crash safety, measured: ``kill -9`` a real ``rq run`` at random moments, then resume.

After every kill the file (if it was created at all) must open and hold every case the run had
logged as finished, with exactly the values of an uninterrupted run; the next ``rq run`` resumes;
the final file's results equal the uninterrupted run's, bit for bit (one machine, one build:
docs/results-format.md, "Reproducibility").
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from test_engine import COMPARED, TINY, assert_same_results, write_study

from railquake_cli.cli.run_cmd import status_data
from railquake_cli.results import CASE_PENDING, read_results
from railquake_cli.study.config import load_study
from railquake_cli.study.engine import RunOptions, run_study

STUDY = TINY.replace("[0.3, 0.9]", "[0.3, 0.6, 0.9]").replace("steps: 3", "steps: 8")  # 12 cases
_CASE_LINE = re.compile(r" case (\S+) (\S+) km/h T1 (\S+) s: done")


@pytest.mark.slow
def test_kill_9_at_random_moments_then_resume(tmp_path):
    study_path = write_study(tmp_path, STUDY)
    reference = tmp_path / "reference.h5"
    run_study(load_study(study_path), reference, RunOptions())
    ref = read_results(reference)

    out = tmp_path / "killed.h5"
    log = tmp_path / "killed.log"
    rng = np.random.default_rng(20240607)
    kills = 0
    outcomes = []
    mid_run = 0
    for _attempt in range(30):
        log.write_text("")
        proc = subprocess.Popen(
            [sys.executable, "-m", "railquake_cli", "run", str(study_path), "-o", str(out), "-q"]
            + ["--log", str(log)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        # random moment: from the start-up (before the file exists) to well into the run; every
        # other attempt counts it from the first case the log reports, so that a loaded
        # machine, whose start-up and first case can outlast the whole window, still gets
        # kills in mid-run
        wait = float(rng.uniform(0.5, 6.0))
        if _attempt % 2:
            deadline = time.monotonic() + 180.0
            while (
                proc.poll() is None
                and time.monotonic() < deadline
                and not _CASE_LINE.search(log.read_text())
            ):
                time.sleep(0.05)
            wait /= 4.0
        time.sleep(wait)
        killed = proc.poll() is None
        if killed:
            proc.send_signal(signal.SIGKILL)
            kills += 1
        proc.wait(timeout=300)
        logged = {m.groups() for m in map(_CASE_LINE.search, log.read_text().splitlines()) if m}
        if out.exists():
            res = read_results(out)  # opens, whatever the moment of the kill
            finished = res.state != CASE_PENDING
            for name in COMPARED:  # every finished case is exactly the reference's
                a, b = getattr(res, name)[finished], getattr(ref, name)[finished]
                np.testing.assert_array_equal(a, b, err_msg=name)
            for rid, v, t in logged:  # every case logged as finished is in the file
                idx = res.case_index(rid, float(v), float(t))
                assert finished[idx], (rid, v, t)
            outcomes.append(int(finished.sum()))
            status = status_data(out)  # `rq status` reads it too
            assert status["cases_pending"] == int((~finished).sum())
            if killed and 0 < finished.sum() < finished.size:
                mid_run += 1
        else:
            assert not logged
            outcomes.append(-1)
        if mid_run >= 3:
            break
        if proc.returncode == 0:  # finished before enough kills landed mid-run: start over
            out.unlink()
    assert kills >= 3 and mid_run >= 3, f"{kills} kills, {mid_run} mid-run: {outcomes}"
    final = subprocess.run(
        [sys.executable, "-m", "railquake_cli", "run", str(study_path), "-o", str(out), "-q"],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        timeout=300,
    )
    assert final.returncode == 0, final.stderr
    assert read_results(out).status == "complete"
    assert_same_results(reference, out)
    # stale temporaries are cleaned up (older rq: NAME.tmp-PID; now .NAME.rq-tmp-PID-RANDOM)
    assert not list(tmp_path.glob("killed.h5.tmp-*"))
    assert not list(tmp_path.glob(".killed.h5.rq-tmp-*"))
    assert any(n > 0 for n in outcomes), outcomes  # some kill hit a run with cases written
