"""``hydroknee scenario show``, ``hydroknee scenario check`` and ``hydroknee scenario
upgrade``."""

from __future__ import annotations

import click

from ..params import ALL_CONTROLLERS, RENAMED_SECTIONS
from .common import (Group, InputError, controller_switches, force_option, load_scenario,
                     output_error, parse_set, preset_option, scenario_option, set_option,
                     strict_option)


@click.group(cls=Group)
def scenario():
    """Show, check or upgrade scenario files (format: docs/scenarios.md)."""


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


@scenario.command("upgrade")
@click.argument("scenario_file", metavar="FILE.toml", type=click.Path(dir_okay=False))
@click.option("--out", "out", type=click.Path(dir_okay=False), default=None,
              metavar="NEW.toml", help="write the upgraded file here (default: rewrite "
              "FILE.toml in place, which needs --force)")
@force_option
def scenario_upgrade(scenario_file, out, force):
    """Rewrite a scenario file of an older layout in the current one (schema_version):
    the sections' new names ([sim] -> [simulation], [linkage] -> [kinematics]), comments
    kept.
    """
    from pathlib import Path

    from ..outputs import OutputExistsError, OutputPathError, atomic_file, check_file_writable
    from ..scenario import SCHEMA_VERSION, ScenarioError, read_toml, upgrade_text

    try:
        data = read_toml(scenario_file)  # a missing, unreadable, non-UTF-8 or non-TOML file
    except ScenarioError as exc:
        raise InputError(exc.message()) from None
    target = Path(out) if out is not None else Path(scenario_file)
    current = data.get("schema_version") == SCHEMA_VERSION and not set(data) & set(
        RENAMED_SECTIONS) and "hold_steps" not in (data.get("disturbance") or {})
    if current and out is None:
        click.echo(f"{scenario_file} is already schema_version {SCHEMA_VERSION}; "
                   "nothing to do")
        return
    try:
        if out is None and not force:
            raise OutputExistsError(f"{scenario_file} would be rewritten in place; pass "
                                    "--force to do so, or --out NEW.toml")
        check_file_writable(target, force)
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    try:
        text = Path(scenario_file).read_bytes().decode("utf-8")
        result = upgrade_text(text, origin=scenario_file)
    except ScenarioError as exc:
        raise InputError(exc.message()) from None
    with atomic_file(target) as fh:
        fh.write(result.text)
    click.echo(f"wrote {target}: " + ("; ".join(result.changes) or "unchanged"))
    if not result.comments_kept:
        click.echo("note: the file's comments and layout could not be kept (its text "
                   "defeats the line-by-line rewrite); it was written from its data",
                   err=True)
