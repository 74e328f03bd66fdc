"""``hydroknee experiment``: design an identification experiment, a rig's input file and
the scenario that replays it, checked by simulating it on the scenario first."""

from __future__ import annotations

import math

import click

from .common import (Command, InputError, check_output, force_option, load_scenario,
                     output_error, parse_set, preset_option, scenario_option, set_option)

_POSITIVE = click.FloatRange(min=0, min_open=True)


def parse_band(text: str, rate: float, duration: float) -> tuple[float, float]:
    """``LOW:HIGH`` [Hz] of ``--band``, inside what the record resolves: from ``1 /
    duration`` to below half the sample rate."""
    lo, sep, hi = text.partition(":")
    try:
        band = (float(lo), float(hi)) if sep else None
    except ValueError:
        band = None
    if band is None or not all(math.isfinite(f) and f > 0 for f in band):
        raise InputError(f"--band {text!r}: expected LOW:HIGH in Hz, two numbers > 0, e.g. "
                         "1:50")
    if not band[1] > band[0]:
        raise InputError(f"--band {text!r}: HIGH must exceed LOW")
    if not band[1] < 0.5 * rate:
        raise InputError(f"--band {text!r}: HIGH = {band[1]:g} Hz must be below half the "
                         f"sample rate --rate = {rate:g} Hz (the held samples alias above it)")
    if band[0] * duration < 1.0:
        raise InputError(f"--band {text!r}: LOW = {band[0]:g} Hz must be at least 1 / "
                         f"--duration = {1.0 / duration:.4g} Hz (one period in the record)")
    return band


@click.command(cls=Command)
@scenario_option
@preset_option
@set_option
@click.option("--kind", type=click.Choice(["chirp", "multisine", "prbs", "steps"]),
              default="chirp", show_default=True, help="the excitation signal")
@click.option("--amplitude", type=_POSITIVE, default=3.0, show_default=True,
              help="peak of the signal about its offset [V]")
@click.option("--band", default="1:50", show_default=True,
              help="LOW:HIGH, the frequencies to excite [Hz]")
@click.option("--duration", type=_POSITIVE, default=10.0, show_default=True,
              help="length of the record [s]")
@click.option("--rate", type=_POSITIVE, default=None,
              help="sample rate of the rig [Hz]; default 1 / controller.sample_period, "
                   "or 1000 Hz for continuous control")
@click.option("--offset", type=float, default=None,
              help="offset of the signal [V]; default: no mean flow through the valve, "
                   "corrected from the simulated drift")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="seed of the steps' levels and dwell times")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="output directory: input.csv, experiment.toml, report.md, "
                   "experiment.png, provenance.json")
@force_option
def experiment(scenario_file, preset, overrides, kind, amplitude, band, duration, rate,
               offset, seed, out_dir, force):
    """Design an identification experiment on the scenario's plant: write the rig's
    input file (time, u) and the scenario that replays it with the open-loop controller
    (input.kind = "table"), after simulating it on the scenario: an experiment that
    reaches an end stop or the linkage's reach is refused (exit 2, nothing written), and
    the report says where it comes near the stroke, the pressures or the command limit
    (docs/identify.md).
    """
    from ..experiments.excitation import INPUT_FILE, SCENARIO_NAME, write_experiment
    from ..outputs import OutputExistsError, OutputPathError
    from ..scenario import ScenarioError

    scenario = load_scenario(scenario_file, preset, parse_set(overrides), ())
    if rate is None:
        T = scenario.controller.sample_period
        rate = 1.0 / T if T > 0 else 1000.0
    rows = duration * rate
    if not abs(rows - round(rows)) < 1e-6 * max(1.0, rows) or round(rows) < 16:
        raise InputError(f"--duration {duration:g} s at --rate {rate:g} Hz: must be a whole "
                         "number of samples, at least 16")
    f_band = parse_band(band, rate, duration)
    lim = scenario.plant.command_limit
    if lim > 0 and offset is not None and abs(offset) + amplitude > lim:
        raise InputError(f"--amplitude {amplitude:g} V about --offset {offset:g} V: exceeds "
                         f"plant.command_limit = {lim:g} V, where the valve clips")
    if lim > 0 and amplitude > lim:
        raise InputError(f"--amplitude {amplitude:g} V: exceeds plant.command_limit = "
                         f"{lim:g} V, where the valve clips")
    check_output(out_dir, force)
    try:
        d = write_experiment(scenario, out_dir, kind, amplitude, f_band, duration, rate,
                             seed=seed, offset=offset, force=force)
    except ScenarioError as exc:
        raise InputError("the experiment is not valid on the scenario: "
                         + exc.message()) from None
    except RuntimeError as exc:
        raise InputError(str(exc)) from None
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    click.echo(f"wrote {out_dir}/ ({INPUT_FILE}, {SCENARIO_NAME}, report.md, experiment.png, "
               "provenance.json)")
    click.echo(f"{kind}: {amplitude:g} V about {d.offset:.4g} V, {f_band[0]:g}-{f_band[1]:g} "
               f"Hz, {duration:g} s at {rate:g} Hz")
    for m in d.margins:
        left = "" if not math.isfinite(m["margin"]) else f", {100 * m['margin']:.3g} % left"
        near = "near the limit: " if m["near"] else ""
        click.echo(f"  {near}{m['limit']}: {m['reached']} within {m['what']}{left}")
