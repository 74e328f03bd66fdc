"""``hydroknee reproduce`` (the paper's study) and ``hydroknee simulate`` (one run)."""

from __future__ import annotations

import json
import sys

import click

from ..params import ALL_CONTROLLERS
from .common import (Command, ControllerName, EVENT_EXIT_CODES, EXIT_EVENT, InputError,
                     Progress,
                     controller_switches, html_option,
                     force_option, load_scenario, output_error, parse_set, preset_option,
                     quiet_option, scenario_option, set_option, strict_option)


def figure_list(names) -> str:
    """``fig05-fig10 .png/.pdf`` for the figure files ``names`` (first and last stem,
    the extensions)."""
    stems = sorted({n.rpartition(".")[0] for n in names})
    exts = sorted({n.rpartition(".")[2] for n in names}, key=lambda e: e != "png")
    first, last = stems[0].partition("_")[0], stems[-1].partition("_")[0]
    span = first if first == last else f"{first}-{last}"
    return f"{span} .{'/.'.join(exts)}"


@click.command(cls=Command)
@scenario_option
@preset_option
@set_option
@click.option("--seed", type=int, default=None, help="seed of the random disturbance")
@strict_option
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="results",
              show_default=True, help="output directory (the scenario's output.directory "
              "is a subdirectory of it)")
@click.option("--no-compare", is_flag=True, help="skip running the other presets for the "
              "side-by-side table")
@click.option("--pdf", is_flag=True, help="also write each figure as PDF (default: PNG only)")
@html_option
@force_option
@quiet_option
def reproduce(scenario_file, preset, overrides, seed, strict, out_dir, no_compare, pdf, html,
              force, quiet):
    """Run the paper's study (six controllers) and write figures, CSVs, metrics and report.

    Figs 5-9 are drawn for any scenario; Fig. 10 (the retuned preset's controllers at
    lower sample rates) only for the paper's study (the presets paper, calibrated and
    retuned, any horizon and seed). The result directory also carries scenario.toml (the
    resolved scenario) and provenance.json (version, seed, scenario hash). A controller
    stopped by an event is recorded and the others still run (exit code 0).
    """
    from ..runner import OutputExistsError, OutputPathError, reproduce as run, result_directory

    values = parse_set(overrides)
    if seed is not None:
        values["simulation.seed"] = str(seed)
    scenario = load_scenario(scenario_file, preset, values, "study", strict)
    bar = Progress(not quiet)
    try:
        final = result_directory(out_dir, scenario)
        summary = run(scenario, out_dir, force=force, compare=not no_compare, validate=False,
                      progress=lambda d, n: bar("simulations", d, n, "run"), pdf=pdf,
                      html=html)
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    finally:
        bar.close()
    click.echo(f"wrote {final}/ (report.md, metrics.json, runs/*.csv, "
               f"{figure_list(summary['figures'])}, scenario.toml, provenance.json"
               + (", report.html)" if html else ")"))
    if not summary["fig10"]["drawn"]:
        click.echo(summary["fig10"]["why"], err=True)
    for name, metrics in summary["controllers"].items():
        ev = metrics.get("event")
        if ev:
            click.echo(f"{name} stopped early: {ev['type']} at t = {ev['time']:.6g} s "
                       f"(runs/{name}.csv holds the series up to it)", err=True)
    from ..paper.claims import reference_note

    note = reference_note(summary["config"]["reference"])
    if note:
        click.echo(note.replace("**", ""))
    for cid, c in summary["claims"].items():
        click.echo(f"{cid} {'held' if c['held'] else 'NOT held'}: {c['why']}")


@click.command(cls=Command)
@scenario_option
@preset_option
@click.option("--controller", type=ControllerName(ALL_CONTROLLERS), default=None,
              help="a controller of the study, or open-loop (the [input] signal; sets the "
                   "controller switches), or a law written in Python by its import path "
                   "package.module:Class (docs/your-controller.md); "
                   "default: the scenario's switches")
@click.option("--duration", type=float, default=None, help="simulated horizon [s]")
@click.option("--seed", type=int, default=None, help="seed of the random disturbance")
@set_option
@strict_option
@click.option("--out", "out_dir", type=click.Path(), default=None,
              help="write the result directory here: the time series CSV, metrics.json, "
                   "scenario.toml, provenance.json; or, for a name ending in .csv, the time "
                   "series to that file and NAME.metrics.json, NAME.scenario.toml, "
                   "NAME.provenance.json beside it")
@click.option("--plot", is_flag=True, help="also write the run's figure (tracking, error "
              "with +-kb, command, pressures) with the results: run.png in the result "
              "directory, or NAME.png beside NAME.csv; needs --out")
@click.option("--pdf", is_flag=True, help="with --plot, the figure as PDF too")
@html_option
@force_option
@quiet_option
def simulate(scenario_file, preset, controller, duration, seed, overrides, strict, out_dir,
             plot, pdf, html, force, quiet):
    """Simulate one controller; print its metrics as JSON.

    Exits 3-8 or 10 if an event stopped the run (3 end_stop_b, 4 end_stop_s, 5
    out_of_reach, 6 barrier_violation, 7 non_finite, 8 integration_unstable, 10
    controller_error: a law written in Python failed; docs/scenarios.md); the outputs up to
    the event are written, the figure of --plot too.
    """
    from ..runner import OutputExistsError, OutputPathError, result_directory, simulate as run

    if plot and out_dir is None:
        raise InputError("--plot: the figure is written with the results; give --out "
                         "(a directory, or NAME.csv)")
    if pdf and not plot:
        raise InputError("--pdf: the figure's format; give it with --plot")
    if html and (out_dir is None or out_dir.lower().endswith(".csv")):
        raise InputError("--html: the page is written into a result directory; give --out "
                         "DIR (not NAME.csv)")
    values = controller_switches(controller)
    values.update(parse_set(overrides))
    if duration is not None:
        values["simulation.duration"] = duration
    if seed is not None:
        values["simulation.seed"] = seed
    scenario = load_scenario(scenario_file, preset, values, None, strict)
    if out_dir is not None and out_dir.lower().endswith(".json"):
        click.echo(f"warning: --out {out_dir} names a result directory (it will hold "
                   f"{scenario.output.timeseries}, {scenario.output.metrics}, scenario.toml, "
                   "provenance.json)", err=True)
    label = scenario.controller_name
    bar = Progress(not quiet)
    try:
        result = run(scenario, out=out_dir, force=force, validate=False,
                     progress=lambda d, n: bar(label, d, n), plot=plot, pdf=pdf, html=html)
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    finally:
        bar.close()
    click.echo(json.dumps(result.metrics, indent=2))
    figures = [e for e, on in (("png", plot), ("pdf", pdf)) if on]
    if out_dir is not None and out_dir.lower().endswith(".csv"):
        click.echo(f"wrote {out_dir} (and its .metrics.json, .scenario.toml, "
                   f"{''.join(f'.{e}, ' for e in figures)}.provenance.json)", err=True)
    elif out_dir is not None:
        extra = ([f"run.{'/.'.join(figures)}"] if figures else []) + \
            (["report.html"] if html else [])
        click.echo(f"wrote {result_directory(out_dir, scenario)}/"
                   + (f" ({' and '.join(extra)} with the results)" if extra else ""),
                   err=True)
    if result.stopped_early:
        ev = result.metrics["event"]
        click.echo(f"stopped early: {ev['type']} at t = {ev['time']:.6g} s"
                   + (f": {ev['error']}" if ev.get("error") else ""), err=True)
        sys.exit(EVENT_EXIT_CODES.get(ev["type"], EXIT_EVENT))
