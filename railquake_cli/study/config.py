"""Study configuration (YAML): the schema and its validation with ``FILE:LINE`` messages.

A study file is validated once, here, into a frozen :class:`Study`: the pydantic schema checks
keys and types (unknown keys are errors), the ``train``/``contact``/``track``/``bridge``/
``criterion``/``solver`` sections are mapped onto :class:`~railquake_cli.model.params.ModelParams`
through ``with_overrides`` and the records are resolved through the records layer. Every error is
a :class:`~railquake_cli.errors.ConfigError` reading ``FILE:LINE: key.path: what is wrong, what is
expected`` (the line from a node-tracking YAML compose, :mod:`railquake_cli.study.yamlmap`).
Every key and default is documented in ``docs/config.md``.

The study's identity (the canonical JSON of what determines its numbers, and its hash) is
:mod:`railquake_cli.study.identity`; the train's provenance (preset, overrides, running range) is
:mod:`railquake_cli.study.provenance`. What a run needs beyond the file (the records loaded, the
search settings, every case's task) is resolved once by :mod:`railquake_cli.study.plan`.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import ConfigDict, Field, ValidationError, field_validator, model_validator

from railquake_cli.errors import ConfigError, InputError, ParameterError
from railquake_cli.study.ground import (
    GroundConfig,
    pair_verticals,
    resolve_support_records,
)
from railquake_cli.study.identity import canonical_json
from railquake_cli.study.strict import StrictModel as _Strict
from railquake_cli.study.yamlmap import (
    KeyPath,
    Loader,
    Source,
    check_expansion,
    line_map,
    pydantic_error,
    yaml_error,
)

TOP_LEVEL_KEYS = (
    "name",
    "records",
    "speeds_kmh",
    "periods_s",
    "train",
    "contact",
    "bridge",
    "track",
    "criterion",
    "solver",
    "search",
    "window",
    "measures",
    "execution",
    "ground",
)

# Bounds of hostile input (docs/config.md, "Bounds"; the YAML document's own bounds are in
# railquake_cli.study.yamlmap): a grid axis has at most MAX_AXIS_VALUES values, and a study has
# at most execution.max_cases cases (default DEFAULT_MAX_CASES).
MAX_AXIS_VALUES = 10_000
DEFAULT_MAX_CASES = 100_000
# values a user could mean (docs/config.md): train speeds [km/h] and bridge periods T1 [s]
SPEED_BOUNDS_KMH = (10.0, 600.0)
PERIOD_BOUNDS_S = (0.05, 10.0)


# --------------------------------------------------------------------------------------------
# schema


class RecordsEntry(_Strict):
    """One ``records:`` entry: a source and which of its records (all by default)."""

    source: str = Field(min_length=1)
    ids: list[str] | None = None
    selection: str | dict[str, Any] | None = None
    catalogue: str | None = None

    @model_validator(mode="after")
    def _one_way(self) -> RecordsEntry:
        if self.ids is not None and self.selection is not None:
            raise ValueError("give ids or selection, not both")
        if self.ids is not None and len(self.ids) == 0:
            raise ValueError("ids is empty; list record IDs or leave ids out for all records")
        return self


class GridRange(_Strict):
    """``{from: a, to: b, step: s}``: a, a+s, ..., b (inclusive)."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)
    from_: float = Field(alias="from")
    to: float
    step: float = Field(gt=0)

    def values(self) -> list[float]:
        if not all(math.isfinite(v) for v in (self.from_, self.to, self.step)):
            raise ValueError(
                f"from {self.from_}, to {self.to}, step {self.step}: every one must be finite"
            )
        n = (self.to - self.from_) / self.step
        if n + 1 > MAX_AXIS_VALUES:
            raise ValueError(
                f"from {self.from_} to {self.to} in steps of {self.step} is {math.floor(n) + 1} "
                f"values, more than {MAX_AXIS_VALUES}"
            )
        if n < 0 or abs(n - round(n)) > 1e-6:
            raise ValueError(
                f"from {self.from_} to {self.to} is not a whole number of steps {self.step}"
            )
        return [round(self.from_ + i * self.step, 10) for i in range(int(round(n)) + 1)]


def _default_vary() -> list[Literal["irregularity", "entry_phase", "ground_motion"]]:
    return ["irregularity"]


class SafeRunStopConfig(_Strict):
    """``search.safe_run_stop``: when a run that is still safe may end its coupled part
    (model/safe_stop.py; docs/config.md)."""

    husid: float = Field(default=0.99, gt=0, le=1)
    bridge_decay_times: float = Field(default=2.0, ge=0, le=20)
    quiet_s: float = Field(default=2.0, ge=0, le=60)
    margin: float = Field(default=0.5, gt=0, lt=1)

    def rule(self) -> Any:
        from railquake_cli.model.safe_stop import SafeRunStop

        return SafeRunStop(self.husid, self.bridge_decay_times, self.quiet_s, self.margin)


class SearchConfig(_Strict):
    """The per-case limit search on the record's PGA."""

    method: Literal["bisection", "illinois"] = "bisection"
    steps: int = Field(default=8, ge=1, le=30)
    pga_max_g: float = Field(default=1.0, gt=0, le=20)
    on_safe_at_bound: Literal["censor", "extend"] = "censor"
    extend_factor: float = Field(default=2.0, gt=1, le=10)
    max_extensions: int = Field(default=2, ge=1, le=10)
    check_zero: bool = True
    relative_tolerance: float | None = Field(default=None, gt=0, lt=1)
    on_diverged: Literal["unsafe", "fail"] = "unsafe"
    realizations: int = Field(default=1, ge=1, le=64)
    vary: list[Literal["irregularity", "entry_phase", "ground_motion"]] = Field(
        default_factory=_default_vary, min_length=1
    )
    realization_quantile: float = Field(default=0.5, ge=0, le=1)
    safe_run_stop: SafeRunStopConfig | None = None

    @field_validator("safe_run_stop", mode="before")
    @classmethod
    def _safe_run_stop_switch(cls, v: Any) -> Any:
        # YAML reads off/on as false/true: off (false, "off", null) is none, on (true) the
        # defaults, a mapping its own values
        if v is False or v is None or (isinstance(v, str) and v.lower() in ("off", "none")):
            return None
        if v is True or (isinstance(v, str) and v.lower() == "on"):
            return {}
        return v

    @model_validator(mode="after")
    def _relative_with_bisection(self) -> SearchConfig:
        if self.relative_tolerance is not None and self.method != "bisection":
            raise ValueError("relative_tolerance applies to method: bisection only")
        return self


class WindowConfig(_Strict):
    """The criterion window of each record (after the pre-roll); default the whole record."""

    start_s: float | None = Field(default=None, ge=0)
    duration_s: float | None = Field(default=None, gt=0)
    arias_from: float = Field(default=0.0, ge=0, lt=1)
    arias_to: float = Field(default=1.0, gt=0, le=1)
    max_duration_s: float | None = Field(default=None, gt=0)
    preroll_s: float | None = Field(default=None, ge=0)

    @model_validator(mode="after")
    def _consistent(self) -> WindowConfig:
        if (self.start_s is None) != (self.duration_s is None):
            raise ValueError("give both start_s and duration_s (a fixed window) or neither")
        if self.start_s is not None and self.max_duration_s is not None:
            raise ValueError(
                "max_duration_s applies to the Arias (or whole-record) window only, not a fixed one"
            )
        if not self.arias_from < self.arias_to:
            raise ValueError("arias_from must be less than arias_to")
        return self


class MeasuresConfig(_Strict):
    """How the 15 measures of the limit-state track-surface acceleration are computed."""

    period_min_s: float = Field(default=0.02, gt=0)
    period_max_s: float = Field(default=4.0, gt=0)
    n_periods: int = Field(default=100, ge=2, le=2000)
    damping: float = Field(default=0.05, gt=0, lt=1)
    intensity_period_min_s: float = Field(default=0.1, gt=0)
    intensity_period_max_s: float = Field(default=2.5, gt=0)
    lowpass_hz: float | None = Field(default=25.0, gt=0)
    lowpass_order: int = Field(default=4, ge=1, le=12)
    highpass_hz: float | None = Field(default=None, gt=0)
    highpass_order: int = Field(default=4, ge=1, le=12)
    resample_dt_s: float | None = Field(default=None, gt=0)
    baseline: Literal["none", "demean", "linear"] = "none"
    tail_s: float | None = Field(default=None, ge=0, le=600)
    # the measure definition (docs/measures.md "Measure definitions"; rq remeasure changes it)
    motion: Literal["absolute", "relative"] | dict[str, Literal["absolute", "relative"]] = (
        "absolute"
    )
    processing: Literal["none", "baseline_bandpass"] = "none"
    processing_band_hz: tuple[float, float] = (0.1, 25.0)
    processing_order: int = Field(default=4, ge=1, le=12)
    processing_baseline: Literal["linear", "demean"] = "linear"
    spectrum_period_range_s: tuple[float, float] | None = None

    @model_validator(mode="before")
    @classmethod
    def _one_spectrum_range(cls, data: Any) -> Any:
        if not isinstance(data, dict) or data.get("spectrum_period_range_s") is None:
            return data
        if {"period_min_s", "period_max_s"} & set(data):
            raise ValueError(
                "give the spectrum's period range as spectrum_period_range_s or as "
                "period_min_s / period_max_s, not both"
            )
        rng = data["spectrum_period_range_s"]
        if not (
            isinstance(rng, list | tuple)
            and len(rng) == 2
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in rng)
            and 0 < rng[0] < rng[1]
        ):
            raise ValueError(
                f"spectrum_period_range_s = {rng!r}: expected [lo, hi] in s with 0 < lo < hi"
            )
        return {**data, "period_min_s": float(rng[0]), "period_max_s": float(rng[1])}


MEASURE_DEFINITION_KEYS = (
    "motion",
    "processing",
    "processing_band_hz",
    "processing_order",
    "processing_baseline",
    "spectrum_period_range_s",
)
"""Keys of ``measures:`` that are left out of a study's identity while at their defaults (so the
identity of a study written before they existed does not change)."""


class ExecutionConfig(_Strict):
    """Where and how many cases run at once (does not change results)."""

    workers: int = Field(default=1, ge=1, le=4096)
    backend: Literal["loky", "dask"] = "loky"
    scheduler: str | None = None
    scheduler_timeout_s: float = Field(default=30.0, gt=0, le=3600)
    progress_every_cases: int = Field(default=10, ge=1)
    progress_every_s: float = Field(default=60.0, gt=0)
    max_cases: int = Field(default=DEFAULT_MAX_CASES, ge=1)
    geometry_table_max_mib: float = Field(default=256.0, ge=0, le=1 << 20)
    """The largest geometry table one case keeps [MiB] (per worker: the positions, sines and
    irregularity of every wheelset at every step, shared by the case's runs; 0: none). It changes
    no result, only memory and speed (docs/config.md, ``execution``)."""


class StudyConfig(_Strict):
    """The whole study file (docs/config.md)."""

    name: str = Field(min_length=1, max_length=200)
    records: list[RecordsEntry] = Field(min_length=1)
    speeds_kmh: list[float] | GridRange
    periods_s: list[float] | GridRange
    train: dict[str, Any] = Field(default_factory=dict)
    contact: dict[str, Any] = Field(default_factory=dict)
    bridge: dict[str, Any] = Field(default_factory=dict)
    track: dict[str, Any] = Field(default_factory=dict)
    criterion: dict[str, Any] = Field(default_factory=dict)
    solver: dict[str, Any] = Field(default_factory=dict)
    search: SearchConfig = SearchConfig()
    window: WindowConfig = WindowConfig()
    measures: MeasuresConfig = MeasuresConfig()
    execution: ExecutionConfig = ExecutionConfig()
    ground: GroundConfig = GroundConfig()

    @field_validator("train", "contact", "bridge", "track", "criterion", "solver", mode="before")
    @classmethod
    def _none_is_empty(cls, value: Any) -> Any:
        return {} if value is None else value


# --------------------------------------------------------------------------------------------
# the validated study


@dataclass(frozen=True)
class StudyRecord:
    """One record of the study: its metadata and how to load it."""

    meta: Any  # railquake_cli.records.RecordMeta
    source: str  # the source spec as written in the study
    catalogue: str | None  # resolved catalogue path, if any
    base_dir: str  # folder relative source paths are relative to
    vertical_id: str | None = None  # the paired vertical component (ground.vertical: record)
    support_files: tuple[str, ...] | None = None
    """The given motion of each support, 0 … n_spans (``ground.spatial.support_records``)."""


@dataclass(frozen=True)
class Study:
    """A validated study: everything ``rq run`` needs, nothing raw."""

    path: Path
    text: str
    config: StudyConfig
    params: Any  # railquake_cli.model.params.ModelParams
    measure_options: Any  # railquake_cli.measures.MeasureOptions
    records: tuple[StudyRecord, ...]
    speeds_kmh: tuple[float, ...]
    periods_s: tuple[float, ...]
    canonical: str
    sha256: str
    lines: Mapping[KeyPath, int] = dataclasses.field(default_factory=dict)
    measure_definition: Any = None  # railquake_cli.measures.definition.MeasureDefinition
    skipped_no_vertical: tuple[str, ...] = ()
    """Records left out because their source holds no vertical (``ground.missing_vertical:
    skip``), as ``SOURCE/ID``."""

    def error(self, path: Sequence[str | int], message: str) -> ConfigError:
        """A ``FILE:LINE: key.path: message`` error about this study's key ``path``."""
        return Source(str(self.path), self.lines).error(path, message)

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self.records), len(self.speeds_kmh), len(self.periods_s))

    @property
    def n_cases(self) -> int:
        a, b, c = self.shape
        return a * b * c


_PARAM_SECTIONS = ("train", "contact", "track", "bridge", "criterion", "solver")


def load_study(path: str | Path, resolve_records: bool = True) -> Study:
    """Read and validate a study file.

    Parameters
    ----------
    path
        The YAML study file.
    resolve_records
        Open the record sources and resolve ``ids``/``selection`` (needed to run; off for a
        schema-only check).

    Raises
    ------
    ConfigError
        ``FILE:LINE: key.path: what is wrong, what is expected``.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such study file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read the study file ({exc})") from None
    return parse_study(text, str(p), base_dir=p.parent, resolve_records=resolve_records)


def parse_study(
    text: str,
    file: str = "<study>",
    base_dir: str | Path = ".",
    resolve_records: bool = True,
) -> Study:
    """Validate a study given as text (see :func:`load_study`)."""
    try:
        node = yaml.compose(text, Loader=Loader)
    except yaml.YAMLError as exc:
        raise yaml_error(exc, file) from None
    except RecursionError:
        raise ConfigError(
            f"{file}:1: (top level): nested too deeply to read; expected a study file"
        ) from None
    if node is None:
        raise ConfigError(f"{file}:1: (top level): the file is empty; expected a study mapping")
    check_expansion(node, file)
    lines: dict[KeyPath, int] = {}
    line_map(node, (), lines, file)
    src = Source(file, lines)
    try:
        data = yaml.load(text, Loader=Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:  # e.g. a !!python/object tag: refused, nothing is run
        raise yaml_error(exc, file) from None
    if not isinstance(data, dict):
        raise src.error((), "expected a mapping of study keys (name, records, speeds_kmh, ...)")
    try:
        config = StudyConfig.model_validate(data)
    except ValidationError as exc:
        raise pydantic_error(exc, src, data, StudyConfig) from None

    speeds = _grid(config.speeds_kmh, "speeds_kmh", "km/h", src, SPEED_BOUNDS_KMH)
    periods = _grid(config.periods_s, "periods_s", "s", src, PERIOD_BOUNDS_S)
    _check_size(config, len(speeds) * len(periods), src, "speeds x periods")
    params = _model_params(config, src)
    options = _measure_options(config, src)
    definition = measure_definition(config.measures, src)
    if config.execution.backend == "dask" and config.execution.scheduler is None:
        pass  # a scheduler may come from the command line; checked when the run starts
    records = _resolve_records(config, src, Path(base_dir)) if resolve_records else ()
    skipped: tuple[str, ...] = ()
    if records and config.ground.vertical == "record":
        records, skipped = pair_verticals(config, records, src, Path(base_dir))
    if records and config.ground.spatial.support_records is not None:
        records = resolve_support_records(config, records, src, Path(base_dir))
    if records:
        _check_size(config, len(records) * len(speeds) * len(periods), src, "cases")
    _check_window(config.window, records, src)
    canonical = canonical_json(config, records, params, options, speeds, periods)
    return Study(
        path=Path(file),
        text=text,
        config=config,
        params=params,
        measure_options=options,
        records=records,
        speeds_kmh=speeds,
        periods_s=periods,
        canonical=canonical,
        sha256=hashlib.sha256(canonical.encode("utf-8")).hexdigest(),
        lines=lines,
        measure_definition=definition,
        skipped_no_vertical=skipped,
    )


def _check_size(config: StudyConfig, n: int, src: Source, what: str) -> None:
    """Refuse a grid larger than execution.max_cases, at the line of its longest axis."""
    limit = config.execution.max_cases
    if n <= limit:
        return
    longest = _axis_length(config.speeds_kmh) >= _axis_length(config.periods_s)
    key = "speeds_kmh" if longest else "periods_s"
    raise src.error(
        (key,),
        f"the study has {n} {what}, more than execution.max_cases = {limit}; expected a "
        "smaller grid, or raise execution.max_cases (docs/config.md, Bounds)",
    )


def _axis_length(value: list[float] | GridRange) -> int:
    if isinstance(value, GridRange):
        return int((value.to - value.from_) / value.step) + 1
    return len(value)


def _grid(
    value: list[float] | GridRange,
    key: str,
    unit: str,
    src: Source,
    bounds: tuple[float, float] = (0.0, math.inf),
) -> tuple[float, ...]:
    if not isinstance(value, GridRange) and len(value) > MAX_AXIS_VALUES:
        raise src.error((key,), f"{len(value)} values; expected at most {MAX_AXIS_VALUES}")
    if isinstance(value, GridRange):
        try:
            values = value.values()
        except ValueError as exc:
            raise src.error((key,), f"{exc}; expected from + n·step = to") from None
    else:
        values = [float(v) for v in value]
    if not values:
        raise src.error((key,), f"empty; expected at least one value [{unit}]")
    for i, v in enumerate(values):
        if not (math.isfinite(v) and v > 0):
            raise src.error((key, i), f"{v!r}: expected a finite number > 0 [{unit}]")
        if not bounds[0] <= v <= bounds[1]:
            raise src.error(
                (key, i),
                f"{v!r}: outside {bounds[0]:g} to {bounds[1]:g} {unit}; expected a value in that "
                "range (docs/config.md, Bounds)",
            )
    for i in range(1, len(values)):
        if values[i] <= values[i - 1]:
            raise src.error(
                (key, i), f"{values[i]!r} after {values[i - 1]!r}: expected increasing values"
            )
    return tuple(values)


_PARAM_MESSAGE = re.compile(r"^(?P<path>[A-Za-z_][\w.]*)(?: = (?P<value>.*?))?: (?P<what>.*)$")


def _model_params(config: StudyConfig, src: Source) -> Any:
    from railquake_cli.model.params import ModelParams

    overrides: dict[str, dict[str, Any]] = {s: dict(getattr(config, s)) for s in _PARAM_SECTIONS}
    params = _preset_params(overrides["train"].pop("preset", None), src)
    parts: dict[str, Any] = {}
    if config.window.preroll_s is not None:
        if "preroll_s" in overrides["solver"]:
            raise src.error(
                ("window", "preroll_s"),
                "also given as solver.preroll_s; expected it in one place (window.preroll_s)",
            )
        overrides["solver"]["preroll_s"] = config.window.preroll_s
    for section in _PARAM_SECTIONS:
        base = getattr(params, section)
        values = overrides[section]
        names = sorted(f.name for f in dataclasses.fields(base))
        for key in values:
            if key not in names:
                hint = difflib.get_close_matches(key, names, n=1)
                did = f" (did you mean {hint[0]}?)" if hint else ""
                raise src.error(
                    (section, key),
                    f"unknown parameter{did}; expected one of {', '.join(names)} "
                    "(docs/config.md, railquake_cli/model/params.py)",
                )
            default = getattr(base, key)
            if isinstance(values[key], bool) and not isinstance(default, bool):
                raise src.error(
                    (section, key),
                    f"{values[key]!r}: true/false where {default!r} is the default; expected "
                    + {int: "a whole number", float: "a number", str: "a string"}.get(
                        type(default), "a value of the default's kind"
                    ),
                )
        try:
            parts[section] = base.with_overrides(values)
        except ParameterError as exc:
            raise _parameter_error(exc, section, src) from None
    try:
        result = ModelParams(**parts)
        result.validate()
    except ParameterError as exc:
        raise _parameter_error(exc, "", src) from None
    return result


def _preset_params(name: Any, src: Source) -> Any:
    """The model parameters of train preset ``name`` (None: the default preset, whose values
    are the dataclass defaults): the base the study's ``train:``/``contact:`` fields override."""
    from railquake_cli.model.params import ModelParams
    from railquake_cli.model.presets import load_preset

    if name is None:
        return ModelParams()
    if not isinstance(name, str):
        raise src.error(("train", "preset"), f"{name!r}: expected a preset name (rq train show)")
    try:
        return load_preset(name).model_params(ModelParams())
    except ConfigError as exc:
        raise src.error(("train", "preset"), str(exc)) from None


def _parameter_error(exc: ParameterError, section: str, src: Source) -> ConfigError:
    text = str(exc)
    match = _PARAM_MESSAGE.match(text)
    if match is None:
        return src.error((section,) if section else (), text)
    path: list[str | int] = list(match.group("path").split("."))
    if path[0] == "solver" and path[1:] == ["preroll_s"] and src.lines.get(("window", "preroll_s")):
        path = ["window", "preroll_s"]
    value = match.group("value")
    what = match.group("what")
    return src.error(path, f"{value}: {what}" if value is not None else what)


def _measure_options(config: StudyConfig, src: Source) -> Any:
    m = config.measures
    if m.period_max_s <= m.period_min_s:
        raise src.error(("measures", "period_max_s"), "expected more than period_min_s")
    if m.intensity_period_max_s <= m.intensity_period_min_s:
        raise src.error(
            ("measures", "intensity_period_max_s"), "expected more than intensity_period_min_s"
        )
    try:
        return measure_options_of(m)
    except ParameterError as exc:
        raise src.error(("measures",), str(exc)) from None


def measure_options_of(m: MeasuresConfig) -> Any:
    """The :class:`~railquake_cli.measures.MeasureOptions` of a ``measures:`` section
    (ParameterError for an impossible combination)."""
    from railquake_cli.measures import MeasureOptions

    return MeasureOptions(
        damping=m.damping,
        period_min_s=m.period_min_s,
        period_max_s=m.period_max_s,
        n_periods=m.n_periods,
        intensity_period_min_s=m.intensity_period_min_s,
        intensity_period_max_s=m.intensity_period_max_s,
        baseline=m.baseline,
    )


def measure_definition(m: MeasuresConfig, src: Source | None = None) -> Any:
    """The :class:`~railquake_cli.measures.definition.MeasureDefinition` of a ``measures:``
    section (``src``: where to point a bad key; None raises the ParameterError)."""
    from railquake_cli.measures.definition import MeasureDefinition

    by: tuple[tuple[str, str], ...] = ()
    motion = m.motion
    if isinstance(motion, dict):
        by = tuple((str(k), str(v)) for k, v in motion.items() if k != "default")
        motion = motion.get("default", "absolute")
    try:
        return MeasureDefinition(
            motion=motion,
            motion_by_measure=by,
            processing=m.processing,
            processing_band_hz=m.processing_band_hz,
            processing_order=m.processing_order,
            processing_baseline=m.processing_baseline,
        )
    except ParameterError as exc:
        if src is None:
            raise
        text = str(exc)
        key = text.split(" ", 1)[0].split(":", 1)[0]
        path: tuple[str, ...] = (
            tuple(key.split(".")[:2]) if key.startswith("measures.") else ("measures",)
        )
        raise src.error(path, text.split(": ", 1)[-1] if ": " in text else text) from None


def _resolve_records(config: StudyConfig, src: Source, base_dir: Path) -> tuple[StudyRecord, ...]:
    from railquake_cli.records import open_source

    out: list[StudyRecord] = []
    seen: dict[tuple[str, str], int] = {}
    for n, entry in enumerate(config.records):
        where = ("records", n)
        try:
            source = open_source(entry.source, catalogue=entry.catalogue, base_dir=base_dir)
            metas = {m.id: m for m in source.list()}
        except InputError as exc:
            raise src.error(where + ("source",), str(exc)) from None
        order = list(metas)
        if entry.ids is not None:
            ids = list(entry.ids)
            for k, rid in enumerate(ids):
                if rid not in metas:
                    hint = difflib.get_close_matches(rid, order, n=1)
                    did = f" (did you mean {hint[0]}?)" if hint else ""
                    raise src.error(
                        where + ("ids", k),
                        f"{rid!r} is not a record of {entry.source}{did}; "
                        f"see `rq records list {entry.source}`",
                    )
        elif entry.selection is not None:
            ids = _selection_ids(entry, list(metas.values()), src, where, base_dir)
            for rid in ids:
                if rid not in metas:
                    raise src.error(
                        where + ("selection",),
                        f"selected record {rid!r} is not a record of {entry.source}",
                    )
        else:
            ids = order
        catalogue = None
        if entry.catalogue is not None:
            catalogue = str((base_dir / entry.catalogue).resolve())
        for rid in ids:
            key = (entry.source, rid)
            if key in seen:
                raise src.error(
                    where, f"record {rid} of {entry.source} is listed twice; expected it once"
                )
            seen[key] = n
            out.append(StudyRecord(metas[rid], entry.source, catalogue, str(base_dir)))
    if not out:
        raise src.error(("records",), "no records selected; expected at least one")
    return tuple(out)


def _check_window(window: WindowConfig, records: Sequence[StudyRecord], src: Source) -> None:
    if window.start_s is None or window.duration_s is None:
        return
    end = window.start_s + window.duration_s
    for r in records:
        length = (r.meta.npts - 1) * r.meta.dt_s
        if end > length + 1e-9:
            raise src.error(
                ("window", "duration_s"),
                f"the window ends at {end:g} s but record {r.meta.id} lasts {length:g} s; "
                "expected start_s + duration_s within every record (or the default: the whole record)",
            )


_SELECTION_KEYS = {
    "per_bin",
    "seed",
    "magnitude_edges",
    "distance_edges_km",
    "distance",
    "one_per_rsn",
    "strict",
}


def _selection_ids(
    entry: RecordsEntry,
    metas: list[Any],
    src: Source,
    where: KeyPath,
    base_dir: Path,
) -> list[str]:
    from railquake_cli.records import selection as sel

    spec = entry.selection
    if isinstance(spec, str):
        try:
            chosen = sel.read_selection(base_dir / spec)
        except InputError as exc:
            raise src.error(where + ("selection",), str(exc)) from None
        return list(chosen.ids)
    assert spec is not None
    unknown = sorted(set(spec) - _SELECTION_KEYS)
    if unknown:
        raise src.error(
            where + ("selection", unknown[0]),
            f"unknown key; expected one of {', '.join(sorted(_SELECTION_KEYS))}",
        )
    for key in ("per_bin", "seed"):
        if key not in spec:
            raise src.error(where + ("selection",), f"missing key {key!r} (cloud-chart bins)")
    kwargs = dict(spec)
    try:
        chosen = sel.select_cloud(metas, source=entry.source, catalogue=entry.catalogue, **kwargs)
    except (InputError, TypeError, ValueError) as exc:
        raise src.error(where + ("selection",), str(exc)) from None
    return list(chosen.ids)
