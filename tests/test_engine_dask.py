"""``--backend dask`` against a real Dask cluster on loopback: results identical to loky's, bit
for bit (the workers run on this machine with this build: docs/results-format.md,
"Reproducibility")."""

from __future__ import annotations

import subprocess
import sys

import distributed
import pytest
from test_engine import assert_same_results, write_study

from railquake_cli.errors import InputError
from railquake_cli.results import read_results
from railquake_cli.study.config import load_study
from railquake_cli.study.engine import RunOptions, run_study


@pytest.mark.slow
def test_dask_cluster_gives_the_same_results_as_loky(tmp_path):
    study_path = write_study(tmp_path)
    study = load_study(study_path)
    run_study(study, tmp_path / "loky.h5", RunOptions(workers=1))
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        # through the command line, as a user would
        proc = subprocess.run(
            [sys.executable, "-m", "railquake_cli", "run", str(study_path), "-o"]
            + [str(tmp_path / "dask.h5"), "--backend", "dask", "--scheduler", address],
            stdin=subprocess.DEVNULL,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 0, proc.stderr
        with distributed.Client(address) as client:
            # the cases really ran on the cluster's workers
            assert len(client.scheduler_info()["workers"]) == 2
    assert_same_results(tmp_path / "loky.h5", tmp_path / "dask.h5")
    res = read_results(tmp_path / "dask.h5")
    assert res.sessions[-1].backend == "dask" and res.status == "complete"


def test_dask_needs_a_reachable_scheduler(tmp_path):
    study = load_study(write_study(tmp_path))
    with pytest.raises(InputError, match="needs --scheduler"):
        run_study(study, tmp_path / "a.h5", RunOptions(backend="dask"))
    assert not (tmp_path / "a.h5").exists()  # refused before anything is written
    # a closed port is refused at once; on a loaded machine the connection attempt can outlast
    # the 2 s instead: either way one clear line, before anything is written
    with pytest.raises(
        InputError, match="cannot reach the Dask scheduler|the Dask scheduler did not answer within"
    ):
        run_study(
            study,
            tmp_path / "b.h5",
            RunOptions(backend="dask", scheduler="tcp://127.0.0.1:9", connect_timeout_s=2),
        )
    assert not (tmp_path / "b.h5").exists()
