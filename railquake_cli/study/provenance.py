"""The train a study runs, as its results record it: the preset, the fields the study overrides,
the preset's running range and the warning when the study's speeds exceed it (DESIGN §2.1;
docs/results-format.md, ``train_preset``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from railquake_cli.study.config import Study, StudyConfig


def train_preset_name(config: StudyConfig) -> str:
    """The train preset a study runs (``train.preset``, default ``crh2-liu2021``)."""
    from railquake_cli.model.presets import DEFAULT_PRESET

    return str(config.train.get("preset") or DEFAULT_PRESET)


def train_provenance(study: Study) -> dict[str, Any]:
    """What a results file records of the train (docs/results-format.md, ``train_preset``):
    the preset, every preset field the study overrides with its value, the preset's running
    range and, when the study's speeds exceed it, the warning ``rq run`` gave."""
    from railquake_cli.model.presets import load_preset, train_overrides

    preset = load_preset(train_preset_name(study.config))
    return {
        "preset": preset.name,
        "overrides": train_overrides(study.params, preset),
        "running_range_kmh": preset.running_range_kmh,
        "running_range_warning": running_range_warning(study),
    }


def running_range_kmh(study: Study) -> float:
    """The running range of the study's train preset [km/h] (the preset's stated range; the
    study's overrides may move the true one, which ``running_range_warning`` says)."""
    from railquake_cli.model.presets import load_preset

    return float(load_preset(train_preset_name(study.config)).running_range_kmh)


def running_range_warning(study: Study) -> str | None:
    """One line when the study's speeds exceed its train preset's running range (DESIGN §2.1:
    beyond it the limits would measure the train's hunting, not the earthquake); None within."""
    from railquake_cli.model.presets import load_preset, train_overrides

    preset = load_preset(train_preset_name(study.config))
    above = [v for v in study.speeds_kmh if v > preset.running_range_kmh + 1e-9]
    if not above:
        return None
    changed = train_overrides(study.params, preset)
    note = (
        f"; the study overrides {len(changed)} of its fields, so the range is the packaged preset's"
        if changed
        else ""
    )
    return (
        f"speeds {', '.join(f'{v:g}' for v in above)} km/h exceed the running range of train "
        f"preset {preset.name} ({preset.running_range_kmh:g} km/h): there the limits may measure "
        f"the train's hunting, not the earthquake (rq train stability {preset.name}){note}"
    )
