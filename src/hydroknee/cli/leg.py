"""``hydroknee leg``: the ``[leg]`` section of a wearer from body mass and height."""

from __future__ import annotations

import click

from .common import Command, InputError


def _positive(name, value, hi):
    if value is not None and not 0.0 < value <= hi:
        raise InputError(f"{name} = {value!r}: allowed (0, {hi:g}]")


@click.command(cls=Command)
@click.option("--body-mass", type=float, required=True, help="the wearer's mass M [kg]")
@click.option("--height", type=float, required=True, help="the wearer's height H [m]")
@click.option("--exo-mass", type=float, default=0.0, show_default=True,
              help="the exoskeleton's shank link, a uniform bar from the knee [kg]")
@click.option("--exo-length", type=float, default=None,
              help="the link's length from the knee [m]; default the shank's, 0.246 H")
def leg(body_mass, height, exo_mass, exo_length):
    """Print the [leg] section (mass, com_distance, inertia about the knee) of a wearer
    of mass M and height H, from Winter's anthropometric fractions
    (docs/exoskeleton.md); paste it into a scenario with plant.load = "leg"."""
    from ..anthropometry import leg_from_body

    _positive("--body-mass", body_mass, 500.0)
    _positive("--height", height, 3.0)
    _positive("--exo-length", exo_length, 3.0)
    if not 0.0 <= exo_mass <= 100.0:
        raise InputError(f"--exo-mass = {exo_mass!r}: allowed [0, 100] kg")
    lg = leg_from_body(body_mass, height, exo_mass, exo_length)
    link = (f", and a {exo_mass:g} kg shank link" if exo_mass > 0 else ", without a link")
    click.echo(f"# the shank and foot of a {body_mass:g} kg, {height:g} m wearer{link}\n"
               "# (Winter's fractions, docs/exoskeleton.md); shank length "
               f"{lg.shank_length:.4g} m\n"
               "[leg]\n"
               f"mass = {lg.mass:.6g}            # [kg]\n"
               f"com_distance = {lg.com_distance:.6g}   # [m] from the knee\n"
               f"inertia = {lg.inertia:.6g}        # [kg m^2] about the knee\n"
               f"# largest gravity torque m g d = {lg.mass * 9.81 * lg.com_distance:.4g} N m")
