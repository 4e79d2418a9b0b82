"""railquake_cli.report: ``rq report``, one self-contained HTML page of a study's results.

:func:`build_context` gathers everything from a results file through the same reductions as
``rq status --json``, ``rq rank --json`` and ``rq limits --json``; :func:`render_report` fills the
Jinja2 template shipped as package data (``templates/report.html.j2``); :func:`write_report`
does both and writes the page. Figures are embedded as base64 PNG data URIs, so the page needs
no network and no other file.

Beside the page, what the commands print is built here too: :mod:`.documents` (the JSON
documents), :mod:`.tables` (the text tables), :mod:`.check` (``rq check``'s verdict) and
:mod:`.plots` (the figures of ``rq plot``).
"""

from railquake_cli.report.build import build_context, render_report, write_report

__all__ = ["build_context", "render_report", "write_report"]
