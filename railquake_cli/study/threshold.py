"""A threshold study (``rq threshold``): the train's running-safety boundary diagram.

For each speed and each frequency of a synthetic ground motion (a tapered sine or a narrow-band
motion, :mod:`railquake_cli.records.synthetic`) the study's limit search finds the limit PGA on
a bridge of period T1, and each stored measure's value at the limit is read back: the limit and
the measures against the frequency (RTRI's DIASTARS-style diagram), with each measure's scatter
over a band of frequencies (:mod:`railquake_cli.reduce.threshold`).

It is a normal study, run exactly as ``rq run`` runs one (the same engine, lock and resume): the
inputs are written as PEER AT2 files into a folder (by default ``OUT.inputs/`` beside
``OUT.h5``) together with the generated study file ``threshold.yaml`` whose records are
``peer:.`` (that folder) and whose method is the reference method (8-car train, Q/P 0.8,
bisection of 8 halvings on [0, 1 g], censored at the bound, no zero run:
research/harmonic/threshold.py's) or a given study's. Rerunning the same command resumes the
results file; ``rq status``, ``rq rank``, ``rq report`` and ``rq export`` read it as any other.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from railquake_cli.errors import InputError
from railquake_cli.files import write_text_atomically
from railquake_cli.records.synthetic import (
    FREQ_BOUNDS_HZ,
    INPUT_KINDS,
    SyntheticInput,
    write_synthetic_at2,
)
from railquake_cli.reduce.threshold import DEFAULT_BAND_HZ, ThresholdSpectra, check_band
from railquake_cli.study.config import PERIOD_BOUNDS_S, SPEED_BOUNDS_KMH
from railquake_cli.study.engine import RunOptions, RunSummary
from railquake_cli.study.progress import ProgressSink

DEFAULT_TRAIN = "crh2-liu2021"
"""The train preset the built-in parameters are (reported; written to the study only when a
preset is named)."""
DEFAULT_BANDWIDTH_FRACTION = 0.25
"""A narrow-band motion's default width: this fraction of its centre frequency."""
STUDY_FILE = "threshold.yaml"
TEMPLATE_SECTIONS = (
    "train",
    "contact",
    "track",
    "bridge",
    "criterion",
    "solver",
    "search",
    "window",
    "measures",
)
"""The sections taken from a given study (its records, speeds and periods are replaced)."""
REFERENCE_METHOD: dict[str, Any] = {
    "train": {"cars": 8},
    "criterion": {"derailment_coefficient": 0.8},
    "search": {
        "method": "bisection",
        "steps": 8,
        "pga_max_g": 1.0,
        "on_safe_at_bound": "censor",
        "check_zero": False,
    },
}
"""The reference method (configs/reference.yaml; research/harmonic/threshold.py's study)."""


@dataclass(frozen=True)
class ThresholdSpec:
    """What a threshold study computes; checked on construction (InputError naming the
    command's option).

    Parameters
    ----------
    speeds_kmh
        Train speeds [km/h].
    period_s
        The bridge's fundamental lateral period T1 [s].
    freqs_hz
        The inputs' frequencies [Hz] (a narrow-band motion's centre).
    input_kind
        ``sine`` or ``narrowband``.
    bandwidth_hz
        A narrow-band motion's width [Hz] (default :data:`DEFAULT_BANDWIDTH_FRACTION` of each
        frequency); must stay below twice the lowest frequency.
    seed
        The narrow-band phases' seed (default 0).
    band_hz
        (lo, hi) [Hz]: the frequencies each measure's COV is computed over.
    train
        A train preset to write into the study (``train: {preset: NAME}``); None: the
        built-in parameters (:data:`DEFAULT_TRAIN`).
    """

    speeds_kmh: tuple[float, ...]
    period_s: float
    freqs_hz: tuple[float, ...]
    input_kind: str = "sine"
    bandwidth_hz: float | None = None
    seed: int | None = None
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ
    train: str | None = None

    def __post_init__(self) -> None:
        if self.input_kind not in INPUT_KINDS:
            raise InputError(
                f"--input {self.input_kind!r}: expected one of {', '.join(INPUT_KINDS)}"
            )
        if not self.freqs_hz:
            raise InputError("--freqs: no frequencies; expected e.g. --freqs 0.3,0.5,1,2")
        lo_f, hi_f = FREQ_BOUNDS_HZ
        for f in self.freqs_hz:
            if not (math.isfinite(f) and lo_f <= f <= hi_f):
                raise InputError(
                    f"--freqs {f:g}: expected frequencies from {lo_f:g} to {hi_f:g} Hz"
                )
        if not self.speeds_kmh:
            raise InputError("--speeds: no speeds; expected e.g. --speeds 150,250,350")
        lo_v, hi_v = SPEED_BOUNDS_KMH
        for v in self.speeds_kmh:
            if not (math.isfinite(v) and lo_v <= v <= hi_v):
                raise InputError(f"--speeds {v:g}: expected speeds from {lo_v:g} to {hi_v:g} km/h")
        if len(set(self.speeds_kmh)) != len(self.speeds_kmh):
            raise InputError("--speeds: a speed is listed twice; expected each once")
        lo_t, hi_t = PERIOD_BOUNDS_S
        if not (math.isfinite(self.period_s) and lo_t <= self.period_s <= hi_t):
            raise InputError(
                f"--period {self.period_s:g}: expected a period from {lo_t:g} to {hi_t:g} s"
            )
        if self.input_kind == "sine":
            if self.bandwidth_hz is not None:
                raise InputError("--bandwidth: only with --input narrowband")
            if self.seed is not None:
                raise InputError("--seed: only with --input narrowband")
        else:
            bw = self.bandwidth_hz
            if bw is not None:
                if not (math.isfinite(bw) and bw > 0):
                    raise InputError(f"--bandwidth {bw:g}: expected a width > 0 Hz")
                f_min = min(self.freqs_hz)
                if bw >= 2 * f_min:
                    raise InputError(
                        f"--bandwidth {bw:g}: expected less than twice the lowest frequency "
                        f"(2 × {f_min:g} Hz), so that the band stays above 0 Hz"
                    )
            if self.seed is not None and self.seed < 0:
                raise InputError(f"--seed {self.seed}: expected a seed >= 0")
        check_band(self.band_hz)
        if self.train is not None and not self.train.strip():
            raise InputError("--train: empty; expected a preset name (see `rq train show`)")
        ids = [x.record_id for x in self.inputs]
        for f, rid in zip(self.freqs_hz, ids, strict=True):
            if ids.count(rid) > 1:
                raise InputError(f"--freqs {f:g}: listed twice (record {rid}); expected each once")

    @property
    def inputs(self) -> tuple[SyntheticInput, ...]:
        """The synthetic records, one per frequency, in the order of ``freqs_hz``."""
        if self.input_kind == "sine":
            return tuple(SyntheticInput("sine", float(f)) for f in self.freqs_hz)
        seed = 0 if self.seed is None else int(self.seed)
        return tuple(
            SyntheticInput(
                "narrowband",
                float(f),
                bandwidth_hz=(
                    float(self.bandwidth_hz)
                    if self.bandwidth_hz is not None
                    else round(DEFAULT_BANDWIDTH_FRACTION * float(f), 6)
                ),
                seed=seed,
            )
            for f in self.freqs_hz
        )

    @property
    def train_preset(self) -> str:
        """The train preset the study runs (the built-in one when none is named)."""
        return self.train or DEFAULT_TRAIN


def inputs_folder(out: Path) -> Path:
    """The default inputs folder of a results file: ``OUT.h5`` → ``OUT.inputs``."""
    return out.with_name(out.stem + ".inputs")


def _yaml_block(doc: Mapping[str, Any]) -> str:
    return yaml.safe_dump(dict(doc), sort_keys=False, default_flow_style=False, allow_unicode=True)


def template_sections(template: Path) -> dict[str, Any]:
    """The method sections (:data:`TEMPLATE_SECTIONS`) of a study file, validated first
    (ConfigError at FILE:LINE)."""
    from railquake_cli.study.config import load_study
    from railquake_cli.study.yamlmap import Loader

    study = load_study(template, resolve_records=False)
    data = yaml.load(study.text, Loader=Loader)  # noqa: S506 - a SafeLoader subclass
    return {k: data[k] for k in TEMPLATE_SECTIONS if data.get(k) not in (None, {})}


def threshold_study_text(spec: ThresholdSpec, template: Path | None = None) -> str:
    """The generated study file: the inputs of ``spec`` (``peer:.`` with their IDs), its
    speeds and period, and the reference method (:data:`REFERENCE_METHOD`) or the method
    sections of ``template``; with ``spec.train`` the preset in ``train:``."""
    sections = dict(REFERENCE_METHOD) if template is None else template_sections(template)
    if spec.train is not None:
        sections["train"] = {**dict(sections.get("train") or {}), "preset": spec.train}
    ordered = {k: sections[k] for k in TEMPLATE_SECTIONS if k in sections}
    method = "the reference method" if template is None else f"the method of {template.name}"
    what = (
        "tapered sines"
        if spec.input_kind == "sine"
        else "narrow-band motions (seed " + str(spec.inputs[0].seed) + ")"
    )
    head = (
        f"# written by rq threshold: {method} on {what} (railquake_cli.study.threshold);\n"
        "# rerunning the same rq threshold command resumes its results file\n"
        f"name: threshold-{spec.input_kind}-T{spec.period_s:g}\n"
        "records:\n  - source: peer:.\n    ids:\n"
        + "".join(f"      - {x.record_id}\n" for x in spec.inputs)
        + f"speeds_kmh: [{', '.join(repr(float(v)) for v in spec.speeds_kmh)}]\n"
        f"periods_s: [{float(spec.period_s)!r}]\n"
    )
    return head + _yaml_block(ordered)


def write_threshold_inputs(spec: ThresholdSpec, folder: Path, template: Path | None = None) -> Path:
    """Write the AT2 files of ``spec``'s inputs and the study file :data:`STUDY_FILE` into
    ``folder`` (created; a file that already holds the same text is left alone); returns the
    study file's path."""
    if folder.exists() and not folder.is_dir():
        raise InputError(f"--inputs {folder}: is a file, expected a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--inputs {folder}: cannot create the folder ({exc})") from None
    text = threshold_study_text(spec, template)
    for x in spec.inputs:
        write_synthetic_at2(folder / f"{x.record_id}.AT2", x.accel_g(), x.dt_s, x.title)
    study = folder / STUDY_FILE
    try:
        same = study.is_file() and study.read_text(encoding="utf-8") == text
    except (OSError, UnicodeDecodeError):
        same = False
    if not same:
        write_text_atomically(study, text)  # beside the file, renamed into place
    return study


@dataclass(frozen=True)
class ThresholdRun:
    """A threshold study run (or resumed) and reduced."""

    spec: ThresholdSpec
    results_path: Path
    inputs_dir: Path
    study_path: Path
    summary: RunSummary | None
    spectra: ThresholdSpectra
    bracket_upper_pga_g: NDArray[np.float64]
    """(n_speeds, n_freqs) the least amplitude the search found unsafe [g] (NaN: none)."""
    record_ids: tuple[str, ...] = field(default=())


def read_threshold(results_path: Path, spec: ThresholdSpec) -> tuple[ThresholdSpectra, Any]:
    """The threshold spectra of a results file written for ``spec``, and the bracket's upper
    ends (n_speeds, n_freqs) [g]."""
    from railquake_cli.reduce.threshold import threshold_spectra
    from railquake_cli.results import read_results
    from railquake_cli.results.export import bracket_upper_pga_g

    res = read_results(results_path)
    ids = list(res.record_ids)
    try:
        rows = [ids.index(x.record_id) for x in spec.inputs]
    except ValueError:
        raise InputError(f"{results_path}: does not hold this threshold study's records") from None
    upper = bracket_upper_pga_g(res)[rows, :, 0].T
    spectra = threshold_spectra(
        np.asarray(res.speeds_kmh, dtype=np.float64),
        np.array([x.freq_hz for x in spec.inputs]),
        tuple(res.measures),
        dict(res.units),
        res.state[rows, :, 0].T,
        res.limit_pga_g[rows, :, 0].T,
        np.transpose(res.measure_values[rows, :, 0, :], (1, 0, 2)),
        spec.band_hz,
    )
    return spectra, upper


def run_threshold(
    spec: ThresholdSpec,
    out_path: Path,
    inputs_dir: Path | None = None,
    template: Path | None = None,
    options: RunOptions = RunOptions(),
    sink: ProgressSink | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> ThresholdRun:
    """Write the inputs and the study (:func:`write_threshold_inputs`), run or resume it into
    ``out_path`` through :func:`~railquake_cli.study.engine.run_study` (the lock, resume and
    ``--fresh`` of ``rq run``), and reduce it (:func:`read_threshold`).

    Raises
    ------
    LockHeld
        Another run writes ``out_path`` (checked before the inputs are written, and again by
        the engine).
    ConfigError
        ``out_path`` holds another study (other inputs, speeds, period or method).
    """
    from railquake_cli.results.lock import OutputLock
    from railquake_cli.study.config import load_study
    from railquake_cli.study.engine import run_study

    out = out_path.resolve() if out_path.is_symlink() else out_path
    folder = inputs_dir if inputs_dir is not None else inputs_folder(out)
    if folder.resolve() == out.resolve():
        raise InputError(f"--inputs {folder}: is the results file; expected a folder")
    with OutputLock(out):  # a running study's inputs are not rewritten under it
        study_path = write_threshold_inputs(spec, folder, template)
    study = load_study(study_path)
    summary = run_study(study, out, options, sink, should_stop)
    spectra, upper = read_threshold(out, spec)
    return ThresholdRun(
        spec=spec,
        results_path=out,
        inputs_dir=folder,
        study_path=study_path,
        summary=summary,
        spectra=spectra,
        bracket_upper_pga_g=upper,
        record_ids=tuple(x.record_id for x in spec.inputs),
    )


def parse_numbers(text: str | Sequence[str], option: str) -> tuple[float, ...]:
    """Numbers given as ``a,b,c`` (or repeated, or blank-separated) for ``option``; InputError
    naming it for anything that is not a finite number."""
    parts = [text] if isinstance(text, str) else list(text)
    out: list[float] = []
    for part in parts:
        for item in part.replace(",", " ").split():
            try:
                value = float(item)
            except ValueError:
                raise InputError(f"{option} {item!r}: expected a number") from None
            if not math.isfinite(value):
                raise InputError(f"{option} {item!r}: expected a finite number")
            out.append(value)
    return tuple(out)
