"""The results file (HDF5): its layer (docs/results-format.md, docs/architecture.md).

- :mod:`~railquake_cli.results.schema`: the format's names and constants (format name and
  version, case states, record fields, :class:`CaseResult`, :class:`Session`)
- :mod:`~railquake_cli.results.reader`: :class:`StudyResults`, :func:`read_results` (the one reader)
- :mod:`~railquake_cli.results.writer`: :class:`ResultsWriter` (the one writer; rebuild, fsync)
- :mod:`~railquake_cli.results.export`: xarray / netCDF / CSV (``rq export``; xarray imported lazily)
- :mod:`~railquake_cli.results.lock`: the output lock (one ``rq run`` per file)
- :mod:`~railquake_cli.results.runfile`: the file of one ``rq simulate`` run
- :mod:`~railquake_cli.results.track`: one case's limit-state track record as PEER files
  (``rq track``)

Only this package touches HDF5 and netCDF files (DESIGN.md §5). It imports the records layer
(the record metadata it stores) and nothing above it.
"""

from railquake_cli.results.reader import (
    StudyResults,
    check_not_truncated,
    check_writable,
    is_results_file,
    open_h5_read,
    read_header,
    read_results,
)
from railquake_cli.results.schema import (
    CASE_CENSORED,
    CASE_DONE,
    CASE_FAILED,
    CASE_PENDING,
    CASE_UNSAFE_AT_ZERO,
    FORMAT_NAME,
    FORMAT_VERSION,
    HISTORY_COLUMNS,
    LIMIT_MODE_DIVERGED,
    LIMIT_MODES,
    MESSAGE_BYTES,
    RECORD_FIELDS,
    STATE_NAMES,
    CaseResult,
    Session,
)
from railquake_cli.results.writer import ResultsWriter

__all__ = [
    "CASE_CENSORED",
    "CASE_DONE",
    "CASE_FAILED",
    "CASE_PENDING",
    "CASE_UNSAFE_AT_ZERO",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "HISTORY_COLUMNS",
    "MESSAGE_BYTES",
    "RECORD_FIELDS",
    "LIMIT_MODES",
    "LIMIT_MODE_DIVERGED",
    "STATE_NAMES",
    "CaseResult",
    "ResultsWriter",
    "Session",
    "StudyResults",
    "check_not_truncated",
    "check_writable",
    "is_results_file",
    "open_h5_read",
    "read_header",
    "read_results",
]
