"""``hydroknee batch``: many independent runs in parallel, one metrics row per run."""

from __future__ import annotations

import itertools
import json
import sys

import click

from ..params import ALL_CONTROLLERS
from .common import (EVENT_EXIT_CODES, Command, ControllerName, InputError, Progress, controller_switches, echo_warnings,
                     force_option, load_scenario, output_error, parse_set, preset_option,
                     quiet_option, scenario_option, set_option, strict_option)


def parse_seeds(text: str) -> list[int]:
    """``"0-99"``, ``"1,2,5"`` or a mix (``"0-3,10"``) to a list of seeds >= 0 (the sweep
    spec's parser, :func:`hydroknee.sweep.spec.parse_seeds`); :class:`InputError` naming
    the part that is wrong."""
    from ..sweep.spec import parse_seeds as parse

    try:
        return parse(text)
    except ValueError as exc:
        raise InputError(f"--seeds {exc}") from None


def parse_vary(items: tuple[str, ...]) -> list[dict[str, str]]:
    """``KEY=V1,V2`` options to the list of variations (their cartesian product)."""
    axes = []
    for item in items:
        key, sep, values = item.partition("=")
        vals = [v.strip() for v in values.split(",") if v.strip()]
        if not sep or not key.strip() or not vals:
            raise InputError(f"--vary {item!r}: expected KEY=V1,V2,... e.g. "
                             "plant.valve_gain=1e-6,3e-6")
        axes.append([(key.strip(), v) for v in vals])
    return [dict(combo) for combo in itertools.product(*axes)] if axes else [{}]


def batch_exit_code(summary: dict) -> int:
    """The exit code of a batch (:func:`hydroknee.runner.batch_summary`): 0 when at least
    one run completed; when every run stopped early, ``simulate``'s code of the event
    that stopped them (:data:`~hydroknee.cli.common.EVENT_EXIT_CODES`), or, for several
    events, of the one that stopped most runs (on a tie, the lowest code)."""
    if summary["completed"] or not summary["events"]:
        return 0
    return min(EVENT_EXIT_CODES[e] for e, n in summary["events"].items()
               if n == max(summary["events"].values()))


def stopped_line(summary: dict) -> str:
    """``"3 of 10 runs stopped early (out_of_reach 2, barrier_violation 1)"``, or ``""``."""
    stopped = summary["runs"] - summary["completed"]
    if not stopped:
        return ""
    events = ", ".join(f"{e} {n}" for e, n in sorted(summary["events"].items(),
                                                     key=lambda kv: (-kv[1], kv[0])))
    return f"{stopped} of {summary['runs']} runs stopped early ({events})"


@click.command(cls=Command)
@click.option("--controller", required=True, type=ControllerName(ALL_CONTROLLERS),
              help="which controller of the study, or open-loop, or a law written in "
                   "Python by its import path package.module:Class (run one after another "
                   "in this process; docs/your-controller.md)")
@scenario_option
@preset_option
@click.option("--seeds", default="0", show_default=True, help="seeds, e.g. 0-99 or 1,2,5")
@click.option("--vary", multiple=True, metavar="KEY=V1,V2,...",
              help="values of a key to run; several --vary run their cartesian product")
@click.option("--duration", type=float, default=None, help="simulated horizon [s]")
@set_option
@strict_option
@click.option("--threads", type=click.IntRange(min=1), default=None,
              help="worker threads (default: all cores)")
@click.option("--out", "out_csv", type=click.Path(dir_okay=False), default=None,
              help="write one metrics row per run to this CSV file, with NAME.scenario.toml "
                   "and NAME.provenance.json beside it")
@click.option("--traces", "traces_dir", type=click.Path(file_okay=False), default=None,
              help="also write each run's time series as DIR/run_<index>.csv")
@force_option
@quiet_option
def batch(controller, scenario_file, preset, seeds, vary, duration, overrides, strict, threads,
          out_csv, traces_dir, force, quiet):
    """Run many simulations in parallel (seeds x variations); print a summary as JSON.

    Every variation is validated for the controller that runs, before anything runs.
    An existing --out table or --traces directory is replaced only with --force. Runs
    stopped by an event are counted on stderr (and in the summary's `stopped`); the exit
    code is 0 when at least one run completed, and when every run stopped, simulate's
    code of the event that stopped most of them (3 end_stop_b, 4 end_stop_s,
    5 out_of_reach, 6 barrier_violation, 7 non_finite, 8 integration_unstable,
    9 no_plant_step); the table and traces are written in every case.
    """
    from ..runner import (OutputExistsError, OutputPathError, batch as run, batch_summary,
                          check_variations)
    from ..scenario import ScenarioError

    seed_list = parse_seeds(seeds)
    variations = parse_vary(vary)
    values = controller_switches(controller)
    values.update(parse_set(overrides))
    if duration is not None:
        values["simulation.duration"] = duration
    scenario = load_scenario(scenario_file, preset, values, None, strict)
    try:
        echo_warnings(check_variations(scenario, variations, None, strict))
    except ScenarioError as exc:
        echo_warnings(exc.warnings)
        raise InputError(exc.message()) from None
    bar = Progress(not quiet)
    try:
        runs = run(scenario, controller, seeds=seed_list, variations=variations, out=out_csv,
                   traces=traces_dir, force=force, validate=False, threads=threads,
                   progress=lambda d, n: bar("runs", d, n, "run"))
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    finally:
        bar.close()
    summary = batch_summary(runs)
    click.echo(json.dumps(summary, indent=2))
    line = stopped_line(summary)
    if line:
        click.echo(line + ("; every run stopped" if not summary["completed"] else ""),
                   err=True)
    code = batch_exit_code(summary)
    if code:
        sys.exit(code)
