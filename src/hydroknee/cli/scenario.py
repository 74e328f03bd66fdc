"""``hydroknee scenario show`` and ``hydroknee scenario check``."""

from __future__ import annotations

import click

from ..params import ALL_CONTROLLERS
from .common import (Group, InputError, controller_switches, load_scenario, parse_set,
                     preset_option, scenario_option, set_option, strict_option)


@click.group(cls=Group)
def scenario():
    """Show or check scenario files (format: docs/scenarios.md)."""


@scenario.command("show")
@scenario_option
@preset_option
@click.option("--controller", type=click.Choice(list(ALL_CONTROLLERS)), default=None,
              help="set the switches of a study controller or open-loop")
@set_option
@click.option("--no-comments", is_flag=True, help="the canonical form (what is hashed)")
def scenario_show(scenario_file, preset, controller, overrides, no_comments):
    """Print the complete resolved scenario as TOML (every key, with units).

    Start a scenario of your own from a preset: hydroknee scenario show --preset
    retuned > mine.toml
    """
    from ..provenance import scenario_text

    values = controller_switches(controller)
    values.update(parse_set(overrides))
    sc = load_scenario(scenario_file, preset, values, None)
    click.echo(sc.canonical_toml() if no_comments else scenario_text(sc), nl=False)


@scenario.command("check")
@click.argument("scenario_file", metavar="FILE.toml", type=click.Path(dir_okay=False))
@click.option("--controller", type=click.Choice(list(ALL_CONTROLLERS)), default=None,
              help="check for this controller (default: the scenario's switches)")
@click.option("--study", is_flag=True, help="check for the six controllers of `reproduce`")
@set_option
@strict_option
def scenario_check(scenario_file, controller, study, overrides, strict):
    """Validate a scenario file without running it; print its hash."""
    if controller is not None and study:
        raise InputError("--controller and --study are exclusive")
    values = controller_switches(controller)
    values.update(parse_set(overrides))
    sc = load_scenario(scenario_file, None, values, "study" if study else None, strict)
    which = "the study's six controllers" if study else sc.controller_name
    click.echo(f"ok: {scenario_file} is valid for {which}; sha256 {sc.sha256()}")
