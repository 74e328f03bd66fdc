"""``hydroknee sweep``: check, run, export and report a sweep (a thin layer over
:mod:`hydroknee.sweep`)."""

from __future__ import annotations

import re

import click

from .common import (Group, InputError, Progress, echo_warnings, force_option, html_option,
                     output_error, quiet_option, strict_option)

_ADDRESS = re.compile(r"^(?:[a-z0-9+]+://)?[^\s/:]+:\d+$|^[a-z0-9+]+://\S+$")


def _load(spec_file: str, strict: bool, quiet: bool = True):
    """The checked plan of a spec; :class:`InputError` with every problem."""
    from ..sweep import SweepError, load

    bar = Progress(not quiet)
    try:
        plan, warnings = load(spec_file, strict=strict,
                              progress=lambda d, n: bar("points checked", d, n, "point"))
    except SweepError as exc:
        echo_warnings(exc.warnings)
        raise InputError(exc.message()) from None
    finally:
        bar.close()
    echo_warnings(warnings)
    return plan


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} TB"  # pragma: no cover


def _duration(s: float) -> str:
    if s < 120:
        return f"{s:.3g} s"
    if s < 7200:
        return f"{s / 60:.3g} min"
    return f"{s / 3600:.3g} h"


def _scheduler(value: str) -> str:
    from ..sweep import SCHEDULERS

    if value in SCHEDULERS or _ADDRESS.match(value):
        return value
    raise InputError(f"--scheduler {value!r}: expected local, processes or the address of a "
                     "Dask scheduler such as tcp://127.0.0.1:8786")


@click.group(cls=Group)
def sweep():
    """Monte Carlo and parameter sweeps: a TOML spec in, a labelled Zarr store out.

    The spec format, the store and the report are documented in docs/sweeps.md.
    """


@sweep.command("check")
@click.argument("spec_file", metavar="SPEC.toml", type=click.Path(dir_okay=False))
@strict_option
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="threads the estimate assumes (default: all cores)")
@click.option("--no-estimate", is_flag=True, help="skip measuring the time per step")
def check(spec_file, strict, workers, no_estimate):
    """Validate a sweep spec and every point of it; print the run count, an estimate of
    the compute time on this machine and the output size."""
    from ..sweep import estimate

    plan = _load(spec_file, strict)
    est = estimate(plan, workers, calibrate=not no_estimate)
    spec = plan.spec
    click.echo(f"{spec_file}: valid")
    click.echo(f"runs: {plan.describe()}")
    shape = " x ".join(str(c) for c in plan.chunk_shape)
    click.echo(f"chunks: {plan.n_chunks} of up to {spec.chunk} runs (block {shape} of "
               f"{' x '.join(plan.dims)})")
    sim = spec.base.simulation
    dt = '"auto" (chosen per run)' if sim.dt == "auto" else f"{sim.dt:g} s"
    click.echo(f"steps: {est['steps']:.4g} (base horizon {sim.duration:g} s, dt {dt})")
    if est["seconds"] is not None:
        rates = ", ".join(f"{c} {t * 1e9:.0f} ns" for c, t in est["seconds_per_step"].items())
        click.echo(f"compute: about {_duration(est['seconds'])} on {est['threads']} threads "
                   f"here (per step and thread: {rates}; runs that stop at an event are "
                   "shorter)")
    elif est.get("no_estimate"):
        click.echo(f"compute: no estimate ({est['no_estimate']})")
    click.echo(f"output: {_size(est['bytes'])} of arrays before compression"
               + (" (metrics and traces)" if spec.traces else " (metrics only)"))


@sweep.command("run")
@click.argument("spec_file", metavar="SPEC.toml", type=click.Path(dir_okay=False))
@click.option("--out", "out", required=True, type=click.Path(file_okay=False),
              metavar="DIR.zarr", help="the Zarr store; an existing store of the same sweep "
              "is continued")
@click.option("--scheduler", default="local", show_default=True,
              help="local (this process), processes (a Dask LocalCluster) or the address "
                   "of a Dask scheduler (tcp://host:8786)")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="local: threads; processes: worker processes (default: the cores)")
@strict_option
@force_option
@quiet_option
def run(spec_file, out, scheduler, workers, strict, force, quiet):
    """Run a sweep into a Zarr store, or continue it where it stopped.

    Completed chunks are recorded in the store and skipped when the same command runs
    again (also after kill -9). A store of another sweep is replaced only with --force.
    """
    from ..outputs import OutputExistsError, OutputPathError
    from ..sweep import progress_of, run as run_sweep

    scheduler = _scheduler(scheduler)
    plan = _load(spec_file, strict, quiet)
    bar = Progress(not quiet)
    try:
        result = run_sweep(plan, out, scheduler=scheduler, workers=workers, force=force,
                           progress=lambda d, n: bar("runs", d, n, "run"))
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    except KeyboardInterrupt as exc:
        try:
            done, total = progress_of(out)
            exc.note = (f"{done} of {total} chunks of {out} are complete and kept; the same "
                        "command continues the sweep")
        except Exception:  # the store was not created yet
            exc.note = f"{out} was not created"
        raise
    except OSError as exc:
        if scheduler not in ("local", "processes"):
            raise InputError(f"--scheduler {scheduler}: cannot use the Dask scheduler there "
                             f"({exc})") from None
        raise
    finally:
        bar.close()
    before = result.chunks_before
    note = f" (continued: {before} chunks were complete)" if result.resumed else ""
    click.echo(f"wrote {out}: {plan.describe()}, {plan.n_chunks} chunks; this call ran "
               f"{result.runs_run} runs in {result.chunks_run} chunks, "
               f"{result.seconds:.3g} s{note}")


@sweep.command("export")
@click.argument("store", metavar="DIR.zarr", type=click.Path(file_okay=False))
@click.option("--to", "target", required=True, type=click.Path(dir_okay=False),
              metavar="FILE", help="results.nc (NetCDF), results.parquet (one row per run) "
                                   "or results.mat (MATLAB)")
@force_option
def export(store, target, force):
    """Write a complete sweep as NetCDF, a tidy Parquet table, or a MATLAB .mat file."""
    from ..outputs import OutputExistsError, OutputPathError
    from ..sweep import IncompleteStoreError
    from ..sweep.export import FORMATS, export as write

    try:
        path = write(store, target, force=force)
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    except (IncompleteStoreError, FileNotFoundError) as exc:
        raise InputError(str(exc)) from None
    except ValueError as exc:
        raise InputError(f"{exc} (formats: {', '.join(FORMATS)})") from None
    click.echo(f"wrote {path}")


@sweep.command("report")
@click.argument("store", metavar="DIR.zarr", type=click.Path(file_okay=False))
@click.option("--out", "out", required=True, type=click.Path(file_okay=False),
              help="the report directory (report.md, figures, tables, scenario.toml)")
@html_option
@force_option
def report(store, out, html, force):
    """Write the report of a complete sweep: P(|z1| >= kb) with 95 % Wilson intervals,
    quantiles of the settled RMS error, events, figures across each grid key, the
    sensitivity ranking of the random keys, and the commands that re-create runs."""
    from ..outputs import OutputExistsError, OutputPathError
    from ..sweep import IncompleteStoreError
    from ..sweep.report import write_report

    try:
        summary = write_report(store, out, force=force, html=html)
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    except (IncompleteStoreError, FileNotFoundError, ValueError) as exc:
        raise InputError(str(exc)) from None
    click.echo(f"wrote {out}/ (report.md, summary.json, tables, figures, scenario.toml"
               + (", report.html)" if html else ")"))
    for line in summary["headline"]:
        click.echo(line)
    click.echo("re-create a run:")
    for item in summary["commands"]:
        click.echo(f"  # {item['what']}")
        click.echo(f"  {item['command']}")
