"""railquake_cli.study: study configs, the limit search and execution (what ``rq run`` does).

It writes the results file through :mod:`railquake_cli.results` (the layer below it, the only
one that touches HDF5). Modules:

- :mod:`~railquake_cli.study.config`: the YAML schema and its validation (docs/config.md);
- :mod:`~railquake_cli.study.identity`: a study's identity (canonical JSON, hash, what changed);
- :mod:`~railquake_cli.study.provenance`: the train a study runs, as its results record it;
- :mod:`~railquake_cli.study.yamlmap`: the YAML line map and the ``FILE:LINE`` messages;
- :mod:`~railquake_cli.study.search`: the per-case limit search (bisection / Illinois);
- :mod:`~railquake_cli.study.plan`: the study resolved once before it runs (records, train,
  settings, every case's task);
- :mod:`~railquake_cli.study.case`: one case's task and its run (in a worker);
- :mod:`~railquake_cli.study.engine`: ``run_study`` (what ``rq run`` does): lock, plan, run
  the plan's cases into the results file, close;
- :mod:`~railquake_cli.study.execution`: joblib/loky and Dask fan-out;
- :mod:`~railquake_cli.study.stored`: a stored study read back from its results file (its
  configuration, measure options, track-record conditioning);
- :mod:`~railquake_cli.study.progress`: progress counts and durations;
- :mod:`~railquake_cli.study.simulate`: one ``rq simulate`` run set up from a study or options;
- :mod:`~railquake_cli.study.results`: re-exports :mod:`railquake_cli.results` for one release.

The study engine's benchmarks (``rq bench study``) are in :mod:`railquake_cli.bench.study`.

Submodules are imported on use; importing this package imports nothing heavy.
"""
