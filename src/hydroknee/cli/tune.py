"""``hydroknee tune``: a controller's gains, a user's law's included, by the fair
comparison's search (docs/your-controller.md)."""

from __future__ import annotations

import click

from ..preset_data import FAIR_PLANTS
from .common import (Command, ControllerName, InputError, Progress, check_output,
                     force_option, output_error, quiet_option)


def _names():
    from ..params import FEEDBACK_CONTROLLERS

    return tuple(FEEDBACK_CONTROLLERS)


@click.command(cls=Command)
@click.option("--controller", required=True, type=ControllerName(_names()),
              help="the controller to tune: a named one, or a user's law by its import "
                   "path or its plugin's name (which needs --space)")
@click.option("--space", "space_file", type=click.Path(dir_okay=False), default=None,
              help="the search box, a TOML file of [space] \"KEY\" = {low, high, log} and "
                   "an optional [start]; default: the law's declared box")
@click.option("--preset", type=click.Choice(FAIR_PLANTS), default="physical",
              show_default=True, help="the plant the comparison tunes on")
@click.option("--budget", type=click.IntRange(min=1), default=None,
              help="evaluations of the search  [default: the comparison's, 798]")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="seed of the optimiser")
@click.option("--duration", type=click.FloatRange(min=0, min_open=True), default=None,
              help="horizon of the training runs [s]  [default: the comparison's, 3 s]")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="output directory: report.md, metrics.json, record.json, "
                   "evaluations.csv, convergence.png/.pdf, scenario.toml, provenance.json")
@force_option
@quiet_option
def tune(controller, space_file, preset, budget, seed, duration, out_dir, force, quiet):
    """Tune a controller as the comparison tuned its controllers (docs/comparison.md):
    Optuna's TPE with its budget, objective (the mean settled RMS error over the
    training seeds) and constraints, over the box of --space or the law's own; write
    the record, the tuned scenario and the report, which gives the compare command that
    runs it beside the paper's law and the PID on held-out seeds."""
    from ..experiments.tuning.fair import FAIR_BUDGET
    from ..experiments.tuning.plumbing import SEARCH_DURATION
    from ..experiments.tuning.tune import TuneError, read_space
    from ..experiments.tuning.tune import tune as run_tune
    from ..experiments.tuning.tune_report import tune_result
    from ..optional import require
    from ..outputs import OutputExistsError, OutputPathError
    from ..result import write_result

    try:
        require("optuna", "hydroknee tune")
    except ImportError as exc:
        raise InputError(str(exc)) from None
    try:
        space, start = read_space(space_file) if space_file else (None, None)
    except TuneError as exc:
        raise InputError(f"--space {space_file}: " + "; ".join(map(str, exc.problems))) \
            from None
    check_output(out_dir, force)
    bar = Progress(not quiet)
    try:
        record = run_tune(preset, controller, space, start,
                          budget=FAIR_BUDGET if budget is None else budget, seed=seed,
                          duration=SEARCH_DURATION if duration is None else duration,
                          progress=lambda d, n: bar("evaluations", d, n, "evaluation"))
    except TuneError as exc:
        raise InputError("; ".join(map(str, exc.problems))) from None
    finally:
        bar.close()
    try:
        write_result(tune_result(record, space_file), out_dir, force=force)
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    best = record["best"]
    click.echo(f"wrote {out_dir}/ (report.md, metrics.json, record.json, evaluations.csv, "
               "convergence.png/.pdf, scenario.toml, provenance.json)")
    if best is None:
        click.echo(f"no feasible point in {record['evaluations']} evaluations")
    else:
        gains = ", ".join(f"{k} = {v:.4g}" for k, v in best["gains"].items())
        click.echo(f"best: {best['cost'] * 1e3:.4g} mm at evaluation {best['evaluation']} "
                   f"of {record['evaluations']}: {gains}")
