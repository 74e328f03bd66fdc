"""``hydroknee ladder``: the study's controllers on every rung of the fidelity ladder."""

from __future__ import annotations

import click

from ..control.registry import ALL_CONTROLLERS

from .common import (Command, InputError, Progress, check_output, force_option, html_option,
                     load_scenario, output_error, parse_set, quiet_option, scenario_option,
                     set_option)


@click.command(cls=Command)
@scenario_option
@click.option("--preset", type=click.Choice(["retuned", "physical-2026a", "physical"]), default=None,
              help="whose gains (and reference, disturbance, initial state) the ladder "
              "runs when no --scenario is given; physical climbs to the physical preset's plant, "
              "the others to the physical-2026a preset's  [default: physical]")
@set_option
@click.option("--duration", type=click.FloatRange(min=0, min_open=True), default=None,
              help="horizon of every run [s]; default: the scenario's simulation.duration")
@click.option("--seed", type=click.IntRange(min=0), default=None,
              help="seed of the random disturbance and the sensor noise; default: the "
                   "scenario's simulation.seed")
@click.option("--controllers", "controllers_text", default=None,
              help="comma-separated controllers (default: the six of the study, which the "
                   "claims need), of " + ", ".join(ALL_CONTROLLERS))
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="output directory: report.md, metrics.json, table.csv, ladder.png/.pdf, "
                   "rungs/*.toml, scenario.toml, provenance.json")
@html_option
@force_option
@quiet_option
def ladder(scenario_file, preset, overrides, duration, seed, controllers_text, out_dir, html,
           force, quiet):
    """Run the six controllers of the study on each rung of the fidelity ladder, from the
    paper's valve to the top preset's plant (physical-2026a, or physical for the physical preset and a
    scenario of it; docs/fidelity.md), and write the table, the figure of the settled
    error across rungs and the report.

    Every rung runs even where validation would refuse it (the report lists what it
    says); a run stopped by an event is recorded (exit code 0). A --scenario (e.g. a
    table reference) is the base of every rung: the rungs change only the plant; its
    horizon and seed stand unless --duration or --seed is given.
    """
    from ..experiments.ladder import first_failures, run_ladder, write_ladder
    from ..outputs import OutputExistsError, OutputPathError
    from ..paper.fidelity import LADDER_VERDICT

    from ..params import CONTROLLERS
    from .compare import parse_controllers

    values = parse_set(overrides)
    if seed is not None:
        values["simulation.seed"] = seed
    if scenario_file is None and preset is None:
        preset = "physical"
    names = list(CONTROLLERS) if controllers_text is None else \
        parse_controllers(controllers_text)
    scenario = load_scenario(scenario_file, preset, values, "study" if controllers_text is None
                             else names)
    check_output(out_dir, force)
    bar = Progress(not quiet)
    try:
        result = run_ladder(scenario.preset, scenario,
                            duration=duration,
                            controllers=names, verdict=LADDER_VERDICT,
                            progress=lambda d, n: bar("runs", d, n, "run"))
        write_ladder(result, out_dir, force=force, scenario=scenario, html=html)
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    except ValueError as exc:
        raise InputError(str(exc)) from None
    finally:
        bar.close()
    click.echo(f"wrote {out_dir}/ (report.md, metrics.json, table.csv, ladder.png/.pdf, "
               "rungs/*.toml, scenario.toml, provenance.json"
               + (", report.html)" if html else ")"))
    sim = result.configs[0].simulation
    click.echo(f"horizon {sim.duration:g} s, seed {sim.seed}")
    for name, f in first_failures(result).items():
        where = "tracks on every rung" if f["rung"] is None else \
            f"stops tracking on rung {f['index'] + 1} ({f['rung']}): {f['why']}"
        click.echo(f"{name}: {where}")
