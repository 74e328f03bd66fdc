"""The ``hydroknee`` command line.

Exit codes: 0 success; 2 bad input (a message names the key, the value and the
allowed range, and nothing is written); 3 a simulation stopped early at a physical
event (its outputs up to the event are written).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click
from pydantic import ValidationError

from . import presets as preset_module
from .params import CONTROLLERS, Config

EXIT_USAGE = 2
EXIT_EVENT = 3


class InputError(click.ClickException):
    """A user mistake: reported in one message, exit code 2, no traceback."""

    exit_code = EXIT_USAGE

    def show(self, file=None):  # noqa: D102 - click API
        click.echo(f"error: {self.message}", err=True)


def format_validation_error(exc: ValidationError, prefix: str = "") -> str:
    """One line per problem: the dotted key, the value given and what is allowed."""
    lines = []
    for err in exc.errors():
        key = ".".join(str(part) for part in err["loc"])
        key = f"{prefix}{key}" if prefix else key
        if err["type"] == "extra_forbidden":
            lines.append(f"{key}: unknown key")
        else:
            lines.append(f"{key} = {err.get('input')!r}: {err['msg']}")
    return "\n  ".join(lines)


def parse_set(items: tuple[str, ...]) -> dict[str, str]:
    """``KEY=VALUE`` strings to a dict; values stay strings for the records to coerce."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--set {item!r}: expected KEY=VALUE, e.g. plant.valve_gain=3e-6")
        out[key.strip()] = value.strip()
    return out


def resolve_config(preset: str, overrides: dict[str, str]) -> Config:
    """The preset with ``--set`` overrides applied, or an :class:`InputError`."""
    try:
        base = preset_module.get(preset)
    except KeyError:
        raise InputError(f"--preset {preset!r}: unknown; expected one of "
                         f"{', '.join(preset_module.PRESETS)}") from None
    try:
        return preset_module.apply_overrides(base, overrides)
    except KeyError as exc:
        key = exc.args[0]
        fields = sorted(f"{s}.{f}" for s, sub in base.model_dump().items() for f in sub)
        raise InputError(f"--set {key}: unknown key; known keys: {', '.join(fields)}") from None
    except ValidationError as exc:
        raise InputError("invalid configuration:\n  " + format_validation_error(exc)) from None


class _Progress:
    """A tqdm bar that appears only for runs longer than a second."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.bar = None
        self.label = None

    def __call__(self, label: str, done: int, total: int):
        if not self.enabled:
            return
        from tqdm import tqdm

        if label != self.label:
            self.close()
            self.label = label
            self.bar = tqdm(total=total, desc=label, unit="step", unit_scale=True,
                            delay=1.0, leave=False, file=sys.stderr)
        self.bar.n = done
        self.bar.refresh()

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hydroknee")
def main():
    """Simulate hydraulic knee exoskeletons under adaptive backstepping control."""


_preset_option = click.option(
    "--preset", default="paper", show_default=True,
    help=f"named configuration: {', '.join(preset_module.PRESETS)}")
_set_option = click.option(
    "--set", "overrides", multiple=True, metavar="KEY=VALUE",
    help="override a configuration key (dotted, e.g. plant.valve_gain=3e-6); repeatable")


@main.command()
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="results",
              show_default=True, help="output directory")
@_preset_option
@_set_option
@click.option("--seed", type=int, default=None, help="seed of the random disturbance")
@click.option("--no-compare", is_flag=True, help="skip running the other presets for the "
              "side-by-side table")
@click.option("--force", is_flag=True, help="replace an existing output directory")
@click.option("--quiet", is_flag=True, help="no progress bar")
def reproduce(out_dir, preset, overrides, seed, no_compare, force, quiet):
    """Run the paper's study (six controllers) and write figures, CSVs, metrics and report."""
    from .experiments.reproduce import OutputExistsError, reproduce as run

    config = resolve_config(preset, parse_set(overrides))
    if seed is not None and seed < 0:
        raise InputError(f"--seed {seed}: must be >= 0")
    bar = _Progress(not quiet)
    try:
        summary = run(out_dir, preset=preset, config=config, seed=seed,
                      compare=not no_compare, force=force,
                      progress=lambda d, n: bar("simulations", d, n))
    except OutputExistsError as exc:
        raise InputError(str(exc)) from None
    finally:
        bar.close()
    claims = summary["claims"]
    click.echo(f"wrote {out_dir}/ (report.md, metrics.json, runs/*.csv, fig05-fig09 .png/.pdf)")
    for cid, c in claims.items():
        click.echo(f"{cid} {'held' if c['held'] else 'NOT held'}: {c['why']}")


@main.command()
@click.option("--controller", required=True, type=click.Choice(list(CONTROLLERS)),
              help="which controller of the study")
@_preset_option
@click.option("--duration", type=float, default=None, help="simulated horizon [s]")
@click.option("--seed", type=int, default=None, help="seed of the random disturbance")
@_set_option
@click.option("--out", "out_csv", type=click.Path(dir_okay=False), default=None,
              help="write the time series to this CSV file")
@click.option("--quiet", is_flag=True, help="no progress bar")
def simulate(controller, preset, duration, seed, overrides, out_csv, quiet):
    """Simulate one controller; print its metrics as JSON."""
    from .sim.simulate import simulate as run

    values = parse_set(overrides)
    if duration is not None:
        values["sim.duration"] = str(duration)
    if seed is not None:
        values["sim.seed"] = str(seed)
    config = resolve_config(preset, values)
    bar = _Progress(not quiet)
    try:
        result = run(config, controller, progress=lambda d, n: bar(controller, d, n))
    finally:
        bar.close()
    if out_csv:
        result.to_csv(out_csv)
    click.echo(json.dumps(result.metrics, indent=2))
    if result.stopped_early:
        ev = result.metrics["event"]
        click.echo(f"stopped early: {ev['type']} at t = {ev['time']:.6g} s", err=True)
        sys.exit(EXIT_EVENT)


if __name__ == "__main__":  # pragma: no cover
    main()
