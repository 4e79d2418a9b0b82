"""Moved to :mod:`railquake_cli.results` (the results file's own layer); this module re-exports
its public names for one release and will then be removed."""

from railquake_cli.results import *  # noqa: F403
from railquake_cli.results import __all__  # noqa: F401
