"""``hydroknee compare``: the paper's law and the baselines on the same plant, seeds and
sample period, each with its own tuned gains (docs/comparison.md)."""

from __future__ import annotations

import click

from ..control.registry import names_user_law
from ..params import ALL_CONTROLLERS, BASELINES  # the default: COMPARE_CONTROLLERS
from .batch import parse_seeds
from .common import (Command, InputError, Progress, check_output, force_option, html_option,
                     load_scenario, output_error, parse_set, quiet_option, scenario_option,
                     set_option)

_NAMES = [n for n in ALL_CONTROLLERS if n != "open-loop"]


def parse_controllers(text: str) -> list[str]:
    """``"sf,of,pid"`` to a list of named controllers (or users' laws by their import
    paths or their plugins' names); :class:`InputError` naming an unknown one and the
    allowed names."""
    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names:
        raise InputError(f"--controllers {text!r}: name at least one of {', '.join(_NAMES)}")
    bad = [c for c in names if c.partition("@")[0] not in _NAMES
           and not names_user_law(c.partition("@")[0])]
    if bad:
        raise InputError(f"--controllers {', '.join(map(repr, bad))}: unknown controller; "
                         f"expected names from {', '.join(_NAMES)}, or a user's law as "
                         "package.module:Class")
    if len(set(names)) != len(names):
        raise InputError(f"--controllers {text!r}: a controller is repeated")
    return names


def scenario_overrides(path: str) -> tuple[str, dict]:
    """``(base preset, dotted keys)`` of a scenario file, its relative table path made
    absolute: what ``compare --scenario`` applies to every entry on top of the preset its
    gains come from (through the one override applier).

    A resolved scenario (``scenario.toml``, ``fitted.toml``) also holds ``[output]``,
    where a single run writes its files (compare writes to its ``--out``), and
    ``[validation]``: both are left out, the simulated configuration being the rest;
    ``validation.strict = true``, a mode compare does not have, is refused."""
    from ..scenario import ScenarioError
    from ..scenario.keys import dotted_items
    from ..scenario.law_tables import UNION_VERSION, file_version, legacy_controller
    from ..scenario.toml_io import raw_data

    try:
        raw = raw_data(path)
    except ScenarioError as exc:
        raise InputError(exc.message()) from None
    if file_version(raw) < UNION_VERSION:  # the backstepping keys of layouts 1 and 2
        legacy_controller(raw, path)
    preset = raw.pop("preset", "paper")
    raw.pop("description", None)
    raw.pop("schema_version", None)  # a resolved scenario.toml's layout (read by raw_data)
    raw.pop("output", None)
    checks = raw.pop("validation", None)
    if isinstance(checks, dict) and checks.get("strict", False) is not False:
        raise InputError(f"{path}: validation.strict = {checks['strict']!r}: hydroknee "
                         "compare has no strict mode (it prints each entry's warnings); "
                         "allowed: false, or no [validation] table")
    values = {}
    for section, table in raw.items():
        if not isinstance(table, dict):
            raise InputError(f"{path}: top-level key {section!r}: expected a [section] table "
                             "(or preset, description)")
        values.update(dotted_items(table, section))
    return str(preset), values


@click.command(cls=Command)
@scenario_option
@click.option("--preset", default=None,
              help="the plant (and reference, disturbance, sampling): retuned or physical-2026a "
                   "for the recorded comparison, or any preset; with --scenario, the "
                   "file's preset  [default: retuned]")
@click.option("--controllers", "controllers_text", default=",".join(("sf", "of", *BASELINES)),
              show_default=True, help="comma-separated controllers; the first is the "
              "reference of the ratios; NAME@PRESET runs NAME with PRESET's gains (e.g. "
              "sf@retuned beside the tuned sf); package.module:Class runs a user's law "
              "(its params with --set controller.python.params={...})")
@click.option("--gains", type=click.Choice(["tuned", "preset"]), default="tuned",
              show_default=True, help="tuned: each controller's preset PRESET-NAME from the "
              "fair tuning where it exists; preset: the plant preset's gains for all")
@click.option("--seeds", default=None,
              help="disturbance seeds, e.g. 10-19 (the held-out seeds of docs/comparison.md; "
                   "the tuning trained on 1 and 2); default: the scenario's simulation.seed")
@click.option("--duration", type=click.FloatRange(min=0, min_open=True), default=None,
              help="horizon of every run [s]; default: the scenario's simulation.duration")
@set_option
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="output directory: report.md, table.csv, metrics.json, tracking.png/.pdf, "
                   "sample_rate.png/.pdf, series.parquet, scenarios/*.toml, scenario.toml, "
                   "provenance.json")
@html_option
@force_option
@quiet_option
def compare(scenario_file, preset, controllers_text, gains, seeds, duration, overrides, out_dir,
            html, force, quiet):
    """Run the controllers on the same scenario and seeds, each with its own gains, and
    write the table (settled RMS and max |z1|, P(|z1| >= kb), RMS and max |u|, saturation
    time, control effort), the figures (tracking and error; error against the sample
    rate) and the report.

    A run stopped by an event is recorded (exit code 0). With --scenario (a recorded
    gait, say), every entry runs on that file's keys (reference, plant, sampling, horizon,
    seed) on top of the preset its gains come from. The horizon and the seed are the
    scenario's (the preset's without --scenario) unless --duration or --seeds is given.
    """
    from ..experiments.compare import run_compare, write_compare
    from ..outputs import OutputExistsError, OutputPathError
    from ..presets import PRESETS
    from ..scenario import ScenarioError

    from_file = {}
    if scenario_file is not None:
        if preset is not None:
            raise InputError("--scenario and --preset are exclusive: a scenario file names "
                             "its base preset in its top-level `preset` key")
        preset, from_file = scenario_overrides(scenario_file)
    preset = "retuned" if preset is None else preset
    if preset not in PRESETS:
        raise InputError(f"--preset {preset!r}: unknown preset; expected one of "
                         f"{', '.join(PRESETS)}")
    names = parse_controllers(controllers_text)
    seed_list = parse_seeds(seeds) if seeds is not None else None
    values = {**from_file, **parse_set(overrides)}
    # bad keys and values: exit 2, all at once
    # (per-law keys: the table of each entry's law, and no other)
    load_scenario(None, preset, values, list(dict.fromkeys(n.partition("@")[0] for n in names)))
    check_output(out_dir, force)
    bar = Progress(not quiet)
    try:
        result = run_compare(preset, names, seeds=seed_list, duration=duration, gains=gains,
                             overrides=values, progress=lambda d, n: bar("runs", d, n, "run"))
        write_compare(result, out_dir, force=force, html=html)
    except (OutputExistsError, OutputPathError) as exc:
        raise output_error(exc) from None
    except (ValueError, ScenarioError) as exc:
        raise InputError(str(exc)) from None
    finally:
        bar.close()
    click.echo(f"wrote {out_dir}/ (report.md, table.csv, metrics.json, tracking.png/.pdf, "
               "sample_rate.png/.pdf, series.parquet, scenarios/*.toml, scenario.toml, "
               "provenance.json" + (", report.html)" if html else ")"))
    horizon = result.configs[result.controllers[0]].simulation.duration
    click.echo(f"horizon {horizon:g} s, seeds {', '.join(map(str, result.seeds))}")
