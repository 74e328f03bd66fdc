"""The fidelity ladder's rungs (:data:`RUNGS`: each the one below it plus the keys of one
more physical effect, taken from the ``physical-2026a`` preset), their configurations, and the
record of a ladder run (:class:`LadderResult`). :mod:`hydroknee.experiments.ladder`
runs them; :mod:`hydroknee.experiments.ladder_report` renders what they show."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..params import Config
from ..presets import get as get_preset
from ..scenario import apply_overrides
from ..scenario.keys import key_value
from ..sim.results import RunResult


@dataclass(frozen=True)
class Rung:
    """One rung: its name, what it adds, and the keys it takes from the top plant."""

    name: str
    title: str
    keys: tuple[str, ...]


#: The rungs, bottom to top; each adds its keys to those of the rungs below it.
RUNGS: tuple[Rung, ...] = (
    Rung("paper", "the paper's valve (3)-(4), unbounded command", ()),
    Rung("saturation", "+ the valve's rated input, +-10 V", ("plant.command_limit",)),
    Rung("orifice", "+ critically lapped 4/3 servo valve: orifice flow, 14 MPa supply, "
         "tank, 20 L/min at 3.5 MPa per land",
         ("plant.valve_model", "plant.supply_pressure", "plant.tank_pressure",
          "plant.rated_flow", "plant.rated_pressure_drop", "plant.laminar_pressure")),
    Rung("spool", "+ spool dynamics, second order, 100 Hz",
         ("plant.spool_bandwidth", "plant.spool_damping")),
    Rung("cavitation", "+ cavitation floor and relief valve",
         ("plant.pressure_clamp", "plant.min_pressure", "plant.max_pressure")),
    Rung("friction", "+ Coulomb and Stribeck seal friction",
         ("plant.coulomb_friction", "plant.stribeck_friction", "plant.stribeck_velocity",
          "plant.friction_velocity")),
    Rung("sampled", "+ 1 kHz sampled-data control, 1 um position quantisation, 10 kPa "
         "pressure noise, velocity by difference",
         ("controller.sample_period", "controller.delay_samples",
          "sensor.position_resolution", "sensor.position_noise", "sensor.pressure_noise",
          "sensor.velocity")),
)

#: The presets whose gains the ladder can run.
LADDER_PRESETS = ("retuned", "physical-2026a")
#: The preset whose plant is the ladder's top rung.
TOP = "physical-2026a"

_ALL_KEYS = tuple(k for r in RUNGS for k in r.keys)


def rung_overrides(index: int, top: Config | None = None) -> dict[str, object]:
    """The ladder's keys on rung ``index`` (0 = ``paper``): the top plant's values for
    the keys of rungs ``1 .. index``, the paper's defaults for the others."""
    top = get_preset(TOP) if top is None else top
    paper = Config()
    on = {k for r in RUNGS[1:index + 1] for k in r.keys}
    return {k: key_value(top if k in on else paper, k) for k in _ALL_KEYS}


def rung_configs(base: Config, top: Config | None = None) -> list[Config]:
    """``base`` (a preset's configuration) on every rung, bottom to top."""
    return [apply_overrides(base, rung_overrides(i, top)) for i in range(len(RUNGS))]


@dataclass(frozen=True)
class Verdict:
    """Claims decided on each rung's runs, for :func:`hydroknee.experiments.ladder.run_ladder`.

    The ladder itself decides nothing: whoever asks for claims brings them (the paper's
    C1-C4 are :data:`hydroknee.paper.claims.LADDER_VERDICT`).

    Attributes
    ----------
    names : tuple of str
        The claims' names, the columns of the report's table.
    decide : callable
        ``decide(runs) -> dict``: from one rung's runs (controller name to its
        :class:`~hydroknee.sim.results.RunResult`), claim name to a dict with at least
        ``"held"`` (bool); an empty dict where these runs cannot decide them.
    note : callable
        ``note(reference) -> str``: a sentence for the report on what the claims mean on
        the scenario's reference (a ``reference`` section as a dict); ``""`` for none.
    """

    names: tuple[str, ...]
    decide: Callable[[dict[str, RunResult]], dict]
    note: Callable[[dict], str] = lambda reference: ""


@dataclass(frozen=True)
class LadderResult:
    """The ladder's runs and what they show.

    Attributes
    ----------
    preset : str
        The preset whose gains ran.
    configs : tuple of Config
        The configuration of each rung (controller switches of the configuration
        itself; each run sets its own).
    runs : tuple of dict
        Per rung, controller name to its :class:`~hydroknee.sim.results.RunResult`.
    claims : tuple of dict
        Per rung, the claims :class:`Verdict` decided (empty without one, or where
        the rung's runs cannot decide them).
    problems : tuple of list
        Per rung, what :func:`hydroknee.validation.check` reports for the six
        controllers (``"severity: problem"`` lines): a rung is run even when validation
        would refuse it, so that the ladder shows what happens there.
    flow_margin : dict
        The top rung's valve at full command against the reference's demand
        (:func:`hydroknee.flow.flow_margin`).
    model_kv : tuple of float
        Per rung, the ``kv`` of the controllers' model [m^3/(s V)]
        (:func:`hydroknee.plant.servo_valve.model_valve_gain`).
    claim_names : tuple of str
        The names of the claims (:attr:`Verdict.names`); empty without a verdict.
    claims_note : str
        The verdict's note on the reference (:attr:`Verdict.note`).
    """

    preset: str
    configs: tuple[Config, ...]
    runs: tuple[dict[str, RunResult], ...] = field(repr=False)
    claims: tuple[dict, ...] = field(repr=False)
    problems: tuple[list[str], ...]
    flow_margin: dict = field(repr=False)
    model_kv: tuple[float, ...]
    claim_names: tuple[str, ...] = ()
    claims_note: str = ""


__all__ = ["Rung", "RUNGS", "LADDER_PRESETS", "TOP", "rung_overrides", "rung_configs",
           "LadderResult", "Verdict"]
