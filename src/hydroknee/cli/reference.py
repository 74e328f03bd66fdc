"""``hydroknee reference show``: the reference's demands, before any loop is closed."""

from __future__ import annotations

from pathlib import Path

import click

from .common import (Group, force_option, load_scenario, output_error, parse_set,
                     preset_option, scenario_option, set_option)


@click.group(cls=Group)
def reference():
    """Look at a scenario's reference (docs/your-exoskeleton.md)."""


@reference.command("show")
@scenario_option
@preset_option
@set_option
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="output directory: reference.png/.pdf, reference.csv, margins.json, "
                   "scenario.toml, provenance.json")
@force_option
def reference_show(scenario_file, preset, overrides, out_dir, force):
    """Plot qd, x1d with the chamber range, the rod speed and the flow the reference
    needs against the valve's capacity at full command; print the margins.

    The scenario is validated first for what the command evaluates (a bad table exits
    2 naming file, column and row; so do a reference beyond the linkage's reach or the
    stroke and an orifice valve without supply, rated flow or full opening). A valve
    too small for the reference is shown, with its margin below 1, not refused.
    """
    from ..experiments.reference_show import summary_text, write_reference_show
    from ..outputs import OutputExistsError, OutputPathError, check_writable
    from ..validation import REFERENCE_CHECKS

    scenario = load_scenario(scenario_file, preset, parse_set(overrides), (),
                             checks=REFERENCE_CHECKS)
    try:
        check_writable(Path(out_dir), force)
        summary = write_reference_show(scenario, out_dir, force=force)
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    click.echo(summary_text(summary), nl=False)
    click.echo(f"wrote {out_dir}/ (reference.png/.pdf, reference.csv, margins.json, "
               "scenario.toml, provenance.json)")
