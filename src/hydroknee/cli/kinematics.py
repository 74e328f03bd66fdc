"""``hydroknee kinematics``: the ``[kinematics]`` section of a mounting, and back."""

from __future__ import annotations

from pathlib import Path

import click

from .common import (Command, InputError, echo_warnings, force_option, load_scenario,
                     output_error, parse_set, preset_option, scenario_option, set_option)


def _pair(ctx, param, value):
    if value is None:
        return None
    parts = value.split(",")
    try:
        along, off = (float(p) for p in parts)
    except ValueError:
        raise click.BadParameter("two numbers ALONG,OFF in metres, e.g. 0.25,0.05") from None
    return along, off


@click.command(cls=Command)
@scenario_option
@preset_option
@set_option
@click.option("--from-mounts", is_flag=True,
              help="derive d1-d4 and d7 from --thigh, --shank, --retracted and --stroke")
@click.option("--thigh", callback=_pair, metavar="ALONG,OFF",
              help="thigh pin in the thigh frame: along the thigh from the knee, off it [m]")
@click.option("--shank", callback=_pair, metavar="ALONG,OFF",
              help="shank pin in the shank frame: along the shank from the knee, off it [m]")
@click.option("--retracted", type=float, help="pin-to-pin length, rod fully retracted [m]")
@click.option("--stroke", type=float, help="the rod's travel [m]; must equal Vb/Ab + Vs/As")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="also write kinematics.png/.pdf (x1 against the knee angle over the "
                   "reference, the stroke limits marked), scenario.toml, provenance.json")
@force_option
def kinematics(scenario_file, preset, overrides, from_mounts, thigh, shank, retracted, stroke,
               out_dir, force):
    """Print the [kinematics] section of a mounting (with --from-mounts) or the mounting
    of a scenario's [kinematics] (without), then check the reference's reach and stroke
    on it.

    The frames and the cylinder's lengths: docs/your-exoskeleton.md. The plant (areas,
    chamber volumes) and the reference are the scenario's or the preset's.
    """
    from ..plant.mounting import (Mounting, MountingError, kinematics_toml,
                                  linkage_from_mounting, mounting_from_linkage)
    from ..scenario import ScenarioError
    from ..validation import validate

    values = parse_set(overrides)
    # no controller runs: the checks of a law are not this command's
    base = load_scenario(scenario_file, preset, values, ()) if not from_mounts else None
    if from_mounts:
        missing = [n for n, v in (("--thigh", thigh), ("--shank", shank),
                                  ("--retracted", retracted), ("--stroke", stroke))
                   if v is None]
        if missing:
            raise InputError("--from-mounts needs " + ", ".join(missing))
        from ..scenario import load as load_unvalidated

        try:
            plant = load_unvalidated(scenario_file, preset=preset if scenario_file is None
                                     else None, overrides=values).plant
        except ScenarioError as exc:
            raise InputError(exc.message()) from None
        try:
            linkage = linkage_from_mounting(Mounting(thigh, shank, retracted, stroke), plant)
        except MountingError as exc:
            raise InputError("the mounting gives no linkage:\n  " + "\n  ".join(
                f"{w} = {v!r}: {r}; allowed: {a}" for w, v, a, r in exc.problems)) from None
        click.echo(kinematics_toml(linkage), nl=False)
        values.update({f"kinematics.{k}": repr(getattr(linkage, k))
                       for k in ("d1", "d2", "d3", "d4", "d7")})
        base = load_scenario(scenario_file, preset, values, ())
    else:
        m = mounting_from_linkage(base.kinematics, base.plant)
        click.echo(kinematics_toml(base.kinematics), nl=False)
        click.echo(f"# mounting: --thigh {m.thigh[0]!r},{m.thigh[1]!r} --shank "
                   f"{m.shank[0]!r},{m.shank[1]!r} --retracted {m.retracted_length!r} "
                   f"--stroke {m.stroke!r}")
    try:
        echo_warnings(validate(base, ()))
    except ScenarioError as exc:  # pragma: no cover - load_scenario validated it
        raise InputError(exc.message()) from None
    if out_dir is not None:
        from ..experiments.reference_show import write_kinematics_figure
        from ..outputs import OutputExistsError, OutputPathError, check_writable

        try:
            check_writable(Path(out_dir), force)
            write_kinematics_figure(base, out_dir, force=force)
        except (OutputExistsError, OutputPathError) as exc:
            raise output_error(exc) from None
        click.echo(f"# wrote {out_dir}/ (kinematics.png/.pdf, scenario.toml, provenance.json)")
