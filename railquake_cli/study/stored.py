"""A stored study read back from its results file: its validated configuration, its measure
options and its track-record conditioning (what ``rq check`` measures a record with).

The results file keeps the study's YAML (``/study_yaml``); these parse it without opening the
record sources.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from railquake_cli.results import StudyResults


def stored_study(res: StudyResults) -> Any | None:
    """The validated study stored in the results file (``study.config.Study``), or None.

    Record sources are not opened (only the configuration is needed). Raises ConfigError (exit 2)
    naming the results file when the stored text no longer validates.
    """
    if not res.study_yaml.strip():
        return None
    from railquake_cli.study.config import parse_study

    return parse_study(
        res.study_yaml,
        file=f"{res.path}[study_yaml]",
        base_dir=res.path.parent,
        resolve_records=False,
    )


def study_conditioning(res: StudyResults) -> tuple[Any | None, str]:
    """The study's track-acceleration conditioning (low-pass, resampling), or None."""
    study = stored_study(res)
    if study is None:
        return None, "none (the results file holds no study configuration)"
    from railquake_cli.measures.conditioning import Conditioning

    cond = Conditioning.from_config(study.config.measures)
    return cond, "as the study's measures: section, " + cond.describe()


def study_measure_options(res: StudyResults) -> tuple[Any, str]:
    """The measure options the study used (from its stored YAML), else the defaults."""
    from railquake_cli.measures import MeasureOptions

    study = stored_study(res)
    if study is None:
        return MeasureOptions(), "defaults (the results file holds no study configuration)"
    return study.measure_options, "as in the study's measures: section"
