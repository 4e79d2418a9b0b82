"""Train presets (DESIGN.md §2.1): packaged vehicle parameter files with a unit and a source for
every value, selected in a study by ``train: {preset: NAME}`` and overridden field by field.

A preset file (``railquake_cli/model/presets/NAME.yaml``) holds ``preset`` (its name),
``description``, ``vehicle``, ``running_range_kmh`` (the speed up to which the vehicle runs the
quiet, irregular bridge without hunting) with ``running_range_evidence``, optional
``references``, an optional ``base`` (another preset whose parameters this one starts from:
its own sections then list only what it changes, each again with unit and source) and two
sections of parameters: ``train`` (every field of
:class:`~railquake_cli.model.params.TrainParams`) and ``contact`` (the vehicle's side of the
wheel–rail contact, :data:`PRESET_CONTACT_FIELDS`). Each parameter is
``{value: x, unit: u, source: "citation"}`` or ``{value: x, unit: u, assumed: "why"}``: exactly
one of ``source`` and ``assumed``, never empty. A preset is complete (no field falls back to a
dataclass default), so it alone determines the vehicle.

The preset's name is *not* part of a study's identity: the identity holds the resolved parameter
values (study/config.py), so a study that names a preset and one that writes the same values
field by field are the same study. The name and the fields a study overrides are provenance
(:func:`train_provenance`), stored beside the results.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from typing import Any

import yaml

from railquake_cli.errors import ConfigError, ParameterError
from railquake_cli.model.damper import DamperLaw, MaxwellDamper, damper_document
from railquake_cli.model.params import ContactParams, ModelParams, TrainParams

DEFAULT_PRESET = "crh2-liu2021"
"""The reference study's train, Table 3 as read by railquake (secondary dampers per side)."""

PRESET_CONTACT_FIELDS = (
    "half_contact_distance_m",
    "conicity",
    "flange_clearance_m",
    "flange_height_m",
)
"""The fields of :class:`ContactParams` that belong to the vehicle (its wheel profile and
wheelset): a preset gives them; the rail's and the contact model's stay the study's."""

_HEAD_KEYS = {
    "preset",
    "description",
    "vehicle",
    "running_range_kmh",
    "running_range_evidence",
    "references",
    "notes",
    "base",
    "train",
    "contact",
}


@dataclass(frozen=True)
class PresetParameter:
    """One parameter of a preset: section (``train``/``contact``), field, value, unit, and its
    source (a citation) or the reason it is assumed."""

    section: str
    name: str
    value: Any
    unit: str
    source: str | None
    assumed: str | None

    @property
    def key(self) -> str:
        return f"{self.section}.{self.name}"

    @property
    def provenance(self) -> str:
        """The citation, or ``assumed: <reason>``."""
        return self.source if self.source is not None else f"assumed: {self.assumed}"


@dataclass(frozen=True)
class TrainPreset:
    """A validated train preset (see the module's docstring)."""

    name: str
    description: str
    vehicle: str
    running_range_kmh: float
    running_range_evidence: str
    parameters: tuple[PresetParameter, ...]
    references: tuple[str, ...] = ()
    notes: str = ""
    base: str | None = None

    def changed_from_base(self) -> tuple[PresetParameter, ...]:
        """The parameters this preset sets itself (all of them without a base)."""
        if self.base is None:
            return self.parameters
        base = load_preset(self.base)
        return tuple(p for p in self.parameters if p != base.parameter(p.key))

    def values(self, section: str) -> dict[str, Any]:
        return {p.name: p.value for p in self.parameters if p.section == section}

    def parameter(self, key: str) -> PresetParameter:
        for p in self.parameters:
            if p.key == key or p.name == key:
                return p
        raise KeyError(key)

    def train(self) -> TrainParams:
        return TrainParams().with_overrides(self.values("train"))

    def contact(self, base: ContactParams | None = None) -> ContactParams:
        return (base or ContactParams()).with_overrides(self.values("contact"))

    def model_params(self, base: ModelParams | None = None) -> ModelParams:
        """``base`` (default: the defaults) with the preset's train and contact fields."""
        base = base or ModelParams()
        return dataclasses.replace(base, train=self.train(), contact=self.contact(base.contact))

    @property
    def assumed(self) -> tuple[PresetParameter, ...]:
        return tuple(p for p in self.parameters if p.assumed is not None)

    def modes(self) -> list[dict[str, Any]]:
        """The car's natural modes with the wheelsets held (docs/model-vehicle.md, "Vehicle
        modes"): name, undamped frequency [Hz] and modal damping ratio, lowest first."""
        from railquake_cli.model.stability import vehicle_modes
        from railquake_cli.model.vehicle import build_car

        return [
            {
                "name": m.name,
                "frequency_hz": round(m.frequency_hz, 4),
                "damping_ratio": round(m.damping_ratio, 4),
            }
            for m in vehicle_modes(build_car(self.train()))
        ]

    def as_dict(self) -> dict[str, Any]:
        """The ``rq train show --json`` document (CLI.md)."""
        return {
            "preset": self.name,
            "description": self.description,
            "vehicle": self.vehicle,
            "running_range_kmh": self.running_range_kmh,
            "running_range_evidence": self.running_range_evidence,
            "parameters": {
                p.key: {
                    "value": p.value,
                    "unit": p.unit,
                    "source": p.provenance,
                    "assumed": p.assumed is not None,
                }
                for p in self.parameters
            },
            "references": list(self.references),
            "notes": self.notes,
            "base": self.base,
            "modes": self.modes(),
            "dampers": self.dampers(),
        }

    def dampers(self) -> dict[str, dict[str, Any]]:
        """The car's dampers as ``rq train show --json`` lists them (CLI.md): the anti-yaw,
        secondary lateral and primary vertical damper, each its element (model/damper.py) with
        its series stiffness and law where the preset gives one (``yaw_damper`` and the like),
        with the linear dashpot in parallel as ``parallel_dashpot_Nspm``; else the linear
        dashpot of the preset's coefficient (no series stiffness, a two-point law)."""
        t = self.train()
        out: dict[str, dict[str, Any]] = {}
        for key, element, coefficient in (
            ("yaw", "yaw_damper", "c_yaw_Nspm"),
            ("secondary_lateral", "secondary_lateral_damper", "csy_Nspm"),
            ("primary_vertical", "primary_vertical_damper", "cpz_Nspm"),
        ):
            damper = getattr(t, element)
            c = getattr(t, coefficient)
            if damper is None:
                out[key] = damper_document(MaxwellDamper(DamperLaw.linear(c)))
            else:
                out[key] = {**damper_document(damper), "parallel_dashpot_Nspm": c}
        return out


def preset_names() -> list[str]:
    """The packaged presets' names, sorted (the default first)."""
    names = sorted(
        p.name[: -len(".yaml")]
        for p in resources.files(__name__).iterdir()
        if p.name.endswith(".yaml")
    )
    return sorted(names, key=lambda n: (n != DEFAULT_PRESET, n))


def load_preset(name: str) -> TrainPreset:
    """The packaged preset ``name``; ConfigError naming the known ones if there is none."""
    names = preset_names()
    if not isinstance(name, str) or name not in names:
        hint = difflib.get_close_matches(str(name), names, n=1)
        did = f" (did you mean {hint[0]}?)" if hint else ""
        raise ConfigError(
            f"train preset {name!r} does not exist{did}; expected one of {', '.join(names)} "
            "(rq train show)"
        )
    return _load_cached(name)


_CACHE: dict[str, TrainPreset] = {}


def _load_cached(name: str) -> TrainPreset:
    if name not in _CACHE:
        text = resources.files(__name__).joinpath(f"{name}.yaml").read_text(encoding="utf-8")
        _CACHE[name] = parse_preset(text, f"preset {name}")
        if _CACHE[name].name != name:
            raise ConfigError(
                f"preset {name}: the file names itself {_CACHE[name].name!r}; expected {name!r}"
            )
    return _CACHE[name]


def parse_preset(text: str, where: str = "preset") -> TrainPreset:
    """Validate a preset document (ConfigError naming ``where`` and the key)."""
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where}: not valid YAML ({exc})") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"{where}: expected a mapping of preset keys")
    unknown = sorted(set(doc) - _HEAD_KEYS)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(unknown)}")
    for key in ("preset", "description", "vehicle", "running_range_evidence"):
        if not isinstance(doc.get(key), str) or not doc[key].strip():
            raise ConfigError(f"{where}: {key}: expected a non-empty text")
    rr = doc.get("running_range_kmh")
    if (
        isinstance(rr, bool)
        or not isinstance(rr, int | float)
        or not (math.isfinite(rr) and rr > 0)
    ):
        raise ConfigError(f"{where}: running_range_kmh = {rr!r}: expected a speed > 0 [km/h]")
    base: TrainPreset | None = None
    if doc.get("base") is not None:
        if doc["base"] == doc["preset"]:
            raise ConfigError(f"{where}: base: a preset cannot extend itself")
        base = load_preset(doc["base"])
    params: list[PresetParameter] = []
    expected = {
        "train": [f.name for f in dataclasses.fields(TrainParams)],
        "contact": list(PRESET_CONTACT_FIELDS),
    }
    for section, names in expected.items():
        block = doc.get(section)
        if block is None and base is not None:
            block = {}
        if not isinstance(block, dict):
            raise ConfigError(f"{where}: {section}: expected a mapping of parameters")
        if base is not None:
            inherited = {p.name: p for p in base.parameters if p.section == section}
            block = {**{n: None for n in inherited}, **block}
        missing = [n for n in names if n not in block]
        extra = sorted(set(block) - set(names))
        if missing:
            raise ConfigError(
                f"{where}: {section}: missing {', '.join(missing)}; a preset gives every field"
            )
        if extra:
            raise ConfigError(
                f"{where}: {section}: unknown parameter(s) {', '.join(extra)}; expected "
                f"{', '.join(names)}"
            )
        for n in names:
            if block[n] is None and base is not None:
                params.append(base.parameter(f"{section}.{n}"))
            else:
                params.append(_parameter(block[n], section, n, where))
    preset = TrainPreset(
        name=doc["preset"],
        description=doc["description"].strip(),
        vehicle=doc["vehicle"].strip(),
        running_range_kmh=float(rr),
        running_range_evidence=" ".join(doc["running_range_evidence"].split()),
        parameters=tuple(params),
        references=(base.references if base is not None else ())
        + tuple(" ".join(str(r).split()) for r in doc.get("references") or ()),
        notes=" ".join(str(doc.get("notes") or "").split()),
        base=base.name if base is not None else None,
    )
    try:
        preset.model_params().validate()
    except ParameterError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    return preset


def _parameter(entry: Any, section: str, name: str, where: str) -> PresetParameter:
    at = f"{where}: {section}.{name}"
    if not isinstance(entry, dict) or "value" not in entry:
        raise ConfigError(
            f"{at}: expected {{value: x, unit: u, source: s}} or {{..., assumed: why}}"
        )
    extra = sorted(set(entry) - {"value", "unit", "source", "assumed"})
    if extra:
        raise ConfigError(f"{at}: unknown key(s) {', '.join(extra)}")
    unit = entry.get("unit")
    if not isinstance(unit, str) or not unit.strip():
        raise ConfigError(f'{at}: unit: expected a unit ("-" for a number without one)')
    source, assumed = entry.get("source"), entry.get("assumed")
    if (source is None) == (assumed is None):
        raise ConfigError(f"{at}: expected exactly one of source (a citation) and assumed (why)")
    for key, text in (("source", source), ("assumed", assumed)):
        if text is not None and (not isinstance(text, str) or not text.strip()):
            raise ConfigError(f"{at}: {key}: expected a non-empty text")
    value = entry["value"]
    default = getattr(TrainParams() if section == "train" else ContactParams(), name)
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    return PresetParameter(
        section=section,
        name=name,
        value=value,
        unit=unit.strip(),
        source=" ".join(source.split()) if source is not None else None,
        assumed=" ".join(assumed.split()) if assumed is not None else None,
    )


def train_overrides(params: ModelParams, preset: TrainPreset) -> dict[str, Any]:
    """The preset fields whose value in ``params`` differs from the preset's, as
    ``{"train.csy_Nspm": value, ...}`` (empty: the preset as packaged)."""
    return overrides_in(dataclasses.asdict(params), preset)


def overrides_in(model: Mapping[str, Any], preset: TrainPreset) -> dict[str, Any]:
    """:func:`train_overrides` of model parameters given as a mapping of sections (a results
    file's canonical ``model``; a field it lacks is the preset's)."""
    out: dict[str, Any] = {}
    for p in preset.parameters:
        value = (model.get(p.section) or {}).get(p.name, p.value)
        if value != p.value:
            out[p.key] = value
    return out


def provenance_of_canonical(model: Mapping[str, Any]) -> dict[str, Any]:
    """The train of a results file written before presets existed, from its canonical
    ``model`` section: the packaged preset its parameters differ least from (the default on a
    tie), the fields that differ, its running range, ``"inferred": True``."""
    best = min(
        preset_names(),
        key=lambda n: (len(overrides_in(model, load_preset(n))), n != DEFAULT_PRESET),
    )
    preset = load_preset(best)
    return {
        "preset": best,
        "overrides": overrides_in(model, preset),
        "running_range_kmh": preset.running_range_kmh,
        "inferred": True,
    }
