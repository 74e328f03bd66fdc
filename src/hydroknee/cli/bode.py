"""``hydroknee bode``: the plant's frequency response from an open-loop chirp."""

from __future__ import annotations

import click

from ..experiments.bode import BODE_AMPLITUDE, BODE_DURATION, BODE_F0, BODE_F1
from .common import (Command, InputError, Progress, check_output, echo_warnings,
                     force_option, html_option, load_scenario, output_error, parse_set,
                     preset_option, quiet_option, scenario_option, set_option)

_POSITIVE = click.FloatRange(min=0, min_open=True)


@click.command(cls=Command)
@scenario_option
@preset_option
@set_option
@click.option("--f0", type=_POSITIVE, default=BODE_F0, show_default=True,
              help="start frequency of the chirp [Hz]")
@click.option("--f1", type=_POSITIVE, default=BODE_F1, show_default=True,
              help="end frequency of the chirp [Hz]")
@click.option("--amplitude", type=_POSITIVE, default=BODE_AMPLITUDE, show_default=True,
              help="amplitude of the chirp [V]")
@click.option("--offset", type=float, default=None,
              help="mean of the chirp [V]; default: the offset at which the valve's mean "
                   "flow over a cycle is zero, so the rod does not drift")
@click.option("--duration", type=_POSITIVE, default=BODE_DURATION, show_default=True,
              help="length of the sweep [s]")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="output directory: bode.png/.pdf, response.csv, timeseries.csv, "
                   "scenario.toml, provenance.json")
@html_option
@force_option
@quiet_option
def bode(scenario_file, preset, overrides, f0, f1, amplitude, offset, duration, out_dir, html,
         force, quiet):
    """Estimate the plant's frequency response, valve command to rod velocity, from an
    open-loop chirp, and draw it beside the controller's model of the plant.

    The plant is the scenario's (or the preset's); the chirp is applied every step,
    with the disturbance off and the rod starting mid-stroke (docs/fidelity.md).
    """
    from ..experiments.bode import chirp_config, run_bode, write_bode
    from ..outputs import OutputExistsError, OutputPathError
    from ..scenario import ScenarioError
    from ..validation import validate

    if not f1 > f0:
        raise InputError(f"--f1 {f1!r}: must exceed --f0 = {f0!r} Hz (the chirp sweeps "
                         "upwards)")
    # the scenario's own controller does not run, the chirp does (validated below)
    scenario = load_scenario(scenario_file, preset, parse_set(overrides), ())
    chirp = chirp_config(scenario, f0=f0, f1=f1, amplitude=amplitude, offset=offset,
                         duration=duration)
    try:
        echo_warnings(validate(chirp))
    except ScenarioError as exc:
        raise InputError("the chirp experiment is not valid: " + exc.message()) from None
    check_output(out_dir, force)
    bar = Progress(not quiet)
    try:
        result = run_bode(scenario, f0=f0, f1=f1, amplitude=amplitude, offset=offset,
                          duration=duration, progress=lambda d, n: bar("chirp", d, n),
                          validate=False)  # the chirp experiment is validated above
        write_bode(result, out_dir, force=force, scenario=scenario, html=html)
    except RuntimeError as exc:
        raise InputError(str(exc)) from None
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    finally:
        bar.close()
    good = result.coherence > 0.9
    click.echo(f"wrote {out_dir}/ (bode.png/.pdf, response.csv, timeseries.csv, "
               "scenario.toml, provenance.json" + (", report.html)" if html else ")"))
    click.echo(f"offset {result.config.input.offset:.4g} V; coherence > 0.9 in "
               f"{int(good.sum())} of {good.size} bands")
