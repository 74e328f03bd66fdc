"""What the commands share: the group with its signal handling, input errors, the
scenario options and their resolution, output errors and the progress bar."""

from __future__ import annotations

from pathlib import Path

import signal
import sys

import click

from .. import presets as preset_module

EXIT_USAGE = 2
#: Exit code of the first event type; see :data:`EVENT_EXIT_CODES`.
EXIT_EVENT = 3


def _event_exit_codes() -> dict[str, int]:
    from ..sim import layout as L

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

    def __init__(self, signum: int, note: str | None = None):
        name = signal.Signals(signum).name
        super().__init__(f"interrupted by {name}; " + (note or "no result was written "
                         "(results are moved into place only when complete)"))
        self.exit_code = 128 + signum

    def show(self, file=None):  # noqa: D102 - click API
        click.echo(f"\n{self.message}", err=True)


class SignalGroup(click.Group):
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
        except KeyboardInterrupt as exc:  # a command may attach a `note` on what is kept
            raise Interrupted(received.get("signum", signal.SIGINT),
                              getattr(exc, "note", None)) from None
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)


@click.group(cls=SignalGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hydroknee")
def main():
    """Simulate hydraulic knee exoskeletons under adaptive backstepping control."""


def parse_set(items: tuple[str, ...]) -> dict[str, str]:
    """``KEY=VALUE`` strings to a dict; values stay strings for the records to coerce."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--set {item!r}: expected KEY=VALUE, e.g. plant.valve_gain=3e-6")
        out[key.strip()] = value.strip()
    return out


def echo_warnings(warnings) -> None:
    """Print scenario warnings to stderr."""
    for w in warnings:
        click.echo(f"warning: {w}", err=True)


def load_scenario(scenario_file: str | None, preset: str | None, overrides: dict,
                  controllers=None, strict: bool = False, checks=None):
    """Resolve and validate a scenario for the controllers that will run (``checks``:
    only these cross-field checks, :func:`hydroknee.validation.check`);
    :class:`InputError` on any problem. Warnings are printed to stderr."""
    from ..scenario import ScenarioError
    from ..validation import load_validated

    if scenario_file is not None and preset is not None:
        raise InputError("--scenario and --preset are exclusive: a scenario file names its "
                         "base preset in its top-level `preset` key")
    try:
        scenario, warnings = load_validated(scenario_file, preset=preset, overrides=overrides,
                                            controllers=controllers, strict=strict,
                                            only=checks)
    except ScenarioError as exc:
        echo_warnings(exc.warnings)
        raise InputError(exc.message()) from None
    echo_warnings(warnings)
    return scenario


def output_error(exc) -> InputError:
    """An output that may not be written (it exists, or it escapes ``--out``)."""
    return InputError(str(exc))


def check_output(out_dir, force: bool) -> None:
    """Refuse ``--out`` before any run (:func:`hydroknee.outputs.check_writable`):
    :class:`InputError` when it exists without ``--force`` or cannot be written."""
    from ..outputs import OutputExistsError, OutputPathError, check_writable

    try:
        check_writable(Path(out_dir), force)
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None


class Progress:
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


scenario_option = click.option(
    "--scenario", "scenario_file", type=click.Path(dir_okay=False), default=None,
    metavar="FILE.toml", help="scenario file (format: docs/scenarios.md)")
preset_option = click.option(
    "--preset", default=None,
    help=f"named configuration when no --scenario is given: {', '.join(preset_module.PRESETS)}"
         " (default paper)")
set_option = click.option(
    "--set", "overrides", multiple=True, metavar="KEY=VALUE",
    help="override a scenario key (dotted, e.g. plant.valve_gain=3e-6); repeatable")
strict_option = click.option(
    "--strict", is_flag=True, help="treat warnings (the paper's stability conditions) as errors")
force_option = click.option("--force", is_flag=True, help="replace an existing output")
quiet_option = click.option("--quiet", is_flag=True, help="no progress bar")


def controller_switches(controller: str | None) -> dict:
    """The ``--set`` values that select a named controller's switches."""
    from ..params import ALL_CONTROLLERS

    if controller is None:
        return {}
    return {f"controller.{k}": v for k, v in ALL_CONTROLLERS[controller].items()}
