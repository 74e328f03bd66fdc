"""Typed, immutable parameter records of a hydroknee run.

Every field carries its SI unit in its description. Quantities that follow from
others (the flow factor ``tau = Ab/As``, the linkage's derived lengths and angles)
are functions in :mod:`hydroknee.plant.cylinder` and :mod:`hydroknee.plant.linkage`,
never stored defaults, so that changing one field can never leave a stale copy.

The defaults of every record are the ``paper`` preset: the published values of
Yang et al. (2022, Table 1 and section 4) and, for what the paper leaves open, the
reconstruction's documented choices (``docs/reproduction.md``).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from typing import Any

from pydantic import Field, create_model, model_validator

from .control.open_loop import InputParams  # noqa: F401  (the [input] section)
from .control.python_law import USER_LAW
from .control.registry import (ALL_CONTROLLERS, BASELINES, FEEDBACK_CONTROLLERS, LAWS,  # noqa: F401
                               LAW_TABLES,
                               STUDY_CONTROLLERS, switch_keys, user_law_path)
from .bounds import (MAX_AREA, MAX_VOLUME, MAX_PRESSURE, MAX_FORCE, MAX_BULK_MODULUS, MAX_MASS, MAX_DAMPING, MAX_FLOW, MAX_VALVE_GAIN, MAX_LEAKAGE, MAX_SPOOL_BANDWIDTH, MAX_AIR_FRACTION, MAX_LENGTH)  # noqa: F401
from .fields import RENAMED_SECTIONS, warn_renamed  # noqa: F401
from .fields import Record as _Record
from .leg_params import HumanParams, LegParams
from .plant_params import PlantParams


class LinkageParams(_Record):
    """Knee linkage lengths of eqs (11)-(12) (section 4 and docs/reconstruction.md)."""

    d1: float = Field(0.05, gt=0, le=MAX_LENGTH, description="d1: thigh mount offset [m]")
    d2: float = Field(
        0.25, gt=0, le=MAX_LENGTH, description="d2: thigh mount distance along the thigh [m]")
    d3: float = Field(
        0.08, gt=0, le=MAX_LENGTH, description="d3: shank mount distance along the shank [m]")
    d4: float = Field(0.06, gt=0, le=MAX_LENGTH, description="d4: shank mount offset [m]")
    d7: float = Field(
        0.22986010399389514, gt=0, le=MAX_LENGTH,
        description=(
            "d7: actuator length at x1 = 0, a length of the mechanism; default "
            "L(117 deg) - 8 mm for d1-d4 above (plant.linkage.d7_for_extension) [m]"
        ),
    )


class ReferenceParams(_Record):
    """Desired knee angle: qd(t) = mean + amplitude sin(2 pi f t) (section 4), or a
    recorded trajectory read from a table (hydroknee.reference_table)."""

    kind: Literal["sine", "table"] = Field(
        "sine", description="the paper's sinusoid (mean_angle, amplitude, frequency) or a "
        "table of the knee angle over time (file, time_column, angle_column, ...)")

    mean_angle: float = Field(math.pi / 2, description="mean knee angle [rad] (paper: 90 deg)")
    amplitude: float = Field(
        0.6 * math.pi / 4, ge=0, description="amplitude of the knee angle [rad] (paper: 27 deg)"
    )
    frequency: float = Field(1.0, gt=0, description="frequency of the knee motion [Hz]")
    file: str = Field(
        "", description="CSV table of the knee angle (kind = \"table\"); a relative path is "
        "read from the scenario file's directory (from the working directory for --set) "
        "[path]")
    time_column: str = Field("time", description="column of the table holding the time [s]")
    angle_column: str = Field(
        "knee_angle", description="column of the table holding the knee angle "
        "[reference.angle_unit]")
    angle_unit: Literal["deg", "rad"] = Field(
        "deg", description="unit of the angle column and of reference.offset and "
        "reference.smoothing")
    periodic: bool = Field(
        True, description="repeat the table's cycle (its last row closes the cycle); false: "
        "the run may not outlast the table")
    smoothing: float = Field(
        0.0, ge=0, description="largest RMS departure of the spline from the table's angles; "
        "0: the interpolating spline [reference.angle_unit]")
    offset: float = Field(
        0.0, description="added to the table's angles: from the data's zero to the linkage's "
        "knee angle [reference.angle_unit]")


class DisturbanceParams(_Record):
    """Disturbance fd and interaction force fe per unit mass, section 4 [m/s^2].

    ``fd = s (a sin(2 pi f t) + b cos(2 pi f t) + r rand + c)`` and
    ``fe = s (a' sin(2 pi f t) + b' cos(2 pi f t) + c')`` with ``s = scale``.
    """

    scale: float = Field(1.0, ge=0, description="multiplies fd and fe; 0 turns them off [-]")
    frequency: float = Field(1.0, gt=0, description="frequency of the periodic terms [Hz]")
    fd_sin: float = Field(1.2, description="sine coefficient of fd [m/s^2]")
    fd_cos: float = Field(2.0, description="cosine coefficient of fd [m/s^2]")
    fd_random: float = Field(3.0, description="coefficient of the uniform random term of fd [m/s^2]")
    fd_const: float = Field(0.5, description="constant term of fd [m/s^2]")
    fe_sin: float = Field(2.0, description="sine coefficient of fe [m/s^2]")
    fe_cos: float = Field(8.0, description="cosine coefficient of fe [m/s^2]")
    fe_const: float = Field(1.0, description="constant term of fe [m/s^2]")
    random: bool = Field(
        True, description="draw rand ~ U[0, 1); false replaces it by its mean 0.5"
    )
    random_period: float = Field(
        1e-5, gt=0, description="time over which one draw of rand is held: rand is piecewise "
        "constant, a new draw every random_period, which must be a whole multiple of "
        "simulation.dt (the default is the reconstruction's step, not a value of the paper) [s]")


def _and(words: list[str]) -> str:
    """``a, b and c``."""
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]


class _ControllerKeys(_Record):
    """The controller: its law, what every law shares, and the table of the law that runs.

    ``kind`` names the law; the error bound, the sampling, the delay, the deadband inverse
    and the controller's model of the plant are shared; the law's own parameters are the
    table ``[controller.<kind>]``."""

    kind: Literal[tuple(LAWS)] = Field(  # type: ignore[valid-type]
        "backstepping", description="the law; of the laws' tables the scenario gives its "
        "table controller.<kind> alone (hydroknee.control.registry): " + "; ".join(
            f"{k}, {x.summary}" for k, x in LAWS.items()) + "; " + _and(
            [k for k, x in LAWS.items() if x.sampled_only])
        + " need controller.sample_period > 0")
    kb: float = Field(
        0.05, gt=0, description="kb: bound on the tracking error |z1|, which every law is "
        "judged by (the violation metrics); for a law with the barrier (backstepping) its "
        "kb of (31), at which the run stops [m]")
    sample_period: float = Field(
        1e-5, ge=0,
        description="period at which the law is evaluated and its states advanced, a whole "
        "multiple of simulation.dt; 0: continuous control (every RK4 stage) [s]")
    delay_samples: int = Field(
        0, ge=0, description="samples by which the computed command reaches the valve late [-]")
    open_loop: bool = Field(
        False, description="no feedback: the valve command is the signal of the input "
        "section (the open-loop controller; the barrier, the observers and the network are "
        "off)")
    deadband_inverse: bool = Field(
        False, description="add the inverse of the valve's deadband (4) to the command: "
        "+plant.deadband_upper above controller.deadband_band, -plant.deadband_lower below "
        "its negative (control.valve_inverse)")
    deadband_band: float = Field(
        0.05, gt=0, description="half-width of the band around 0 V inside which the deadband "
        "inverse is linear (continuous at its edges) [V]")
    valve_gain: float = Field(
        0.0, ge=0, le=MAX_VALVE_GAIN,
        description="kv of the controller's model (8); 0: plant.valve_gain on the "
        "paper valve, and on the orifice valve its linearised flow gain at the expected load "
        "(plant.servo_valve.model_valve_gain) [m^3/(s V)]")
    mass: Annotated[float, Field(gt=0, le=MAX_MASS)] | Literal["plant", "leg"] = Field(
        "plant", description="m of the controller's model, read by the backstepping law "
        "(19)-(37) and the disturbance observer (27); \"plant\": plant.mass; \"leg\": "
        "J/r(q_mean)^2 + plant.mass, the leg's equivalent mass at the reference's mean "
        "angle (plant.leg.model_mass). A Monte Carlo that draws plant.mass sets it to the "
        "nominal value, so the draw is a model error [kg]")
    bulk_modulus: (Annotated[float, Field(gt=0, le=MAX_BULK_MODULUS)]
                   | Literal["plant"]) = Field(
        "plant", description="beta_e of the controller's model, read by the control law "
        "(37); \"plant\": plant.bulk_modulus [Pa]")
    deadband_upper: Annotated[float, Field(ge=0)] | Literal["plant"] = Field(
        "plant", description="b-bar of the controller's model, the width the deadband "
        "inverse adds above controller.deadband_band; \"plant\": plant.deadband_upper [V]")
    deadband_lower: Annotated[float, Field(ge=0)] | Literal["plant"] = Field(
        "plant", description="b of the controller's model, the width the deadband inverse "
        "subtracts below -controller.deadband_band; \"plant\": plant.deadband_lower [V]")


    @property
    def law_params(self):
        """The table of the law that runs, ``[controller.<kind>]`` (``None`` for a law
        without parameters)."""
        return getattr(self, self.kind, None)

    def running(self) -> dict[str, Any]:
        """What the run uses: the shared keys and the table of the law that runs (the
        other laws' tables left out), by name."""
        return {k: getattr(self, k) for k in type(self).model_fields
                if k not in LAW_TABLES or k == self.kind}

    def __eq__(self, other: object) -> bool:
        """Equal when they run alike: the same shared keys and the same table of the same
        law, whatever the other laws' tables hold (a scenario file does not carry them)."""
        if not isinstance(other, _ControllerKeys):
            return NotImplemented
        return self.running() == other.running()

    def __hash__(self) -> int:
        return hash(repr(sorted(self.running().items())))


#: The controller's record: the keys every law shares above, then one sub-table
#: ``[controller.<kind>]`` per law that declares a record of its own
#: (:data:`hydroknee.control.registry.LAWS`). A scenario file, its dump and its hash
#: hold only the table of the law ``kind`` names (a discriminated union on the law's
#: name, :mod:`hydroknee.scenario`); the record keeps a table for every law, so that a
#: preset can carry its parameters for each law and a switch of ``kind`` finds them.
ControllerParams = create_model(
    "ControllerParams", __base__=_ControllerKeys, __module__=__name__,
    **{kind: (x.record, x.record()) for kind, x in LAWS.items() if x.record is not None})
ControllerParams.__doc__ = _ControllerKeys.__doc__


class SensorParams(_Record):
    """What the sampled-data controller measures (seeded, reproducible noise)."""

    position_resolution: float = Field(
        0.0, ge=0, description="quantisation step of the rod position sensor; 0: exact [m]")
    position_noise: float = Field(0.0, ge=0, description="rod position noise, RMS [m]")
    pressure_noise: float = Field(0.0, ge=0, description="chamber pressure noise, RMS [Pa]")
    velocity: Literal["exact", "difference", "observer"] = Field(
        "exact", description="how state feedback gets x2: the plant's velocity (exact, the "
        "paper), the difference of successive measured positions, or the high-gain "
        "observer (51) (which makes state feedback the output-feedback law)")


class InitialState(_Record):
    """Initial plant state (not given by the paper)."""

    rod_position: Annotated[float, Field()] | Literal["reference"] = Field(
        0.0, description="x1(0): initial rod displacement (0: actuator length d7), or "
        "\"reference\": the desired rod position x1d(0) where the reference starts, "
        "through the linkage (reference_table.initial_rod_state), whatever the offset or "
        "the mounting [m]")
    rod_velocity: Annotated[float, Field()] | Literal["reference"] = Field(
        0.0, description="x2(0): initial rod velocity, or \"reference\": the desired rod "
        "velocity dx1d/dt(0) [m/s]")
    pressure_b: float = Field(
        3e6, ge=0, le=MAX_PRESSURE, description="Pb(0): absolute pressure of chamber b [Pa]")
    pressure_s: float = Field(
        7e6, ge=0, le=MAX_PRESSURE, description="Ps(0): absolute pressure of chamber s [Pa]")
    observer: Literal["zero", "rod"] = Field(
        "zero", description="initial state of the high-gain observer (51): \"zero\" "
        "(w1 = w2 = 0, the paper's) or \"rod\" (w1 = x1(0), the first measurement, "
        "w2 = 0), for a rod that does not start at 0")
    spool_position: float = Field(
        0.0, description="xs(0): the spool's initial position, as the command that holds it "
        "there (a replay that starts part way through a record, hydroknee identify); "
        "read only with plant.spool_bandwidth > 0; within +-plant.command_limit when the "
        "valve has one [V]")


class SimParams(_Record):
    """Fixed-step integration and logging."""

    dt: Annotated[float, Field(gt=0)] | Literal["auto"] = Field(
        1e-5, description="integration step of the plant, or \"auto\": the largest whole "
        "fraction of controller.sample_period that the plant's time scales allow and that "
        "meets simulation.tolerance, checked by step doubling at the start of the run [s]")
    tolerance: float = Field(
        1e-6, gt=0, description="accuracy the automatic plant step must meet: the step-doubling "
        "estimate of the largest rod position error over the check [m]")
    duration: float = Field(10.0, gt=0, description="simulated horizon [s]")
    log_every: int = Field(100, ge=1, description="log one row every this many steps [-]")
    seed: int = Field(
        0, ge=0, description="seed of the random disturbance term and the sensor noise [-]")
    settle_time: float = Field(
        1.0, ge=0, description="time after which the settled metrics (rms_z1_settled, "
        "max_abs_z1_settled, the chatter and the command's variation) are accumulated [s]")
    chatter_frequency: float = Field(
        50.0, gt=0, description="cut-off of the high-pass filter through which the rod "
        "velocity gives the chatter metrics (chatter_velocity_rms, limit_cycle); below "
        "the Nyquist frequency 1/(2 simulation.dt) of the plant step [Hz]")


class Config(_Record):
    """A complete, resolved description of one closed-loop run.

    Each section is a record; its attribute is its name in scenario files and dotted
    keys (``config.simulation.dt`` is ``simulation.dt``).
    """

    plant: PlantParams = PlantParams()
    kinematics: LinkageParams = LinkageParams()
    reference: ReferenceParams = ReferenceParams()
    disturbance: DisturbanceParams = DisturbanceParams()
    controller: ControllerParams = ControllerParams()
    sensor: SensorParams = SensorParams()
    input: InputParams = InputParams()
    initial: InitialState = InitialState()
    simulation: SimParams = SimParams()
    leg: LegParams = LegParams()
    human: HumanParams = HumanParams()

    @model_validator(mode="before")
    @classmethod
    def _renamed_sections(cls, data: Any) -> Any:
        """``Config(sim=..., linkage=...)``: the former names, with a warning."""
        if isinstance(data, dict) and any(old in data for old in RENAMED_SECTIONS):
            data = dict(data)
            for old, new in RENAMED_SECTIONS.items():
                if old in data:
                    if new in data:
                        raise ValueError(f"give {new} only ({old} is its former name)")
                    warn_renamed(old, new, stacklevel=5)
                    data[new] = data.pop(old)
        return data

    @property
    def sim(self) -> SimParams:
        """Deprecated: :attr:`simulation`."""
        warn_renamed("Config.sim", "Config.simulation")
        return self.simulation

    @property
    def linkage(self) -> LinkageParams:
        """Deprecated: :attr:`kinematics`."""
        warn_renamed("Config.linkage", "Config.kinematics")
        return self.kinematics

    def model_copy(self, *, update: dict[str, Any] | None = None, deep: bool = False):
        """A copy with ``update``'s sections replaced (pydantic's ``model_copy``, which
        does not validate); the former section names are read as the new ones, with a
        warning, rather than stored beside them as attributes no code reads."""
        if update and any(old in update for old in RENAMED_SECTIONS):
            update = dict(update)
            for old, new in RENAMED_SECTIONS.items():
                if old in update:
                    if new in update:
                        raise ValueError(f"give {new} only ({old} is its former name)")
                    warn_renamed(f"model_copy(update={{{old!r}: ...}})", repr(new))
                    update[new] = update.pop(old)
        return super().model_copy(update=update, deep=deep)

    def same_configuration(self, other: Config) -> bool:
        """Whether ``other`` describes the same run: equal sections, whatever else a
        :class:`~hydroknee.scenario.Scenario` holds (its preset, description, output
        and validation settings)."""
        return all(getattr(self, s) == getattr(other, s) for s in Config.model_fields)

    def with_controller(self, name: str):
        """This configuration (or scenario) with the switches of the named controller set.

        Parameters
        ----------
        name : str
            One of :data:`ALL_CONTROLLERS` (the laws' named controllers, declared by
            each law, :mod:`hydroknee.control.registry`) or ``open-loop``; or a user's
            law by its import path,
            ``package.module:Class`` (a name with a colon), or by the name a plugin
            registers (:func:`hydroknee.control.registry.plugin_laws`):
            ``controller.kind = "python"``, ``controller.python.path``, its ``params``
            kept.

        Returns
        -------
        Config
            Of the same type as ``self`` (a :class:`~hydroknee.scenario.Scenario` keeps
            its preset, description, output and validation settings).
        """
        path = user_law_path(name)
        if path is not None:  # a user's law (docs/your-controller.md)
            ctrl = _switched(self.controller, USER_LAW).model_copy(update={
                "python": self.controller.python.model_copy(update={"path": path})})
            return self.model_copy(update={"controller": ctrl})
        if name not in ALL_CONTROLLERS:
            raise ValueError(
                f"unknown controller {name!r}; expected one of {', '.join(ALL_CONTROLLERS)}"
            )
        return self.model_copy(update={
            "controller": _switched(self.controller, ALL_CONTROLLERS[name])})


def _switched(controller: ControllerParams, switches) -> ControllerParams:
    """``controller`` with a named controller's switches set (their keys:
    :func:`hydroknee.control.registry.switch_keys`); the tables of the other laws are
    kept, so that a switch back to one of them finds its parameters."""
    update: dict[str, Any] = {}
    tables: dict[str, dict[str, Any]] = {}
    for key, value in switch_keys(switches).items():
        table, dot, name = key.rpartition(".")
        if dot:
            tables.setdefault(table, {})[name] = value
        else:
            update[key] = value
    for table, values in tables.items():
        update[table] = getattr(controller, table).model_copy(update=values)
    return controller.model_copy(update=update)


#: The plant quantities of which the controller keeps its own model value:
#: ``controller.NAME`` is ``plant.NAME`` in the controller's model, ``"plant"`` (the
#: default) reading the plant's own (``controller.valve_gain``, whose 0 means the
#: plant's, is the model's kv).
CONTROLLER_MODEL: tuple[str, ...] = ("mass", "bulk_modulus", "deadband_upper",
                                     "deadband_lower")


#: The named controllers, from the laws' declarations (:mod:`hydroknee.control.registry`):
#: the six of the study (``CONTROLLERS``), the baselines, every feedback controller and
#: every named controller with the open-loop one.
CONTROLLERS = STUDY_CONTROLLERS
OPEN_LOOP = {name: s for name, s in ALL_CONTROLLERS.items() if s.get("open_loop")}


#: ``with_controller(config, name)``: :meth:`Config.with_controller` as a function.
with_controller = Config.with_controller
