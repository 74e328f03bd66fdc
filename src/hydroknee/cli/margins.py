"""``hydroknee margins``: the sampled, delayed loop's linear margins at operating points
along the reference, per controller (docs/margins.md)."""

from __future__ import annotations

import click

from ..control.registry import ALL_CONTROLLERS, BASELINES
from .common import (Command, InputError, Progress, check_output, force_option, html_option,
                     load_scenario, output_error, parse_set, quiet_option, set_option)


#: The default controllers: the paper's state feedback and every baseline that is a law
#: of its own (the backstepping baselines' margins are sf's at other gains).
DEFAULT_CONTROLLERS = ("sf", *(b for b in BASELINES
                               if ALL_CONTROLLERS[b]["kind"] != "backstepping"))


@click.command(cls=Command)
@click.option("--preset", default="physical", show_default=True,
              help="the plant (and reference, sampling, delay) whose loop is linearised; "
                   "each controller takes its tuned gains PRESET-NAME where they exist")
@click.option("--controllers", "controllers_text", default=",".join(DEFAULT_CONTROLLERS),
              show_default=True, help="comma-separated built-in controllers (NAME@PRESET: "
              "NAME with PRESET's gains)")
@click.option("--points", type=click.IntRange(min=1, max=64), default=4, show_default=True,
              help="operating points, evenly over one reference period")
@click.option("--friction", is_flag=True, default=False,
              help="keep the seal friction's smoothed slope at rest in the linearisation "
                   "(default: left out)")
@set_option
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="output directory: report.md, table.csv, metrics.json, "
                   "sensitivity.png/.pdf, scenario.toml, provenance.json")
@html_option
@force_option
@quiet_option
def margins(preset, controllers_text, points, friction, overrides, out_dir, html, force,
            quiet):
    """Linearise the sampled loop of each controller at operating points along the
    reference (the rod at rest, the pressures holding the load) and write its gain,
    phase and delay margins and the peak of the sensitivity |S|.

    Needs the optional dependency python-control (pip install 'hydroknee[bench]').
    """
    from ..control.registry import is_user_law
    from ..optional import require
    from ..outputs import OutputExistsError, OutputPathError
    from ..presets import PRESETS
    from ..scenario import ScenarioError
    from .compare import parse_controllers

    try:
        require("control", "hydroknee margins")
    except ImportError as exc:
        raise InputError(str(exc)) from None
    if preset not in PRESETS:
        raise InputError(f"--preset {preset!r}: unknown preset; expected one of "
                         f"{', '.join(PRESETS)}")
    names = parse_controllers(controllers_text)
    bad = [n for n in names if is_user_law(n.partition("@")[0])
           or n.partition("@")[0] == "open-loop"]
    if bad:
        raise InputError(f"--controllers {', '.join(map(repr, bad))}: the margins are of "
                         "the built-in feedback laws (a user's law has no compiled "
                         "one-sample map to linearise)")
    values = parse_set(overrides)
    # keys and values only: a loop that validation's sampled-data checks refuse is what
    # the margins are for (the ladder runs such rungs too)
    load_scenario(None, preset, values, list(dict.fromkeys(n.partition("@")[0]
                                                           for n in names)), checks=())
    check_output(out_dir, force)
    from ..experiments.margins import run_margins
    from ..experiments.margins_report import write_margins

    bar = Progress(not quiet)
    try:
        result = run_margins(preset, names, points=points, overrides=values,
                             friction=friction,
                             progress=lambda d, n: bar("points", d, n, "point"))
        write_margins(result, out_dir, force=force, html=html)
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    except (ValueError, RuntimeError, ScenarioError) as exc:
        raise InputError(str(exc)) from None
    finally:
        bar.close()
    click.echo(f"wrote {out_dir}/ (report.md, table.csv, metrics.json, sensitivity.png/.pdf, "
               "scenario.toml, provenance.json" + (", report.html)" if html else ")"))
    unstable = [n for n in result.controllers
                if not all(pm.margins.stable for pm in result.points[n])]
    if unstable:
        click.echo("linear loop unstable at some point: " + ", ".join(unstable))
