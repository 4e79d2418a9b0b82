"""railquake_cli.study: study configs, the limit search, execution and the results file.

Modules (DESIGN.md §5; the only layer that touches results HDF5 files):

- :mod:`~railquake_cli.study.config`: the YAML schema, ``FILE:LINE`` validation, config hash
  (docs/config.md);
- :mod:`~railquake_cli.study.search`: the per-case limit search (bisection / Illinois);
- :mod:`~railquake_cli.study.engine`: one case's task and ``run_study`` (what ``rq run`` does);
- :mod:`~railquake_cli.study.execution`: joblib/loky and Dask fan-out;
- :mod:`~railquake_cli.study.stored`: a stored study read back from its results file (its
  configuration, measure options, track-record conditioning);
- :mod:`~railquake_cli.results`: the results file's one writer and one reader
  (docs/results-format.md);
- :mod:`~railquake_cli.results.lock`, :mod:`~railquake_cli.study.progress`: the output lock,
  progress counts and durations.

The study engine's benchmarks (``rq bench study``) are in :mod:`railquake_cli.bench.study`.

Submodules are imported on use; importing this package imports nothing heavy.
"""
