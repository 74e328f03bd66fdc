"""What the commands share: the command and group classes (usage errors in the
project's style, signal handling), input errors, the scenario options and their
resolution, output errors and the progress bar."""

from __future__ import annotations

import math
import re
from pathlib import Path

import signal
import sys
import warnings

import click

from .. import presets as preset_module

EXIT_USAGE = 2
#: Exit code of the first event type; see :data:`EVENT_EXIT_CODES`.
EXIT_EVENT = 3


def _event_exit_codes() -> dict[str, int]:
    from .. import layout as L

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


_UNIT = re.compile(r"\[([^\]\s]{1,12})\]")


def _unit(param) -> str:
    """The unit an option's help states in brackets (``simulated horizon [s]``)."""
    m = _UNIT.search(getattr(param, "help", None) or "")
    return f" {m.group(1)}" if m else ""


def _bound(lo, lo_open, hi, hi_open, unit: str) -> str:
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}{unit}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '<='} {hi:g}{unit}")
    return " and ".join(parts)


def allowed_values(param, ctx) -> str:
    """What an option accepts, in the words of the scenario checks (``a number > 0 s``,
    ``one of 'sf', 'of'``)."""
    kind, unit = param.type, _unit(param)
    if isinstance(kind, click.Choice):
        return "one of " + ", ".join(repr(c) for c in kind.choices)
    if isinstance(kind, ControllerName):
        from ..control.registry import plugin_laws

        return ("one of " + ", ".join(repr(c) for c in (*kind.choices, *plugin_laws()))
                + ", or an import path package.module:Class")
    if isinstance(kind, (click.FloatRange, click.IntRange)):
        word = "an integer" if isinstance(kind, click.IntRange) else "a number"
        bound = _bound(kind.min, kind.min_open, kind.max, kind.max_open, unit)
        return f"{word} {bound}" if bound else f"{word}{unit and ', in' + unit}"
    if kind is click.FLOAT:
        return f"a number{unit and ', in' + unit}"
    if kind is click.INT:
        return "an integer"
    if isinstance(kind, click.Path):
        metavar = param.make_metavar(ctx)
        return ("a file" if not kind.dir_okay else "a directory" if not kind.file_okay
                else "a path") + ("" if metavar in ("FILE", "DIRECTORY", "PATH")
                                  else f" ({metavar})")
    return param.make_metavar(ctx)


def _name(param) -> str:
    if isinstance(param, click.Option):
        return max(param.opts, key=len)
    return param.make_metavar(click.Context(click.Command("x"))) if param else "argument"


def _wrong_value_reason(param, raw, exc) -> tuple[str, str]:
    """``(reason, allowed)`` of a value click refused."""
    kind = param.type
    if isinstance(kind, click.Choice):
        return "unknown value", None
    if isinstance(kind, ControllerName):
        return ("not an import path package.module:Class (dotted identifiers, a colon, a "
                "class name)" if ":" in str(raw) else "unknown value"), None
    if isinstance(kind, (click.FloatRange, click.IntRange)) or kind in (click.FLOAT, click.INT):
        integer = isinstance(kind, click.IntRange) or kind is click.INT
        try:
            number = int(raw) if integer else float(raw)
        except (TypeError, ValueError):
            return ("not an integer" if integer else "not a number"), None
        if isinstance(number, float) and not math.isfinite(number):
            return "not finite", None
        return "out of range", None
    if param.type.name in ("text", "string") or param.callback is not None:
        # a callback's own message says what it expects
        return "not accepted", exc.message
    return exc.message.rstrip("."), None


def usage_problem(exc: click.UsageError, command: click.Command, ctx, raw_args=()):
    """The :class:`~hydroknee.scenario.problems.Problem` a click usage error stands for:
    the option or argument, the value given, why it is refused and what is allowed."""
    from ..scenario.problems import NO_VALUE, Problem

    path = ctx.command_path if ctx is not None else command.name
    if isinstance(exc, click.NoSuchOption):
        hint = ("; did you mean " + " or ".join(sorted(exc.possibilities)) + "?"
                if exc.possibilities else "")
        return Problem(exc.option_name, NO_VALUE, f"the options of `{path} --help`",
                       f"no such option of {path}{hint}")
    if isinstance(exc, click.exceptions.NoSuchCommand):
        name = re.search(r"'(.*)'", exc.message)
        return Problem("command", name.group(1) if name else NO_VALUE,
                       ", ".join(sorted(getattr(command, "commands", {}))),
                       f"no such command of {path}")
    param = getattr(exc, "param", None)
    if isinstance(exc, click.MissingParameter) and param is not None:
        what = "option" if isinstance(param, click.Option) else "argument"
        return Problem(_name(param), NO_VALUE, allowed_values(param, ctx),
                       f"required {what} of {path}, not given")
    if isinstance(exc, click.BadOptionUsage):
        opt = command_param(command, exc.option_name)
        allowed = allowed_values(opt, ctx) if opt is not None else ""
        return Problem(exc.option_name, NO_VALUE, allowed, "expects a value, none given")
    if isinstance(exc, click.BadParameter) and param is not None:
        raw = raw_value(command, ctx, raw_args, param)
        reason, allowed = _wrong_value_reason(param, raw, exc)
        return Problem(_name(param), raw if raw is not None else NO_VALUE,
                       allowed if allowed is not None else allowed_values(param, ctx), reason)
    message = exc.format_message().rstrip(".")
    return Problem(path, NO_VALUE, f"see `{path} --help`",
                   message[:1].lower() + message[1:])


def command_param(command: click.Command, opt: str):
    """The parameter of ``command`` that ``opt`` (``--out``) spells, or ``None``."""
    for p in command.params:
        if opt in getattr(p, "opts", ()) or opt in getattr(p, "secondary_opts", ()):
            return p
    return None


def raw_value(command: click.Command, ctx, raw_args, param):
    """What the command line gave ``param``, before conversion (``None`` if unknown)."""
    if ctx is None:
        return None
    try:
        opts, _, _ = command.make_parser(ctx).parse_args(args=list(raw_args))
    except click.UsageError:
        return None
    value = opts.get(param.name)
    if isinstance(value, (list, tuple)):
        return value[0] if len(value) == 1 else list(value)
    return value


def usage_input_error(exc: click.UsageError, command: click.Command, ctx, raw_args=()):
    """A click usage error as an :class:`InputError` in the project's style::

        error: invalid command line:
          --duration = 'abc': not a number; allowed: a number, in s

    (the same shape as ``error: invalid scenario:`` and its ``key = value: reason;
    allowed: ...`` lines), exit code 2."""
    return InputError("invalid command line:\n  " + str(usage_problem(exc, command, ctx,
                                                                       raw_args)))


class Command(click.Command):
    """A command whose usage errors (a bad option value, a missing or unknown option)
    are reported like every other input error (:func:`usage_input_error`)."""

    def parse_args(self, ctx, args):  # noqa: D102 - click API
        raw = list(args)
        try:
            return super().parse_args(ctx, args)
        except click.exceptions.NoArgsIsHelpError:
            raise
        except click.UsageError as exc:
            raise usage_input_error(exc, self, ctx, raw) from None


class Group(click.Group):
    """A group of :class:`Command` (and :class:`Group`) whose usage errors, an unknown
    command included, are reported in the project's style."""

    command_class = Command

    def parse_args(self, ctx, args):  # noqa: D102 - click API
        raw = list(args)
        try:
            return super().parse_args(ctx, args)
        except click.exceptions.NoArgsIsHelpError:
            raise
        except click.UsageError as exc:
            raise usage_input_error(exc, self, ctx, raw) from None

    def resolve_command(self, ctx, args):  # noqa: D102 - click API
        try:
            return super().resolve_command(ctx, args)
        except click.UsageError as exc:
            if isinstance(exc, click.exceptions.NoArgsIsHelpError):
                raise
            raise usage_input_error(exc, self, ctx, args) from None


Group.group_class = Group


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A Python warning on the command line: ``warning: MESSAGE`` on stderr, as the
    scenario's warnings are written, without the source line a library warning shows."""
    click.echo(f"warning: {message}", err=True)


class SignalGroup(Group):
    """Turns SIGINT/SIGTERM into an orderly stop: staged outputs are removed, the exit
    code is ``128 + signal``; a usage error raised while a command runs is reported
    like the others; a Python warning (an older file's layout read, say) is written as
    the scenario's warnings are, ``warning: ...`` on stderr."""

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
            with warnings.catch_warnings():
                warnings.showwarning = _show_warning
                return super().invoke(ctx)
        except KeyboardInterrupt as exc:  # a command may attach a `note` on what is kept
            raise Interrupted(received.get("signum", signal.SIGINT),
                              getattr(exc, "note", None)) from None
        except click.exceptions.NoArgsIsHelpError:
            raise
        except click.UsageError as exc:  # e.g. ctx.fail() inside a command
            raise usage_input_error(exc, exc.cmd or self, exc.ctx) from None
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
    from ..scenario.loading import load_validated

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
html_option = click.option("--html", is_flag=True, help="also write report.html, an "
                           "interactive page that opens offline (docs/html-report.md)")


def controller_switches(controller: str | None) -> dict:
    """The ``--set`` values that select a named controller's switches, or a user's law
    by its import path (``package.module:Class``, a name with a colon)."""
    from ..control.registry import is_user_law, switch_keys, user_law_overrides
    from ..params import ALL_CONTROLLERS

    if controller is None:
        return {}
    if is_user_law(controller):
        return user_law_overrides(controller)
    return {f"controller.{k}": v for k, v in switch_keys(ALL_CONTROLLERS[controller]).items()}


class ControllerName(click.ParamType):
    """``--controller``: a named controller (one of ``choices``), a user's law's
    import path, ``package.module:Class`` (a name with a colon), or the name a plugin
    registers for one (:func:`hydroknee.control.registry.plugin_laws`)."""

    name = "controller"

    def __init__(self, choices):
        self.choices = tuple(choices)

    def get_metavar(self, param, *args, **kwargs):  # noqa: D102 - click API
        return "[" + "|".join(self.choices) + "|package.module:Class]"

    def convert(self, value, param, ctx):  # noqa: D102 - click API
        from ..control.registry import names_user_law, plugin_laws

        value = str(value)
        if value in self.choices or names_user_law(value):
            return value
        if ":" in value:
            self.fail(f"{value!r}: an import path is package.module:Class (dotted "
                      "identifiers, one colon, a class name)", param, ctx)
        plugins = "".join(f", {name!r}" for name in plugin_laws())
        self.fail(f"{value!r} is not one of {', '.join(map(repr, self.choices))}{plugins}, "
                  "nor an import path package.module:Class", param, ctx)
