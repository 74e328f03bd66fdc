"""A rig's record for ``hydroknee identify``: its columns mapped to the plant's channels,
their units and noise, and the scenario that replays it.

The record is a CSV file (:mod:`hydroknee.csv_columns`, the checks of a table
reference: monotone time, finite values, an error naming the column and the row) with
a time column [s], the valve command ``u`` [V] (required) and any of the measured
channels :data:`CHANNELS`: the rod position ``x1``, the knee angle ``q``, the chamber
pressures ``Pb`` and ``Ps``. ``--channel NAME=COLUMN[:UNIT][:SIGMA]`` maps a column to
a channel, in a unit of :data:`UNITS`, with its noise ``SIGMA`` (RMS, in the channel's
SI unit: m, rad, Pa). hydroknee's own simulate CSV (``t``, ``u``, ``x1``, ``Pb``,
``Ps`` in SI units) is read without options: u, x1, Pb and Ps.

A channel's sigma defaults to the scenario's sensor model: ``sensor.position_noise``
combined with the quantisation ``sensor.position_resolution / sqrt(12)`` for ``x1``
(``q``: through the linkage's Jacobian at the record's mean), ``sensor.pressure_noise``
for the pressures; where the scenario has no noise, :data:`FALLBACK_FRACTION` of the
channel's own RMS about its mean (said so in the report). The intervals scale with the
residuals' own variance, so a sigma only weighs the channels against each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..csv_columns import read_columns
from ..scenario import Problem, ScenarioError

#: The measured channels and their SI units.
CHANNELS = {"x1": "m", "q": "rad", "Pb": "Pa", "Ps": "Pa"}
#: Units a column may be in: factor to the channel's SI unit.
UNITS = {"u": {"V": 1.0, "mV": 1e-3},
         "x1": {"m": 1.0, "mm": 1e-3, "um": 1e-6},
         "q": {"rad": 1.0, "deg": math.pi / 180.0},
         "Pb": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "bar": 1e5},
         "Ps": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "bar": 1e5}}
#: A channel with no noise in the scenario is weighed by this fraction of its RMS [-].
FALLBACK_FRACTION = 1e-3
#: Largest departure of a record's time step from its median step [-].
UNIFORM_TOLERANCE = 0.01


@dataclass(frozen=True)
class Channel:
    """One mapped column: channel ``name`` read from ``column`` in ``unit``, with its
    noise ``sigma`` [SI] (``None``: from the scenario)."""

    name: str
    column: str
    unit: str
    sigma: float | None = None


def parse_channel(text: str) -> Channel:
    """``NAME=COLUMN[:UNIT][:SIGMA]`` of ``--channel``.

    Raises
    ------
    ScenarioError
        Naming ``--channel``: an unknown channel or unit, a sigma that is not a number > 0.
    """
    name, sep, rest = text.partition("=")
    name = name.strip()
    allowed = "NAME=COLUMN[:UNIT][:SIGMA], NAME one of u, " + ", ".join(CHANNELS)
    if not sep or name not in UNITS or not rest.strip():
        raise ScenarioError([Problem("--channel", text, allowed,
                                     f"unknown channel {name!r}" if sep and rest.strip()
                                     else "expected NAME=COLUMN")])
    parts = rest.split(":")
    column = parts[0].strip()
    unit = parts[1].strip() if len(parts) > 1 and parts[1].strip() else next(iter(UNITS[name]))
    if unit not in UNITS[name]:
        raise ScenarioError([Problem("--channel", text, "a unit of " + name + ": "
                                     + ", ".join(UNITS[name]), f"unknown unit {unit!r}")])
    sigma = None
    if len(parts) > 2:
        try:
            sigma = float(parts[2])
        except ValueError:
            sigma = math.nan
        if not (math.isfinite(sigma) and sigma > 0) or name == "u":
            raise ScenarioError([Problem(
                "--channel", text, "SIGMA a number > 0 in the channel's SI unit (m, rad, Pa);"
                " u takes none (it is the input)", f"bad SIGMA {parts[2]!r}")])
    if len(parts) > 3:
        raise ScenarioError([Problem("--channel", text, allowed, "too many fields")])
    return Channel(name, column, unit, sigma)


@dataclass(frozen=True)
class Record:
    """A record read and checked (:func:`read_record`).

    Attributes
    ----------
    path : str
    time_column : str
    t : ndarray
        Times of the samples [s].
    u : ndarray
        The command [V].
    y : dict
        ``{channel: ndarray}`` the measured channels [SI].
    channels : dict
        ``{channel: Channel}`` of ``u`` and each measured channel.
    period : float
        The sample period, the median time step [s].
    sha256 : str
    """

    path: str
    time_column: str
    t: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    y: dict = field(repr=False)
    channels: dict
    period: float
    sha256: str


def default_channels(names) -> tuple[str, list[Channel]]:
    """The time column and the channels a record's header names without options:
    hydroknee's own CSV (``t``), or columns named ``time`` and ``u``, ``x1``, ``q``,
    ``Pb``, ``Ps``; ``q`` only when there is no ``x1``."""
    time = "t" if "t" in names else "time"
    found = [Channel("u", "u", "V")]
    found += [Channel(n, n, CHANNELS[n]) for n in ("x1", "Pb", "Ps") if n in names]
    if "x1" not in names and "q" in names:
        found.append(Channel("q", "q", "rad"))
    return time, found


def read_record(path: str, channels: list[Channel] | None = None, time_column: str | None = None,
                option: str = "--data") -> Record:
    """Read a record.

    Parameters
    ----------
    path : str
        The CSV file.
    channels : list of Channel, optional
        The mapping (``--channel``); default :func:`default_channels`; ``u`` is added
        as the column ``u`` [V] when not mapped.
    time_column : str, optional
        Default ``t`` when the header has it, else ``time``.
    option : str
        The option that named the file (``--data``, ``--validate``).

    Raises
    ------
    ScenarioError
        The file's problems (:func:`~hydroknee.csv_columns.read_columns`), a record
        without a measured channel, samples not evenly spaced (naming the row).
    """
    try:
        with open(path, encoding="utf-8-sig") as fh:
            head = next((ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")), "")
    except (OSError, UnicodeDecodeError, ValueError):
        head = ""  # read_columns says what is wrong with the file
    names = [c.strip() for c in head.split(",")]
    d_time, d_channels = default_channels(names)
    time = time_column or d_time
    chans = {c.name: c for c in (channels if channels else d_channels)}
    chans.setdefault("u", Channel("u", "u", "V"))
    measured = [n for n in chans if n != "u"]
    if not measured:
        raise ScenarioError([Problem(option, path, "a record with u and at least one of "
                                     + ", ".join(CHANNELS) + " (--channel NAME=COLUMN)",
                                     "no measured channel to fit")])
    cols = read_columns(path, option, [("--time-column", time)]
                        + [(f"--channel {n}", c.column) for n, c in chans.items()],
                        time=time, min_rows=8, min_rows_reason="a record to fit")
    t = cols.values[time]
    steps = np.diff(t)
    T = float(np.median(steps))
    bad = np.abs(steps - T) > UNIFORM_TOLERANCE * T
    if np.any(bad):
        i = int(np.argmax(bad)) + 1
        raise ScenarioError([Problem(option, path, f"samples evenly spaced within "
                                     f"{100 * UNIFORM_TOLERANCE:g} % of {T:.6g} s",
                                     f"{path}: column {time!r}, row {i + 1} (line "
                                     f"{cols.lines[i]}): a step of {steps[i - 1]:.6g} s")])
    conv = {n: cols.values[c.column] * UNITS[n][c.unit] for n, c in chans.items()}
    return Record(path=path, time_column=time, t=t, u=conv["u"],
                  y={n: conv[n] for n in measured}, channels=chans, period=T,
                  sha256=cols.sha256)


def sigmas(record: Record, scenario) -> dict[str, tuple[float, str]]:
    """``{channel: (sigma [SI], where it came from)}`` (module docstring)."""
    sn = scenario.sensor
    out = {}
    for n in record.y:
        given = record.channels[n].sigma
        if given is not None:
            out[n] = (given, "--channel")
            continue
        if n in ("x1", "q"):
            s = math.hypot(sn.position_noise, sn.position_resolution / math.sqrt(12.0))
            src = "sensor.position_noise, sensor.position_resolution"
            if n == "q" and s > 0:
                s = s / _rod_per_angle(scenario, record.y["q"])
        else:
            s, src = sn.pressure_noise, "sensor.pressure_noise"
        if not s > 0:
            s = FALLBACK_FRACTION * float(np.std(record.y[n])) or 1.0
            src = f"{FALLBACK_FRACTION:g} x the channel's RMS (the scenario's sensor has no noise)"
        out[n] = (s, src)
    return out


def _rod_per_angle(scenario, q) -> float:
    """|dx1/dq| at the record's mean knee angle [m/rad]."""
    from ..plant.linkage import geometry, rod_from_angle

    g = geometry(scenario.kinematics)
    _, J, _ = rod_from_angle(np.array([float(np.mean(q))]), g.d5, g.d6, g.d7, g.q_offset)
    return abs(float(J[0])) or 1.0


def replay_scenario(scenario, record: Record):
    """``scenario`` replaying ``record`` with the open-loop controller: its command as
    ``input.kind = "table"`` every sample period (the record's), the run as long as the
    record, the rod and the chambers starting where the record does (where measured),
    at rest, without the scenario's disturbance (the wearer's and the task's, which a
    rig's test does not have: a closed-loop scenario is the model as it stands); the plant step fixed (an automatic one chosen here, once); one logged row
    per sample. Validated as any run (:class:`~hydroknee.scenario.ScenarioError`)."""
    from ..scenario import Scenario, apply_overrides
    from ..sim.simulate import resolve_step
    from ..validation import validate

    T = record.period
    over = {"controller.open_loop": True, "controller.kind": "backstepping",
            "controller.backstepping.output_feedback": False, "controller.backstepping.disturbance_observer": False,
            "controller.backstepping.barrier": False, "controller.deadband_inverse": False,
            "controller.sample_period": T, "input.kind": "table",
            "input.file": record.path, "input.time_column": record.time_column,
            "input.value_column": record.channels["u"].column, "input.table_start": 0.0,
            "simulation.duration": len(record.t) * T, "initial.rod_velocity": 0.0,
            "disturbance.scale": 0.0, **start_overrides(record, 0)}
    cfg = apply_overrides(scenario, over)
    validate(cfg if isinstance(cfg, Scenario) else Scenario(**dict(cfg)))
    if cfg.simulation.dt == "auto":
        cfg = resolve_step(cfg)[0]
    return apply_overrides(cfg, {"simulation.log_every":
                                 max(1, int(round(T / cfg.simulation.dt)))})


def start_overrides(record: Record, i: int) -> dict:
    """The initial state at sample ``i`` from the measured channels: the rod position
    (``x1``), the chamber pressures (``Pb``, ``Ps``, not below 0)."""
    over = {}
    if "x1" in record.y:
        over["initial.rod_position"] = float(record.y["x1"][i])
    for n, key in (("Pb", "initial.pressure_b"), ("Ps", "initial.pressure_s")):
        if n in record.y:
            over[key] = max(0.0, float(record.y[n][i]))
    return over


def velocity_at(record: Record, i: int, half: int = 5) -> float:
    """The rod velocity at sample ``i`` [m/s]: the slope of a quadratic fitted to the
    measured ``x1`` over ``half`` samples either side (0 without ``x1``)."""
    if "x1" not in record.y:
        return 0.0
    lo, hi = max(0, i - half), min(len(record.t), i + half + 1)
    tt = record.t[lo:hi] - record.t[i]
    c = np.polyfit(tt, record.y["x1"][lo:hi], 2 if hi - lo > 3 else 1)
    return float(c[-2])


def nrmse_fit(y, yhat) -> float:
    """The NRMSE fit of system identification tools [%]: ``100 (1 - |y - yhat| /
    |y - mean(y)|)`` (100: a perfect fit; 0: no better than the mean)."""
    y, yhat = np.asarray(y, float), np.asarray(yhat, float)
    den = float(np.linalg.norm(y - np.mean(y)))
    return 100.0 * (1.0 - float(np.linalg.norm(y - yhat)) / den) if den > 0 else math.nan


def synthetic_record(series: dict, path, *, position_resolution: float = 0.0,
                     position_noise: float = 0.0, pressure_noise: float = 0.0,
                     seed: int = 0) -> None:
    """Write a simulated run as a rig would have recorded it: ``t``, ``u`` and the
    measured ``x1`` (Gaussian noise of ``position_noise`` [m] RMS, then quantised to
    ``position_resolution`` [m]), ``Pb`` and ``Ps`` (Gaussian noise of
    ``pressure_noise`` [Pa] RMS), one row per logged sample of ``series`` but the last
    (the final state, logged after the last sample); seeded."""
    from ..sim.results import write_csv

    rng = np.random.default_rng(seed)
    n = len(series["t"]) - 1
    x1 = series["x1"][:n] + position_noise * rng.standard_normal(n)
    if position_resolution > 0:
        x1 = position_resolution * np.round(x1 / position_resolution)
    write_csv(path, {"t": series["t"][:n], "u": series["u"][:n], "x1": x1,
                     "Pb": series["Pb"][:n] + pressure_noise * rng.standard_normal(n),
                     "Ps": series["Ps"][:n] + pressure_noise * rng.standard_normal(n)})


__all__ = ["synthetic_record", "CHANNELS", "UNITS", "FALLBACK_FRACTION", "Channel", "parse_channel", "Record",
           "default_channels", "read_record", "sigmas", "replay_scenario",
           "start_overrides", "velocity_at", "nrmse_fit"]
