"""railquake (`rq`): seismic track-surface response limits of high-speed railway bridges.

Layers (one-way imports, docs/architecture.md; tests/test_layers.py checks them)::

    cli -> report, bench -> study -> reduce -> results -> model, measures, records -> errors

Inside the library everything is SI (m, s, kg, N, rad); g appears only at the input/output edges.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("railquake")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

G_MPS2 = 9.81
"""Standard gravity used at every g <-> m/s² edge [m/s²] (DESIGN.md §4: AI uses g = 9.81)."""

__all__ = ["G_MPS2", "__version__"]
