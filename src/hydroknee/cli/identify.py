"""``hydroknee identify``: fit the scenario's plant to a rig's record and validate it on
a record the fit did not see (docs/identify.md)."""

from __future__ import annotations

import re

import click

from .common import (Command, InputError, Progress, check_output, force_option, load_scenario,
                     output_error, parse_set, preset_option, quiet_option, scenario_option,
                     set_option)

#: Exit code of a parameter the record cannot identify.
EXIT_NOT_IDENTIFIABLE = 3


class NotIdentifiableError(click.ClickException):
    """A fitted parameter does not move the output of the record: exit 3."""

    exit_code = EXIT_NOT_IDENTIFIABLE

    def show(self, file=None):  # noqa: D102 - click API
        click.echo(f"error: not identifiable from this record: {self.message}", err=True)


def _shooting(text: str) -> str:
    m = re.fullmatch(r"multiple:([0-9.eE+-]+)", text.strip())
    try:
        ok = text.strip() == "single" or (m is not None and float(m.group(1)) > 0)
    except ValueError:
        ok = False
    if not ok:
        raise InputError(f"--shooting {text!r}: expected single or multiple:SECONDS (a "
                         "segment length > 0 s), e.g. multiple:0.5")
    return text.strip()


@click.command(cls=Command)
@click.option("--data", "data", required=True, type=click.Path(dir_okay=False),
              help="the record: a CSV with a time column, u and measured channels")
@scenario_option
@preset_option
@set_option
@click.option("--fit", "fit_items", multiple=True, required=True,
              help="KEY[,KEY...] in the default box (a factor 4 around the scenario's value, "
                   "log-scaled for quantities spanning decades), or KEY=LOW:HIGH[:log]; "
                   "repeatable")
@click.option("--channel", "channel_items", multiple=True,
              help="NAME=COLUMN[:UNIT][:SIGMA]: NAME one of u, x1, q, Pb, Ps; SIGMA the "
                   "noise RMS in SI units (default: the scenario's sensor.*_noise); "
                   "repeatable; default: hydroknee's own simulate CSV")
@click.option("--time-column", default=None,
              help="the record's time column [s]; default t, else time")
@click.option("--shooting", default="single", show_default=True,
              help="single, or multiple:SECONDS (segments started from the measured state)")
@click.option("--starts", type=click.IntRange(min=1), default=1, show_default=True,
              help="start points of the fit (the scenario's values, then seeded draws)")
@click.option("--iterations", type=click.IntRange(min=1), default=30, show_default=True,
              help="most residual evaluations per start (least_squares' max_nfev)")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="seed of the start points")
@click.option("--validate", "validate_file", default=None, type=click.Path(dir_okay=False),
              help="a second record the fit does not see: the fit per channel and a figure")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="output directory: fit.json, report.md, fitted.toml, residuals.png, "
                   "validation.png, scenario.toml, provenance.json")
@force_option
@quiet_option
def identify(data, scenario_file, preset, overrides, fit_items, channel_items, time_column,
             shooting, starts, iterations, seed, validate_file, out_dir, force, quiet):
    """Fit the scenario's plant parameters to a recorded experiment by simulation-error
    minimisation (scipy's least_squares, trf, in the unit box), replaying the recorded
    command with the open-loop controller; report each value with its 95 % interval,
    the correlation matrix, the residuals and, with --validate, the fit on a record it
    did not see. Exit 0 fitted, 2 bad input (nothing written), 3 a parameter this record
    cannot identify (named, with an excitation that would).
    """
    from ..experiments.identify import identify as run, write_identify
    from ..experiments.identify_data import parse_channel, read_record
    from ..experiments.identify_fit import NotIdentifiable, parse_fit
    from ..outputs import OutputExistsError, OutputPathError
    from ..scenario import ScenarioError

    scenario = load_scenario(scenario_file, preset, parse_set(overrides), ())
    shooting = _shooting(shooting)
    check_output(out_dir, force)
    try:
        channels = [parse_channel(c) for c in channel_items]
        record = read_record(data, channels or None, time_column, "--data")
        other = None if validate_file is None else read_record(
            validate_file, channels or None, time_column, "--validate")
        boxes = parse_fit(fit_items, scenario)
    except ScenarioError as exc:
        raise InputError("invalid input:\n  " + "\n  ".join(map(str, exc.problems))) from None
    if shooting != "single" and not {"x1", "Pb", "Ps"} <= set(record.y):
        raise InputError(f"--shooting {shooting}: each segment starts from the measured "
                         f"state: the record needs x1, Pb and Ps (it has "
                         f"{', '.join(record.y)}); use --shooting single")
    bar = Progress(not quiet)
    try:
        ident = run(scenario, record, boxes, shooting=shooting, starts=starts, seed=seed,
                    max_nfev=iterations, validate=other,
                    progress=lambda d, n: bar("starts", d, n, "start"))
        write_identify(ident, out_dir, force=force)
    except ScenarioError as exc:
        raise InputError("the record's replay is not a valid run of the scenario: "
                         + exc.message()) from None
    except NotIdentifiable as exc:
        raise NotIdentifiableError(str(exc)) from None
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    finally:
        bar.close()
    r = ident.result
    click.echo(f"wrote {out_dir}/ (fit.json, report.md, fitted.toml, residuals.png"
               + (", validation.png" if ident.validation else "")
               + ", scenario.toml, provenance.json)")
    for b, v, (lo, hi) in zip(r.boxes, r.values, r.intervals):
        flag = "  (at its bound)" if b.key in r.at_bound else ""
        click.echo(f"  {b.key} = {v:.5g}  (95 %: {lo:.5g} to {hi:.5g}){flag}")
    for a, b, c in r.correlated_pairs():
        click.echo(f"  not separately identifiable: {a} and {b} (correlation {c:+.3f})")
    fits = ", ".join(f"{n} {p:.1f} %" for n, p in ident.fit_percent.items())
    click.echo(f"  fit on the record: {fits}; residual scale {r.scale:.3g}")
    if ident.validation:
        fits = ", ".join(f"{n} {p:.1f} %" for n, p in ident.validation.fit.items())
        click.echo(f"  fit on {validate_file}: {fits}")
