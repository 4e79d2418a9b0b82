"""The reproduction of the reference study (Liu et al. 2021) from ``rq``'s results (issue 13).

The reference grid (``configs/reference.yaml``: 44 far-field components × 7 speeds × 10 periods)
takes longer than one working session on a 2-core machine, so ``make reproduce`` runs it in
*period slices*, one study per bridge period (the cases are independent: a case's result does
not depend on which other cases its study holds), exports each finished slice with
``rq export --csv`` into ``docs/reproduction/cases/T<period>/`` (the per-case table: limits,
the 15 measures at each limit state, states, record metadata), and reduces whatever slices are
there (``python -m research.reproduction reduce docs/reproduction``). The reduced results quoted
by docs/reproduction.md are computed here from those tables:

- :mod:`.paper`: the reference study's constants, the paper's bands, winners and bins, and a
  period slice of ``configs/reference.yaml``;
- :mod:`.exports`: :func:`~.exports.read_slices` merges the exported slices into one
  :class:`~railquake_cli.results.StudyResults` (the arrays the reductions read; no histories or
  track records); :func:`~.exports.read_export` reads one exported study;
- :mod:`.stats`: the COV over records, slopes, the record bootstrap and the verdicts;
- :mod:`.claims`: every claim of the paper, on the grid and on a second record sample;
- :mod:`.sensitivity`: the same reduction on subsets, on the sensitivity studies, within records
  and with the censored cases;
- :mod:`.reduction`: :func:`~.reduction.reduce_reproduction` writes the COV table with
  record-bootstrap intervals, the ranking with ties and chances of ranking first, the
  recommended bands, the limit tables (the paper's minimum over records and the median), the
  claims table and the figures (:mod:`.figures`);
- :mod:`.document`: the generated tables of docs/reproduction.md;
- ``__main__``: the command line of ``scripts/reproduce.sh`` (``slice`` and ``reduce``).

Each claim of the paper (its Sections 4–5 and numbered conclusions) is a statistic computed on
the merged table, with a 90 % percentile interval from resampling the records (the same
resamples for every claim, seeded), and a verdict: ``agree`` when the interval lies on the
paper's side, ``disagree`` when it lies on the other, ``cannot tell`` when it straddles, or
``not run yet`` when the periods the claim needs have no slice yet.

Beside it, three sensitivities of the reproduction run on a slice's results file:
``relative_track_motion`` (which PD?), ``lowpass_sensitivity`` (the 25 Hz low-pass) and
``limit_state_deflection`` (how far the car bodies swing in the limit states).
"""
