"""``rq train show`` / ``rq train stability``: the train presets, their parameters with unit and
source, and their running range (the computations: :mod:`railquake_cli.model.presets`,
:mod:`railquake_cli.study.running`)."""

from __future__ import annotations

from typing import Any

import click

from railquake_cli.cli.output import json_option, print_json, print_table
from railquake_cli.errors import InputError


@click.group("train")
def train_group() -> None:
    """The train presets: their parameters with unit and source (show) and their running range,
    the linear critical speed and the quiet, irregular bridge per speed (stability).

    \b
    Example:
      rq train show
      rq train show crh2-liu2021
      rq train stability crh2-liu2021 --speeds 300,350,400
    """


@train_group.command("show")
@click.argument("preset", required=False)
@json_option
def show_command(preset: str | None, as_json: bool) -> None:
    """Without PRESET, the packaged presets with their description and running range; with it,
    every parameter of PRESET with its value, unit and source (or why it is assumed), the
    evidence for its running range and the car's lowest natural modes (wheelsets held). A study selects a preset with train: {preset: NAME} and
    overrides any field beside it.

    \b
    Example:
      rq train show
      rq train show crh2-liu2021-per-bogie --json
    """
    from railquake_cli.model.presets import load_preset, preset_names

    if preset is None:
        presets = [load_preset(n) for n in preset_names()]
        if as_json:
            print_json(
                {
                    "presets": [
                        {
                            "preset": p.name,
                            "description": p.description,
                            "running_range_kmh": p.running_range_kmh,
                            "base": p.base,
                            "assumed_parameters": len(p.assumed),
                        }
                        for p in presets
                    ]
                }
            )
            return
        print_table(
            ["preset", "running range km/h", "assumed", "description"],
            [[p.name, f"{p.running_range_kmh:g}", len(p.assumed), p.description] for p in presets],
            title="train presets (rq train show NAME for the parameters and their sources)",
        )
        return
    p = load_preset(preset)
    if as_json:
        print_json(p.as_dict())
        return
    rows = [[q.key, _value(q.value), q.unit, q.provenance] for q in p.parameters]
    print_table(["parameter", "value", "unit", "source"], rows, title=f"{p.name}: {p.description}")
    click.echo(f"vehicle: {p.vehicle}")
    click.echo(f"running range: up to {p.running_range_kmh:g} km/h; {p.running_range_evidence}")
    if p.base:
        changed = ", ".join(q.key for q in p.changed_from_base())
        click.echo(f"based on {p.base}, changing {changed}")
    modes = p.modes()
    click.echo(
        "modes with the wheelsets held: "
        + ", ".join(
            f"{m['name']} {m['frequency_hz']:.3g} Hz (ζ {m['damping_ratio']:.2f})"
            for m in modes[:6]
        )
    )
    n = len(p.assumed)
    click.echo(f"{n} of {len(p.parameters)} parameters are assumed (no published value found)")
    for ref in p.references:
        click.echo(f"reference: {ref}")


def _value(v: Any) -> str:
    if v is None:
        return "none"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, dict) and "law" in v:  # a damper element (docs/config.md)
        from railquake_cli.model.damper import damper_from_config

        d = damper_from_config(v, "damper")
        assert d is not None
        slopes, rates = d.law.slopes_Nspm, d.law.rates_mps[1:-1]
        law = f"{slopes[0]:.6g} N·s/m"
        for c, r in zip(slopes[1:], rates, strict=False):
            law += f" to {r:.6g} m/s, then {c:.6g}"
        k = d.series_stiffness_Npm
        return law if k is None else f"{k:.6g} N/m in series with {law}"
    return str(v)


def _speeds(text: str) -> list[float]:
    try:
        speeds = [float(s) for s in text.replace(" ", "").split(",") if s]
    except ValueError:
        raise InputError(f"--speeds {text!r}: expected speeds in km/h, e.g. 300,350,400") from None
    if not speeds or not all(10.0 <= v <= 600.0 for v in speeds):
        raise InputError(f"--speeds {text!r}: expected speeds from 10 to 600 km/h")
    return sorted(speeds)


def _setting(text: str) -> tuple[str, Any]:
    import yaml

    from railquake_cli.study.yamlmap import Loader

    key, eq, raw = text.partition("=")
    if not eq or not key.strip():
        raise InputError(f"--set {text!r}: expected SECTION.KEY=VALUE, e.g. train.c_yaw_Nspm=2e5")
    try:
        value = yaml.load(raw, Loader=Loader) if raw.strip() else None  # noqa: S506
    except yaml.YAMLError:
        raise InputError(f"--set {key}: value {raw!r} is not valid YAML") from None
    return key.strip(), value


@train_group.command("stability")
@click.argument("preset")
@click.option("--speeds", required=True, metavar="V,V,...", help="Speeds [km/h], e.g. 300,350,400.")
@click.option(
    "--set",
    "settings",
    multiple=True,
    metavar="SECTION.KEY=VALUE",
    help="Change one train, contact or track field (e.g. train.c_yaw_Nspm=2e5, "
    "contact.conicity=0.1, track.seed=2). Repeat.",
)
@click.option(
    "--cars",
    type=click.IntRange(1, 16),
    default=1,
    show_default=True,
    help="Cars on the quiet bridge (they are uncoupled; one shows the vehicle's behaviour).",
)
@click.option(
    "--duration",
    "duration_s",
    type=click.FloatRange(min=2.0, max=600.0),
    default=60.0,
    show_default=True,
    help="Length of each quiet-bridge run [s].",
)
@click.option(
    "--period",
    "period_s",
    type=click.FloatRange(min=0.05, max=10.0),
    default=0.3,
    show_default=True,
    help="The quiet bridge's lateral period T1 [s].",
)
@json_option
def stability_command(
    preset: str,
    speeds: str,
    settings: tuple[str, ...],
    cars: int,
    duration_s: float,
    period_s: float,
    as_json: bool,
) -> None:
    """The running range of a train preset: its linear critical speed (eigenvalues of one car on
    rigid, smooth, straight track) and, per speed, the train on the quiet, irregular bridge (no
    earthquake): max Q/P, the wheel-rail lateral displacement's rms (the largest 2-s value in
    the run's second half), its dominant frequency, and the instability criterion of
    EN 14363 / UIC 518 (the 100-m sliding rms of a wheelset's guiding forces, band-passed
    f0 +/- 2 Hz, against half of Prud'homme's limit). "hunting": that criterion, or a
    flange-to-flange limit cycle (rms >= flange clearance / sqrt 2). Beyond the last clean
    speed a study's limits would measure hunting, not the earthquake.

    \b
    Example:
      rq train stability crh2-liu2021 --speeds 300,350,380,400
      rq train stability crh2-liu2021 --speeds 350 --set train.c_yaw_Nspm=2e5 --json
    """
    from railquake_cli.model.presets import load_preset
    from railquake_cli.study.running import preset_params, stability_report

    speed_list = _speeds(speeds)
    parsed = [_setting(s) for s in settings]
    params = preset_params(preset, [("train.cars", cars), *parsed])
    doc = stability_report(params, speed_list, period_s=period_s, duration_s=duration_s)
    p = load_preset(preset)
    doc = {
        "preset": p.name,
        "set": dict(parsed),
        "running_range_kmh": p.running_range_kmh,
        **doc,
    }
    if as_json:
        print_json(doc)
        return
    crit = doc["linear_critical_speed_kmh"]
    click.echo(
        f"{p.name}{' with ' + ', '.join(f'{k}={v}' for k, v in parsed) if parsed else ''}: "
        + (
            f"linear critical speed {crit:g} km/h ({doc['hunting_frequency_hz']:g} Hz, "
            f"{', '.join(doc['hunting_mode'])})"
            if crit is not None
            else f"linearly stable to {doc['linear_stable_to_kmh']:g} km/h"
        )
    )
    rows = [
        [
            f"{r['speed_kmh']:g}",
            f"{r['max_qp']:.3f}",
            f"{r['rms_dy_mm']:.2f}",
            f"{r['dominant_hz']:.2f}" if r["dominant_hz"] is not None else "-",
            f"{r['sigma_y_rms_kN']:.1f} / {r['sigma_y_limit_kN']:.1f}",
            "yes" if r["hunting"] else "no",
            "yes" if r["unsafe"] else "no",
        ]
        for r in doc["speeds"]
    ]
    print_table(
        ["km/h", "max Q/P", "rms dy mm", "f Hz", "ΣY rms / limit kN", "hunting", "Q/P exceeded"],
        rows,
        title=f"quiet, irregular bridge (T1 = {period_s:g} s, {cars} car(s), {duration_s:g} s)",
    )
    clean = doc["runs_without_hunting_to_kmh"]
    ran = (
        f"runs without hunting up to {clean:g} km/h of the speeds run"
        if clean is not None
        else "hunts at the lowest speed run"
    )
    click.echo(f"{ran}; the preset states a running range up to {p.running_range_kmh:g} km/h")


def register(group: click.Group) -> None:
    group.add_command(train_group)
