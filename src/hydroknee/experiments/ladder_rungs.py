"""The fidelity ladder's rungs, per top preset (:data:`LADDERS`: each rung the one below
it plus the keys of one more physical effect, taken from the top preset), their
configurations, and the record of a ladder run (:class:`LadderResult`).
:mod:`hydroknee.experiments.ladder` runs them; :mod:`hydroknee.experiments.ladder_report`
renders what they show (from the record only: the rungs' titles are written here, from
the top preset's values, before any run)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..fmt import sig
from ..params import Config
from ..preset_data import TUNED_PRESETS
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


@dataclass(frozen=True)
class _Spec:
    """A rung before a top is chosen: its keys and its title as a function of the top
    preset's configuration."""

    keys: tuple[str, ...]
    title: Callable[[Config], str]


def _n(x: float) -> str:
    """A value of a title, three significant digits, no trailing zeros (``20``, ``1.1``)."""
    return f"{float(sig(x)):g}"


def _paper_title(top: Config, kv: float | None = None) -> str:
    return "the paper's valve (3)-(4), unbounded command" + (
        "" if kv is None else f", kv = {kv:.4g} m^3/(s V) (the top's orifice valve "
        "linearised at the expected load)")


def _orifice_title(top: Config) -> str:
    pl = top.plant
    return (f"+ critically lapped 4/3 servo valve: orifice flow, "
            f"{_n(pl.supply_pressure / 1e6)} MPa supply, tank, {_n(pl.rated_flow * 6e4)} "
            f"L/min at {_n(pl.rated_pressure_drop / 1e6)} MPa per land")


def _leg_title(top: Config) -> str:
    from ..sim.packing import controller_model

    leg, pl = top.leg, top.plant
    mass = controller_model(top)["mass"]
    how = (" (the leg's equivalent mass at the reference's mean angle)"
           if top.controller.mass == "leg" else "")
    return (f"+ the leg as the load: {_n(leg.mass)} kg shank and foot, "
            f"{_n(leg.inertia)} kg m^2 about the knee, {_n(leg.passive_damping)} N m s/rad "
            f"passive damping, on a {_n(pl.mass)} kg rod; the controllers' model mass "
            f"{_n(mass)} kg{how}")


def _lap_title(top: Config) -> str:
    pl = top.plant
    lap = ("zero-lapped valve (no overlap)"
           if pl.deadband_upper == pl.deadband_lower == 0.0 else
           f"the valve's overlap, {_n(pl.deadband_upper)} / {_n(pl.deadband_lower)} V")
    leak = (f", null leakage {_n(100 * pl.null_leakage / pl.rated_flow)} % of the rated "
            "flow" if pl.null_leakage > 0.0 else "")
    return f"+ {lap}{leak}"


def _sampled_title(top: Config) -> str:
    ct, se = top.controller, top.sensor
    parts = [f"{_n(1e-3 / ct.sample_period)} kHz sampled-data control"]
    if ct.delay_samples:
        parts.append(f"the command {ct.delay_samples} sample"
                     f"{'s' if ct.delay_samples > 1 else ''} late")
    if se.position_resolution > 0.0:
        parts.append(f"{_n(se.position_resolution * 1e6)} um position quantisation")
    if se.position_noise > 0.0:
        parts.append(f"{_n(se.position_noise * 1e6)} um position noise")
    if se.pressure_noise > 0.0:
        parts.append(f"{_n(se.pressure_noise / 1e3)} kPa pressure noise")
    parts.append("velocity by difference" if se.velocity == "difference"
                 else f"velocity {se.velocity}")
    return "+ " + ", ".join(parts)


_LEG_KEYS = ("plant.load", "plant.mass",
             *(f"leg.{k}" for k in Config().leg.model_dump()), "controller.mass")
_ORIFICE_KEYS = ("plant.valve_model", "plant.supply_pressure", "plant.tank_pressure",
                 "plant.rated_flow", "plant.rated_pressure_drop", "plant.laminar_pressure")

#: Every rung any ladder has, by name (:data:`LADDERS` orders them per top).
SPECS: dict[str, _Spec] = {
    "paper": _Spec((), _paper_title),
    "leg": _Spec(_LEG_KEYS, _leg_title),
    "saturation": _Spec(("plant.command_limit",), lambda top: (
        f"+ the valve's rated input, +-{_n(top.plant.command_limit)} V")),
    "orifice": _Spec(_ORIFICE_KEYS, _orifice_title),
    "lap": _Spec(("plant.deadband_upper", "plant.deadband_lower", "plant.null_leakage"),
                 _lap_title),
    "spool": _Spec(("plant.spool_bandwidth", "plant.spool_damping"), lambda top: (
        f"+ spool dynamics, second order, {_n(top.plant.spool_bandwidth)} Hz")),
    "slew": _Spec(("plant.spool_slew_rate",), lambda top: (
        f"+ the spool's slew-rate limit, {_n(top.plant.spool_slew_rate)} V/s")),
    "cavitation": _Spec(("plant.pressure_clamp", "plant.min_pressure", "plant.max_pressure"),
                        lambda top: "+ cavitation floor" + (
                            f" at {_n(top.plant.min_pressure / 1e3)} kPa"
                            if top.plant.min_pressure > 0.0 else "") + " and relief valve"),
    "air": _Spec(("plant.air_fraction", "plant.polytropic_exponent"), lambda top: (
        f"+ {_n(100 * top.plant.air_fraction)} % entrained air in the oil, polytropic "
        f"exponent {_n(top.plant.polytropic_exponent)}")),
    "friction": _Spec(("plant.coulomb_friction", "plant.stribeck_friction",
                       "plant.stribeck_velocity", "plant.friction_velocity"),
                      lambda top: "+ Coulomb and Stribeck seal friction"),
    "sampled": _Spec(("controller.sample_period", "controller.delay_samples",
                      "sensor.position_resolution", "sensor.position_noise",
                      "sensor.pressure_noise", "sensor.velocity"), _sampled_title),
}


@dataclass(frozen=True)
class Ladder:
    """A top preset's ladder.

    Attributes
    ----------
    top : str
        The preset whose plant is the top rung (and whose values the rungs' keys take).
    rungs : tuple of str
        Names of its rungs in :data:`SPECS`, bottom to top.
    extra_keys : dict
        Rung name to keys it takes from the top on this ladder besides its own.
    paper_valve_gain : bool
        Below the rung that brings ``plant.valve_gain`` (an extra key), the paper's valve
        has the top's orifice valve's linearised gain at the expected load
        (:func:`hydroknee.plant.servo_valve.model_valve_gain` of the top), instead of
        the paper's default.
    """

    top: str
    rungs: tuple[str, ...]
    extra_keys: dict = field(default_factory=dict)
    paper_valve_gain: bool = False


#: The ladders, by top preset. ``physical-2026a`` climbs in the seven rungs it always had.
#: ``physical`` adds the leg (second: every valve rung then drives the leg), the valve's lap
#: (after the orifice: null leakage needs the orifice valve without overlap), the spool's
#: slew limit (after the spool it limits), and air (after the cavitation floor: air
#: needs the clamp with a floor of at least 1 kPa); its paper valve is its orifice
#: valve linearised, and the orifice rung restores the preset's ``plant.valve_gain``
#: (the orifice valve does not read it), so that the top rung is the preset.
LADDERS: dict[str, Ladder] = {
    "physical-2026a": Ladder("physical-2026a", ("paper", "saturation", "orifice", "spool", "cavitation",
                                    "friction", "sampled")),
    "physical": Ladder("physical", ("paper", "leg", "saturation", "orifice", "lap", "spool", "slew",
                          "cavitation", "air", "friction", "sampled"),
                  extra_keys={"orifice": ("plant.valve_gain",)}, paper_valve_gain=True),
}
#: The presets whose gains the ladder can run, and the top preset each climbs to.
TOPS = {"retuned": "physical-2026a", "physical-2026a": "physical-2026a", "physical": "physical"}
#: The presets whose gains the ladder can run.
LADDER_PRESETS = tuple(TOPS)
#: The default top preset (of a preset or a scenario not in :data:`TOPS`).
TOP = "physical-2026a"


def ladder_of(preset: str) -> Ladder:
    """The ladder a preset's gains climb: :data:`TOPS`'s; for a tuned ``<plant>-<controller>``
    preset (``physical-sf``), its plant's (:data:`hydroknee.preset_data.TUNED_PRESETS`);
    :data:`TOP`'s for any other name (a scenario's label)."""
    plant = TUNED_PRESETS[preset][0] if preset in TUNED_PRESETS else preset
    return LADDERS[TOPS.get(plant, TOP)]


def _paper_kv(ladder: Ladder, top: Config) -> float | None:
    if not ladder.paper_valve_gain:
        return None
    from ..plant.servo_valve import model_valve_gain

    return model_valve_gain(top)


def _rung_keys(ladder: Ladder) -> list[tuple[str, ...]]:
    """Each rung's keys on ``ladder``: its own and the ladder's extra ones for it."""
    return [SPECS[name].keys + tuple(ladder.extra_keys.get(name, ())) for name in ladder.rungs]


def ladder_rungs(ladder: Ladder | str = TOP, top: Config | None = None) -> tuple[Rung, ...]:
    """The rungs of ``ladder`` (or of a top preset's name), titles and keys from the
    top preset's configuration ``top`` (default: the preset's)."""
    ladder = LADDERS[ladder] if isinstance(ladder, str) else ladder
    top = get_preset(ladder.top) if top is None else top
    kv = _paper_kv(ladder, top)
    return tuple(Rung(name, _paper_title(top, kv) if name == "paper" else SPECS[name].title(top),
                      keys) for name, keys in zip(ladder.rungs, _rung_keys(ladder)))


def _every_rung_overrides(ladder: Ladder, top: Config) -> list[dict[str, object]]:
    """:func:`rung_overrides` of every rung, bottom to top, the paper's values and the
    paper valve's gain found once."""
    keys = _rung_keys(ladder)
    paper = Config()
    bottom = {k: key_value(paper, k) for ks in keys for k in ks}
    kv = _paper_kv(ladder, top)
    if kv is not None:
        bottom["plant.valve_gain"] = kv
    out = []
    for index in range(len(keys)):
        on = {k for ks in keys[1:index + 1] for k in ks}
        out.append({k: key_value(top, k) if k in on else v for k, v in bottom.items()})
    return out


def rung_overrides(index: int, top: Config | None = None,
                   ladder: Ladder | str = TOP) -> dict[str, object]:
    """The ladder's keys on rung ``index`` (0 = ``paper``): the top plant's values for
    the keys of rungs ``1 .. index``, the paper's defaults for the others (the paper
    valve's linearised gain for ``plant.valve_gain`` where :attr:`Ladder.paper_valve_gain`)."""
    ladder = LADDERS[ladder] if isinstance(ladder, str) else ladder
    top = get_preset(ladder.top) if top is None else top
    return _every_rung_overrides(ladder, top)[index]


def rung_configs(base: Config, top: Config | None = None,
                 ladder: Ladder | str = TOP) -> list[Config]:
    """``base`` (a preset's configuration) on every rung of ``ladder``, bottom to top."""
    ladder = LADDERS[ladder] if isinstance(ladder, str) else ladder
    top = get_preset(ladder.top) if top is None else top
    return [apply_overrides(base, o) for o in _every_rung_overrides(ladder, top)]


#: The rungs of the default top's ladder (``physical-2026a``).
RUNGS: tuple[Rung, ...] = ladder_rungs(TOP)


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
    top : str
        The preset whose plant is the top rung.
    rungs : tuple of Rung
        The ladder's rungs, bottom to top.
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
    top: str
    rungs: tuple[Rung, ...]
    configs: tuple[Config, ...]
    runs: tuple[dict[str, RunResult], ...] = field(repr=False)
    claims: tuple[dict, ...] = field(repr=False)
    problems: tuple[list[str], ...]
    flow_margin: dict = field(repr=False)
    model_kv: tuple[float, ...]
    claim_names: tuple[str, ...] = ()
    claims_note: str = ""


__all__ = ["Rung", "SPECS", "Ladder", "LADDERS", "TOPS", "RUNGS", "LADDER_PRESETS", "TOP",
           "ladder_of", "ladder_rungs", "rung_overrides", "rung_configs", "LadderResult",
           "Verdict"]
