"""Results of a run: the logged time series, the metrics and the stopping event."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..control.registry import STATE_COLUMNS
from ..outputs import atomic_file
from ..params import Config
from ..plant.cylinder import chamber_pressure
from ..plant.linkage import angle_from_rod, geometry
from ..reference_table import knee_reference_series
from .. import layout as L
from .review import leg_metrics, review_metrics

#: Columns of a run's CSV, in order, with their SI units.
CSV_COLUMNS: dict[str, str] = {
    "t": "s", "q": "rad", "qd": "rad", "x1": "m", "x1d": "m", "z1": "m", "u": "V",
    "u_valve": "V",
    "x2": "m/s", "x2_hat": "m/s", "Pb": "Pa", "Ps": "Pa", "D_hat": "m/s^2",
    "W_norm": "-", "f_total": "m/s^2",
}
#: What each column is (the paper's symbol in brackets).
DESCRIPTIONS: dict[str, str] = {
    "t": "time", "q": "knee angle (q)", "qd": "desired knee angle (qd)",
    "x1": "rod position (x1)", "x1d": "desired rod position (x1d)",
    "z1": "tracking error x1 - x1d (z1)", "u": "controller's valve command (u)",
    "u_valve": "command at the valve, after the command limit",
    "x2": "rod velocity (x2)", "x2_hat": "velocity the controller uses (x2 or its estimate)",
    "Pb": "pressure of chamber b (Pb)", "Ps": "pressure of chamber s (Ps)",
    "D_hat": "disturbance estimate (D_hat)", "W_norm": "norm of the RBF weights (|W_hat|)",
    "f_total": "disturbance and interaction force per unit mass (fd + fe)",
}


@dataclass(frozen=True)
class RunResult:
    """One closed-loop run.

    Attributes
    ----------
    config : Config
        The resolved configuration that produced it.
    controller : str
        Controller name (``sf``, ``of``, ... or ``custom``).
    series : dict of str to ndarray, or None
        Logged time series, the keys of :data:`CSV_COLUMNS` (SI units); ``None`` for a
        batch run that did not keep them.
    metrics : dict
        Scalar metrics, see :func:`metrics_from`.
    final_state : ndarray
        Closed-loop state at the end (or at the stopping event).
    """

    config: Config
    controller: str
    series: dict[str, np.ndarray] | None
    metrics: dict
    final_state: np.ndarray = field(repr=False)

    @property
    def stopped_early(self) -> bool:
        """Whether an event stopped the run before its horizon."""
        return bool(self.metrics["stopped_early"])

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the time series as CSV (atomically: temporary file, then rename)."""
        return write_csv(path, self.series)

    def _logged(self) -> dict[str, np.ndarray]:
        if self.series is None:
            raise ValueError("this run kept no time series (a batch run with "
                             "keep_series=False)")
        return self.series

    def _attrs(self) -> dict:
        """What a table of the series carries besides the values (strings and numbers
        only, so that NetCDF can store them)."""
        event = self.metrics.get("event") or {}
        return {"controller": self.controller, "stopped_early": int(self.stopped_early),
                "event": event.get("type", ""),
                "simulated_time": float(self.metrics["simulated_time"]),
                "seed": int(self.config.simulation.seed)}

    def to_pandas(self):
        """The time series as a :class:`pandas.DataFrame` indexed by time ``t`` [s].

        Returns
        -------
        pandas.DataFrame
            One column per logged series (:data:`CSV_COLUMNS` but ``t``), the same
            values as :attr:`series`; ``attrs["units"]`` maps every column, and the
            index ``t``, to its SI unit, ``attrs["descriptions"]`` to what it is;
            ``attrs`` also holds ``controller``, ``seed``, ``stopped_early`` (0 or 1),
            ``event`` (its type, or empty) and ``simulated_time`` [s].
        """
        import pandas as pd

        series = self._logged()
        columns = [k for k in series if k != "t"]
        df = pd.DataFrame({k: np.asarray(series[k]) for k in columns},
                          index=pd.Index(np.asarray(series["t"]), name="t"))
        df.attrs.update(self._attrs())
        df.attrs["units"] = {k: column_unit(k) for k in ("t", *columns)}
        df.attrs["descriptions"] = {k: column_description(k) for k in ("t", *columns)}
        return df

    def to_xarray(self):
        """The time series as an :class:`xarray.Dataset` on the coordinate ``t`` [s].

        Returns
        -------
        xarray.Dataset
            One data variable per logged series, the same values as :attr:`series`,
            each with ``attrs["units"]`` (its SI unit, :data:`CSV_COLUMNS`) and
            ``attrs["long_name"]``; the coordinate ``t`` likewise; the Dataset's
            ``attrs`` hold ``controller``, ``seed``, ``stopped_early`` (0 or 1),
            ``event`` (its type, or empty) and ``simulated_time`` [s].
        """
        import xarray as xr

        series = self._logged()
        t = xr.Variable("t", np.asarray(series["t"]),
                        {"units": CSV_COLUMNS["t"], "long_name": DESCRIPTIONS["t"]})
        data = {k: ("t", np.asarray(v), {"units": column_unit(k),
                                         "long_name": column_description(k)})
                for k, v in series.items() if k != "t"}
        return xr.Dataset(data, coords={"t": t}, attrs=self._attrs())


def column_unit(name: str) -> str:
    """A column's SI unit: a shared column's (:data:`CSV_COLUMNS`), a built-in law's
    logged state's as its law declares it (``<kind>.<state>``,
    :data:`hydroknee.control.registry.STATE_COLUMNS`); ``""`` for a user law's
    ``state.<name>`` (its author's unit)."""
    if name in STATE_COLUMNS:
        return STATE_COLUMNS[name].unit
    return CSV_COLUMNS.get(name, "")


def column_description(name: str) -> str:
    """What a column is (a built-in law's logged state: as its law declares it); a user
    law's ``state.<name>`` is a value of its ``state()``."""
    if name in DESCRIPTIONS:
        return DESCRIPTIONS[name]
    if name in STATE_COLUMNS:
        return STATE_COLUMNS[name].description
    return f"the controller's state() value {name.partition('.')[2]!r}"


def run_columns(config: Config) -> list[str]:
    """The columns of a run of ``config``: :data:`CSV_COLUMNS`, then the running law's
    logged states (``<kind>.<state>``, :attr:`hydroknee.control.declaration.State.logged`;
    none for the open-loop controller)."""
    from .packing import logged_states

    kind = config.controller.kind
    return [*CSV_COLUMNS, *(f"{kind}.{x.name}" for x in logged_states(config))]


def series_from_log(log: np.ndarray, config: Config) -> dict[str, np.ndarray]:
    """Named series from the kernel's log array, with the knee angles added, and the
    running law's logged states from the log's columns after its channels
    (:func:`run_columns`; where the log has them)."""
    geom = geometry(config.kinematics)
    ref = config.reference
    col = {name: log[:, i].copy() for i, name in enumerate(L.LOG_CHANNELS)}
    t = col["t"]
    qd, _, _ = knee_reference_series(ref, t)
    q = angle_from_rod(col["x1"], geom.d5, geom.d6, geom.d7, geom.q_offset)
    col["q"] = np.asarray(q, dtype=float)
    col["qd"] = np.asarray(qd, dtype=float)
    out = {name: col[name] for name in CSV_COLUMNS}
    states = run_columns(config)[len(CSV_COLUMNS):]
    if log.shape[1] >= L.N_CHANNELS + len(states):
        out.update({name: log[:, L.N_CHANNELS + j].copy() for j, name in enumerate(states)})
    return out


def metrics_from(acc: np.ndarray, status: int, config: Config, X: np.ndarray) -> dict:
    """Scalar metrics of a run from the kernel's full-rate accumulators.

    Returns
    -------
    dict
        ``rms_z1``, ``max_abs_z1`` (whole run) and ``rms_z1_settled``,
        ``max_abs_z1_settled`` (after ``simulation.settle_time``) [m]; ``first_violation_time``,
        the first time ``|z1| >= kb`` [s] or ``None``; ``rms_u``, ``max_abs_u`` and
        ``max_abs_u_settled`` (after the settle time) [V] (the controller's command);
        ``min_pressure``, ``max_pressure`` [Pa] (the physical chamber
        pressures); ``saturation_time``, the time the valve's command exceeded
        ``plant.command_limit`` [s]; ``cavitation_time`` (``{"b": s, "s": s}``, the time
        each chamber spent at its cavitation floor), ``first_cavitation_time`` [s] or
        ``None``, and ``relief_time`` (the same at the relief pressure), all zero without
        the pressure clamp; the reviewer's metrics of :mod:`hydroknee.sim.review`
        (:func:`~hydroknee.sim.review.review_metrics`): ``chatter_velocity_rms`` [m/s]
        and ``chatter_peak_frequency`` [Hz] (``None`` without a settled window or when
        the step cannot resolve ``simulation.chatter_frequency``),
        ``reference_velocity_rms`` [m/s] (the reference's, over the settled window),
        ``limit_cycle`` (the chatter exceeds 0.1 times it), ``cavitation_episodes``
        (``{"b": n, "s": n}``), ``command_variation`` [V] (``None`` under continuous
        control), ``supply_energy`` [J] (``None`` on the paper's valve),
        ``mechanical_work_positive``, ``mechanical_work_negative`` [J] and
        ``efficiency`` [-] (``None`` without a positive supply energy); with the leg
        as the load (:func:`~hydroknee.sim.review.leg_metrics`) ``knee_speed_peak``
        [rad/s], ``knee_angle_min``, ``knee_angle_max`` [rad], ``knee_limits_exceeded``
        and, with a ``[human]`` table, ``interaction_torque_rms`` and
        ``interaction_torque_peak`` [N m];
        ``stopped_early``, ``event`` (``None`` or type, time and state at the event), ``simulated_time`` [s], ``steps`` and ``dt``, the plant step used
        [s] (chosen by :mod:`hydroknee.sim.step` for ``simulation.dt = "auto"``, whose
        check is then ``dt_check``).
    """
    n = acc[L.A_N]
    n_after = acc[L.A_N_AFTER]
    event = L.EVENTS[status]
    first = acc[L.A_FIRST_VIOLATION]
    if event == "barrier_violation" and first < 0:
        first = acc[L.A_EVENT_T]
    out = {
        "rms_z1": math.sqrt(acc[L.A_SUM_Z1SQ] / n) if n else None,
        "max_abs_z1": float(acc[L.A_MAX_Z1]) if n else None,
        "rms_z1_settled": math.sqrt(acc[L.A_SUM_Z1SQ_AFTER] / n_after) if n_after else None,
        "max_abs_z1_settled": float(acc[L.A_MAX_Z1_AFTER]) if n_after else None,
        "first_violation_time": float(first) if first >= 0 else None,
        "rms_u": math.sqrt(acc[L.A_SUM_USQ] / n) if n else None,
        "max_abs_u": float(acc[L.A_MAX_U]) if n else None,
        "max_abs_u_settled": float(acc[L.A_MAX_U_AFTER]) if n_after else None,
        "min_pressure": float(acc[L.A_MIN_P]) if n else None,
        "max_pressure": float(acc[L.A_MAX_P]) if n else None,
        "saturation_time": float(acc[L.A_SAT_T]),
        "cavitation_time": {"b": float(acc[L.A_CAV_B]), "s": float(acc[L.A_CAV_S])},
        "first_cavitation_time": float(acc[L.A_FIRST_CAV]) if acc[L.A_FIRST_CAV] >= 0
        else None,
        "relief_time": {"b": float(acc[L.A_RELIEF_B]), "s": float(acc[L.A_RELIEF_S])},
        **review_metrics(acc, config),
        **leg_metrics(acc, config),
        "steps": int(n),
        "simulated_time": float(acc[L.A_EVENT_T]) if event is not None
        else float(n * config.simulation.dt),
        "settle_time": config.simulation.settle_time,
        "dt": config.simulation.dt,
        "kb": config.controller.kb,
        "stopped_early": event is not None,
        "event": None,
    }
    if event is not None:
        pb, ps = physical_pressures(X, config)
        out["event"] = {
            "type": event,
            "time": float(acc[L.A_EVENT_T]),
            "state": {
                "rod_position": float(X[L.XP]), "rod_velocity": float(X[L.VP]),
                "pressure_b": pb, "pressure_s": ps,
            },
        }
    return out


def metrics_before_start(config: Config, status: int = L.OK) -> tuple[dict, np.ndarray]:
    """The metrics of a run that has taken no step (:func:`metrics_from` of freshly
    initialised accumulators, with ``status``) and its initial state. For
    ``simulation.dt = "auto"``, not chosen yet, the sample period (or 1e-5 s) stands in;
    only the metrics' ``dt`` reads it."""
    from .closed_loop import init_accumulators
    from .packing import initial_state
    from .step import with_step

    if config.simulation.dt == "auto":
        config = with_step(config, config.controller.sample_period or 1e-5)
    acc = np.zeros(L.N_ACC)
    getattr(init_accumulators, "py_func", init_accumulators)(acc)
    X = initial_state(config)
    return metrics_from(acc, status, config, X), X


def physical_pressures(X: np.ndarray, config: Config) -> tuple[float, float]:
    """The physical chamber pressures ``(Pb, Ps)`` [Pa] of a state ``X``
    (:func:`~hydroknee.plant.cylinder.chamber_pressure`: the states themselves without
    the pressure clamp)."""
    from ..plant.servo_valve import relief_pressure

    pl = config.plant
    hi = relief_pressure(pl)
    return (float(chamber_pressure(X[L.PB], float(pl.pressure_clamp), pl.min_pressure, hi)),
            float(chamber_pressure(X[L.PS], float(pl.pressure_clamp), pl.min_pressure, hi)))


def write_csv(path: str | os.PathLike, series: dict[str, np.ndarray]) -> Path:
    """Write named equal-length series as CSV with a header, atomically.

    The data go to a temporary file in the target directory, which is renamed into
    place only when complete, so an interrupted write never leaves a truncated file.
    The directory must exist (:class:`~hydroknee.outputs.OutputPathError` otherwise).
    Numbers are written with 12 significant digits (``%.12g``); the same series give
    the same bytes.
    """
    path = Path(path)
    names = list(series)
    data = np.column_stack([np.asarray(series[k], dtype=float) for k in names])
    with atomic_file(path) as fh:
        fh.write(",".join(names) + "\n")
        np.savetxt(fh, data, fmt="%.12g", delimiter=",")
    return path


def read_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a CSV written by :func:`write_csv` into named series."""
    with open(path) as fh:
        names = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(names)}
