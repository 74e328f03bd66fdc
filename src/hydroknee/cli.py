"""The ``hydroknee`` command line.

Commands: ``simulate`` (one controller), ``reproduce`` (the study), ``batch`` (many runs
in parallel), ``scenario show`` (print a complete scenario as TOML) and
``scenario check`` (validate a scenario file without running it). ``simulate`` and
``reproduce`` take ``--scenario FILE.toml`` or ``--preset NAME``, then ``--set KEY=VALUE``
overrides on top (format: ``docs/scenarios.md``).

Exit codes:

- 0: success (``reproduce`` also when a controller stopped early: the event is part of
  the study's result and recorded in ``metrics.json``);
- 1: an unexpected internal error;
- 2: bad input: a message names each wrong key, its value, the allowed range and the
  reason (all problems at once); nothing is simulated or written; also an existing
  output directory without ``--force``;
- 3-8: ``simulate`` stopped early at an event; its outputs up to the event are written:
  3 ``end_stop_b`` (chamber b volume reached zero), 4 ``end_stop_s`` (chamber s volume
  reached zero), 5 ``out_of_reach`` (actuator length outside the linkage's triangle),
  6 ``barrier_violation`` (``|z1| >= kb`` under a barrier law), 7 ``non_finite``
  (non-finite state or control), 8 ``integration_unstable`` (a step diverged); in
  general ``2 + `` the event's status code in :mod:`hydroknee.sim.layout`;
- 130 / 143: interrupted by SIGINT (Ctrl-C) / SIGTERM; no result directory is left
  under its final name.
"""

from __future__ import annotations

import json
import signal
import sys

import click

from . import presets as preset_module
from .params import CONTROLLERS, Config

EXIT_USAGE = 2
#: Exit code of the first event type; see :data:`EVENT_EXIT_CODES`.
EXIT_EVENT = 3


def _event_exit_codes() -> dict[str, int]:
    from .sim import layout as L

    return {name: 2 + code for code, name in L.EVENTS.items() if name is not None}


#: Exit code of ``simulate`` per stopping event.
EVENT_EXIT_CODES = _event_exit_codes()


class InputError(click.ClickException):
    """A user mistake: reported in one message, exit code 2, no traceback."""

    exit_code = EXIT_USAGE

    def show(self, file=None):  # noqa: D102 - click API
        click.echo(f"error: {self.message}", err=True)


class Interrupted(click.ClickException):
    """The command was interrupted by a signal; nothing was left half-written."""

    def __init__(self, signum: int):
        name = signal.Signals(signum).name
        super().__init__(f"interrupted by {name}; no result was written (results are "
                         "moved into place only when complete)")
        self.exit_code = 128 + signum

    def show(self, file=None):  # noqa: D102 - click API
        click.echo(f"\n{self.message}", err=True)


def parse_set(items: tuple[str, ...]) -> dict[str, str]:
    """``KEY=VALUE`` strings to a dict; values stay strings for the records to coerce."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--set {item!r}: expected KEY=VALUE, e.g. plant.valve_gain=3e-6")
        out[key.strip()] = value.strip()
    return out


def _echo_warnings(warnings) -> None:
    for w in warnings:
        click.echo(f"warning: {w}", err=True)


def load_scenario(scenario_file: str | None, preset: str | None, overrides: dict,
                  controllers=None, strict: bool = False):
    """Resolve and validate a scenario for the CLI; :class:`InputError` on any problem.

    Warnings are printed to stderr.
    """
    from .scenario import ScenarioError
    from .validation import resolve

    if scenario_file is not None and preset is not None:
        raise InputError("--scenario and --preset are exclusive: a scenario file names its "
                         "base preset in its top-level `preset` key")
    try:
        scenario, warnings = resolve(scenario_file, preset=preset, overrides=overrides,
                                     controllers=controllers, strict=strict)
    except ScenarioError as exc:
        _echo_warnings(exc.warnings)
        raise InputError(exc.message()) from None
    _echo_warnings(warnings)
    return scenario


def resolve_config(preset: str, overrides: dict[str, str], controllers="study") -> Config:
    """The preset with ``--set`` overrides applied and validated, or an :class:`InputError`.

    ``controllers`` selects the controller-dependent checks (default: all six of the
    study, the conservative choice when the caller picks the controller later).
    """
    from .scenario import SECTIONS, canonical_key

    for key in overrides:
        canon = canonical_key(key)
        if canon is not None and SECTIONS.get(canon.partition(".")[0], (None,))[0] is None:
            raise InputError(f"{key}: not a key of the simulated configuration; allowed: keys "
                             "of [plant], [kinematics], [reference], [disturbance], "
                             "[controller], [initial], [simulation]")
    return load_scenario(None, preset, overrides, controllers).config()


class _Progress:
    """A tqdm bar that appears only for runs longer than a second."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.bar = None
        self.label = None

    def __call__(self, label: str, done: int, total: int, unit: str = "step"):
        if not self.enabled:
            return
        from tqdm import tqdm

        if label != self.label:
            self.close()
            self.label = label
            self.bar = tqdm(total=total, desc=label, unit=unit, unit_scale=unit == "step",
                            delay=1.0, leave=False, file=sys.stderr)
        self.bar.update(done - self.bar.n)  # update() honours the delay; refresh() not

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class _Group(click.Group):
    """Turns SIGINT/SIGTERM into an orderly stop: staged outputs are removed, the exit
    code is ``128 + signal``."""

    def invoke(self, ctx):
        received = {}

        def on_term(signum, frame):  # pragma: no cover - exercised in a subprocess
            received["signum"] = signum
            raise KeyboardInterrupt

        previous = None
        try:
            previous = signal.signal(signal.SIGTERM, on_term)
        except ValueError:  # not the main thread
            pass
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            raise Interrupted(received.get("signum", signal.SIGINT)) from None
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hydroknee")
def main():
    """Simulate hydraulic knee exoskeletons under adaptive backstepping control."""


_scenario_option = click.option(
    "--scenario", "scenario_file", type=click.Path(dir_okay=False), default=None,
    metavar="FILE.toml", help="scenario file (format: docs/scenarios.md)")
_preset_option = click.option(
    "--preset", default=None,
    help=f"named configuration when no --scenario is given: {', '.join(preset_module.PRESETS)}"
         " (default paper)")
_set_option = click.option(
    "--set", "overrides", multiple=True, metavar="KEY=VALUE",
    help="override a scenario key (dotted, e.g. plant.valve_gain=3e-6); repeatable")
_strict_option = click.option(
    "--strict", is_flag=True, help="treat warnings (the paper's stability conditions) as errors")


def _output_error(exc) -> InputError:
    return InputError(str(exc))


@main.command()
@_scenario_option
@_preset_option
@_set_option
@click.option("--seed", type=int, default=None, help="seed of the random disturbance")
@_strict_option
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="results",
              show_default=True, help="output directory (the scenario's output.directory "
              "is a subdirectory of it)")
@click.option("--no-compare", is_flag=True, help="skip running the other presets for the "
              "side-by-side table")
@click.option("--force", is_flag=True, help="replace an existing output directory")
@click.option("--quiet", is_flag=True, help="no progress bar")
def reproduce(scenario_file, preset, overrides, seed, strict, out_dir, no_compare, force, quiet):
    """Run the paper's study (six controllers) and write figures, CSVs, metrics and report.

    The result directory also carries scenario.toml (the resolved scenario) and
    provenance.json (version, seed, scenario hash). A controller stopped by an event is
    recorded and the others still run (exit code 0).
    """
    from .runner import OutputExistsError, OutputPathError, reproduce as run, result_directory

    values = parse_set(overrides)
    if seed is not None:
        values["simulation.seed"] = str(seed)
    scenario = load_scenario(scenario_file, preset, values, "study", strict)
    bar = _Progress(not quiet)
    try:
        final = result_directory(out_dir, scenario)
        summary = run(scenario, out_dir, force=force, compare=not no_compare, validate=False,
                      progress=lambda d, n: bar("simulations", d, n, "run"))
    except (OutputExistsError, OutputPathError) as exc:
        raise _output_error(exc) from None
    finally:
        bar.close()
    click.echo(f"wrote {final}/ (report.md, metrics.json, runs/*.csv, fig05-fig09 .png/.pdf, "
               "scenario.toml, provenance.json)")
    for name, metrics in summary["controllers"].items():
        ev = metrics.get("event")
        if ev:
            click.echo(f"{name} stopped early: {ev['type']} at t = {ev['time']:.6g} s "
                       f"(runs/{name}.csv holds the series up to it)", err=True)
    for cid, c in summary["claims"].items():
        click.echo(f"{cid} {'held' if c['held'] else 'NOT held'}: {c['why']}")


@main.command()
@_scenario_option
@_preset_option
@click.option("--controller", type=click.Choice(list(CONTROLLERS)), default=None,
              help="a controller of the study (sets the three controller switches); "
                   "default: the scenario's switches")
@click.option("--duration", type=float, default=None, help="simulated horizon [s]")
@click.option("--seed", type=int, default=None, help="seed of the random disturbance")
@_set_option
@_strict_option
@click.option("--out", "out_dir", type=click.Path(), default=None,
              help="write the result directory here: the time series CSV, metrics.json, "
                   "scenario.toml, provenance.json; or, for a name ending in .csv, the time "
                   "series to that file and NAME.metrics.json, NAME.scenario.toml, "
                   "NAME.provenance.json beside it")
@click.option("--force", is_flag=True, help="replace an existing result")
@click.option("--quiet", is_flag=True, help="no progress bar")
def simulate(scenario_file, preset, controller, duration, seed, overrides, strict, out_dir,
             force, quiet):
    """Simulate one controller; print its metrics as JSON.

    Exits 3-8 if an event stopped the run (3 end_stop_b, 4 end_stop_s, 5 out_of_reach,
    6 barrier_violation, 7 non_finite, 8 integration_unstable; docs/scenarios.md); the
    outputs up to the event are written.
    """
    from .runner import OutputExistsError, OutputPathError, result_directory, simulate as run

    values = {}
    if controller is not None:
        values.update({f"controller.{k}": v for k, v in CONTROLLERS[controller].items()})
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
    bar = _Progress(not quiet)
    try:
        result = run(scenario, out=out_dir, force=force, validate=False,
                     progress=lambda d, n: bar(label, d, n))
    except (OutputExistsError, OutputPathError) as exc:
        raise _output_error(exc) from None
    finally:
        bar.close()
    click.echo(json.dumps(result.metrics, indent=2))
    if out_dir is not None and out_dir.lower().endswith(".csv"):
        click.echo(f"wrote {out_dir} (and its .metrics.json, .scenario.toml, "
                   ".provenance.json)", err=True)
    elif out_dir is not None:
        click.echo(f"wrote {result_directory(out_dir, scenario)}/", err=True)
    if result.stopped_early:
        ev = result.metrics["event"]
        click.echo(f"stopped early: {ev['type']} at t = {ev['time']:.6g} s", err=True)
        sys.exit(EVENT_EXIT_CODES.get(ev["type"], EXIT_EVENT))


@main.group()
def scenario():
    """Show or check scenario files (format: docs/scenarios.md)."""


@scenario.command("show")
@_scenario_option
@_preset_option
@click.option("--controller", type=click.Choice(list(CONTROLLERS)), default=None,
              help="set the switches of a study controller")
@_set_option
@click.option("--no-comments", is_flag=True, help="the canonical form (what is hashed)")
def scenario_show(scenario_file, preset, controller, overrides, no_comments):
    """Print the complete resolved scenario as TOML (every key, with units).

    Start a scenario of your own from a preset: hydroknee scenario show --preset
    retuned > mine.toml
    """
    from .runner import scenario_text

    values = {}
    if controller is not None:
        values.update({f"controller.{k}": v for k, v in CONTROLLERS[controller].items()})
    values.update(parse_set(overrides))
    sc = load_scenario(scenario_file, preset, values, None)
    click.echo(sc.canonical_toml() if no_comments else scenario_text(sc), nl=False)


@scenario.command("check")
@click.argument("scenario_file", metavar="FILE.toml", type=click.Path(dir_okay=False))
@click.option("--controller", type=click.Choice(list(CONTROLLERS)), default=None,
              help="check for this study controller (default: the scenario's switches)")
@click.option("--study", is_flag=True, help="check for the six controllers of `reproduce`")
@_set_option
@_strict_option
def scenario_check(scenario_file, controller, study, overrides, strict):
    """Validate a scenario file without running it; print its hash."""
    if controller is not None and study:
        raise InputError("--controller and --study are exclusive")
    values = {}
    if controller is not None:
        values.update({f"controller.{k}": v for k, v in CONTROLLERS[controller].items()})
    values.update(parse_set(overrides))
    sc = load_scenario(scenario_file, None, values, "study" if study else None, strict)
    which = "the study's six controllers" if study else sc.controller_name
    click.echo(f"ok: {scenario_file} is valid for {which}; sha256 {sc.sha256()}")


def _register_batch() -> None:
    try:
        from .cli_batch import make_command
    except ImportError:  # pragma: no cover - optional command
        return
    main.add_command(make_command(resolve_config, InputError, _Progress), "batch")


_register_batch()


if __name__ == "__main__":  # pragma: no cover
    main()
