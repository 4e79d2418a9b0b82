"""A study's identity: the canonical JSON of everything that determines its numbers, its hash,
and what changed between two of them.

The config hash is the sha256 of a canonical JSON of the validated sections with every default
filled in, the resolved record list and the effective model parameters and measure options
(``name`` and ``execution`` are left out: they do not change any number). The canonical JSON is
stored in the results file, so a resume can name what changed (:func:`config_diff`) and resume a
file written before ``search.on_diverged`` existed as it was made (:func:`as_file_was_made`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from railquake_cli.study.config import (
        MeasuresConfig,
        SearchConfig,
        Study,
        StudyConfig,
        StudyRecord,
    )


def canonical_json(
    config: StudyConfig,
    records: Sequence[StudyRecord],
    params: Any,
    options: Any,
    speeds: Sequence[float],
    periods: Sequence[float],
) -> str:
    """The canonical JSON of everything that determines a study's numbers (sorted keys)."""
    doc: dict[str, Any] = {
        "speeds_kmh": list(speeds),
        "periods_s": list(periods),
        "records": [f"{r.source}/{r.meta.id}" for r in records],
        "search": search_identity(config.search),
        "window": config.window.model_dump(mode="json", exclude={"preroll_s"}),
        "measures": measures_identity(config.measures),
        "measure_options": dataclasses.asdict(options),
        "model": dataclasses.asdict(params),
    }
    # results files written before solver.iteration existed used the fixed-point iteration: a
    # study that asks for it explicitly hashes as they do, so that they can be resumed
    solver = doc["model"].get("solver", {})
    if solver.get("iteration") == "fixed_point":
        del solver["iteration"]
    # the train's damper elements and anti-roll bar only when set: a study without them hashes
    # as one written before they existed
    from railquake_cli.model.params import BRIDGE_FIELDS_ADDED, TRAIN_FIELDS_ADDED

    for part, added in (("train", TRAIN_FIELDS_ADDED), ("bridge", BRIDGE_FIELDS_ADDED)):
        section = doc["model"].get(part, {})
        for key, default in added.items():
            if key in section and section[key] == default:
                del section[key]
    # the ground-motion input only when it is not the transverse component alone: a study
    # without a vertical hashes as one written before the ground block existed
    if config.ground.vertical != "none":
        doc["ground"] = {
            "vertical": config.ground.vertical,
            "vertical_records": [f"{r.source}/{r.vertical_id}" for r in records],
        }
        if config.ground.vertical_scale != 1.0:
            doc["ground"]["vertical_scale"] = config.ground.vertical_scale
    # the spatially varying input only when it is not the uniform one: a uniform study hashes as
    # one written before the key existed
    if not config.ground.spatial.uniform:
        sp = config.ground.spatial
        doc.setdefault("ground", {})["spatial"] = sp.model_dump(
            mode="json", exclude={"support_records"} if sp.support_records is None else None
        )
    return json.dumps(plain_json(doc), sort_keys=True, separators=(",", ":"), allow_nan=True)


def search_identity(s: SearchConfig) -> dict[str, Any]:
    """The ``search:`` section as the identity holds it: ``on_diverged`` only when it is
    ``unsafe`` (a results file written before the key existed failed a diverged run's case, so
    ``fail`` hashes as that file does), ``safe_run_stop`` only when it is on."""
    doc = s.model_dump(mode="json")
    if s.on_diverged == "fail":
        doc.pop("on_diverged", None)
    # the safe-run stop only when it is on: a study without it hashes as one written before it
    # existed
    if s.safe_run_stop is None:
        doc.pop("safe_run_stop", None)
    return doc


def as_file_was_made(study: Study, file_canonical: str) -> Study | None:
    """The study as a results file written before ``search.on_diverged`` existed was made: with
    ``on_diverged: fail``, when the file's identity has no ``search.on_diverged`` and the study
    leaves the key at its default (an explicit value is the study's own, and must match); None
    otherwise. ``rq run`` resumes such a file with it (docs/config.md, ``search``)."""
    try:
        old = json.loads(file_canonical) if file_canonical else {}
    except json.JSONDecodeError:
        return None
    search = old.get("search") if isinstance(old, dict) else None
    if not isinstance(search, dict) or "on_diverged" in search:
        return None
    if "on_diverged" in study.config.search.model_fields_set or (
        study.config.search.on_diverged == "fail"
    ):
        return None
    config = study.config.model_copy(
        update={"search": study.config.search.model_copy(update={"on_diverged": "fail"})}
    )
    canonical = canonical_json(
        config,
        study.records,
        study.params,
        study.measure_options,
        study.speeds_kmh,
        study.periods_s,
    )
    return dataclasses.replace(
        study,
        config=config,
        canonical=canonical,
        sha256=hashlib.sha256(canonical.encode("utf-8")).hexdigest(),
    )


def measures_identity(m: MeasuresConfig) -> dict[str, Any]:
    """The ``measures:`` section as the identity holds it: the definition keys
    (``config.MEASURE_DEFINITION_KEYS``) only when they differ from their defaults (so the
    identity of a study written before they existed does not change)."""
    from railquake_cli.study.config import MEASURE_DEFINITION_KEYS

    default = type(m)()
    doc = m.model_dump(mode="json")
    for key in MEASURE_DEFINITION_KEYS:
        if getattr(m, key) == getattr(default, key):
            doc.pop(key, None)
    return doc


def plain_json(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): plain_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain_json(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def config_diff(old_canonical: str, new_canonical: str, limit: int = 6) -> list[str]:
    """Human-readable differences between two canonical configs (key path: old -> new)."""
    try:
        old = json.loads(old_canonical) if old_canonical else {}
    except json.JSONDecodeError:
        old = {}
    new = json.loads(new_canonical)
    out: list[str] = []
    old_recs, new_recs = old.get("records", []), new.get("records", [])
    if old_recs != new_recs:
        added = [r for r in new_recs if r not in old_recs]
        removed = [r for r in old_recs if r not in new_recs]
        parts = []
        if added:
            parts.append(f"added {', '.join(added[:3])}{' ...' if len(added) > 3 else ''}")
        if removed:
            parts.append(f"removed {', '.join(removed[:3])}{' ...' if len(removed) > 3 else ''}")
        out.append("records: " + ("; ".join(parts) if parts else "order changed"))
    flat_old = _flatten({k: v for k, v in old.items() if k != "records"})
    flat_new = _flatten({k: v for k, v in new.items() if k != "records"})
    for key in sorted(set(flat_old) | set(flat_new)):
        if key.startswith("measure_options.") and key.replace("measure_options.", "measures.") in (
            set(flat_old) | set(flat_new)
        ):
            continue
        a, b = flat_old.get(key, "(absent)"), flat_new.get(key, "(absent)")
        if a != b:
            out.append(f"{key}: {_short(a)} -> {_short(b)}")
    if len(out) > limit:
        out = out[:limit] + [f"... and {len(out) - limit} more"]
    return out


def _flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(obj, dict):
        out: dict[str, Any] = {}
        for k, v in obj.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: obj}


def _short(value: Any) -> str:
    text = json.dumps(value) if not isinstance(value, str) else value
    return text if len(text) <= 40 else text[:37] + "..."
