"""The result store of a sweep: an xarray Dataset in a Zarr (format 2) directory.

Layout of ``DIR.zarr``:

- dimensions ``controller``, each grid key, ``sample`` (with ``[random]``) and ``seed``,
  with their values as coordinates;
- one data variable per metric of a run (:func:`metric_schema`: every scalar of
  :func:`hydroknee.sim.results.metrics_from`, ``None`` stored as NaN; ``event`` as the
  kernel's status code with CF ``flag_values`` / ``flag_meanings``, its time as
  ``event_time``), plus ``violated`` (``|z1| >= kb`` was reached);
- one variable per random key over ``sample``: the drawn values;
- with ``traces = true``, ``series.NAME`` over the run dimensions and ``time``;
- attributes: the spec as written (``sweep_spec``), its canonical form and hash
  (``sweep_canonical``, ``sweep_sha256``), the base scenario, the layout it is written
  in (``scenario_schema_version``, :data:`hydroknee.scenario.SCHEMA_VERSION`) and its
  hashes, the hydroknee version and the provenance record, as text;
- the group ``sweep_state`` with the array ``chunk_complete`` (one byte per chunk, one
  file per chunk): the record of which chunks are complete.

Every metric array is chunked like the sweep (:attr:`SweepPlan.chunk_shape`), so a chunk
of runs is one file per array. A chunk is written array by array, and only then marked
complete in ``chunk_complete``; Zarr writes every file to a temporary name and renames it,
so a file is either whole or absent. A process killed at any moment therefore leaves
complete chunks (marked, every array written) and chunks that are not marked, which a
resumed sweep writes again from the start. The store itself is created in a staging
directory and renamed into place, so a store under its final name always has its whole
layout and its attributes.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from .. import provenance as prov
from ..outputs import OutputExistsError, check_writable, staged_directory
from ..params import Config
from ..scenario import SCHEMA_VERSION
from ..scenario.keys import field_doc, free_entry, key_field
from .. import layout as L
from .plan import SweepPlan

#: Zarr format of the store (format 2 has a stable encoding of text coordinates).
ZARR_FORMAT = 2
STATE_GROUP = "sweep_state"
COMPLETE = "chunk_complete"

#: Unit and meaning of the metrics of a run.
METRIC_DOCS = {
    "rms_z1": ("m", "RMS of the tracking error z1 over the run"),
    "max_abs_z1": ("m", "largest |z1| over the run"),
    "rms_z1_settled": ("m", "RMS of z1 after simulation.settle_time"),
    "max_abs_z1_settled": ("m", "largest |z1| after simulation.settle_time"),
    "first_violation_time": ("s", "first time |z1| >= kb (NaN: never)"),
    "rms_u": ("V", "RMS of the command u"),
    "max_abs_u": ("V", "largest |u|"),
    "min_pressure": ("Pa", "lowest chamber pressure"),
    "max_pressure": ("Pa", "highest chamber pressure"),
    "chatter_velocity_rms": ("m/s", "RMS of the rod velocity above "
                             "simulation.chatter_frequency after simulation.settle_time"),
    "chatter_peak_frequency": ("Hz", "zero-crossing frequency of that high-passed velocity"),
    "reference_velocity_rms": ("m/s", "RMS of the reference's rod velocity after "
                               "simulation.settle_time"),
    "limit_cycle": ("", "chatter_velocity_rms > 0.1 reference_velocity_rms"),
    "command_variation": ("V", "mean |u[k] - u[k-1]| per controller sample after "
                          "simulation.settle_time (NaN: continuous control)"),
    "supply_energy": ("J", "integral of (Psup - Ptank) Q_supply (NaN: the paper's valve)"),
    "mechanical_work_positive": ("J", "positive part of the integral of F x2"),
    "mechanical_work_negative": ("J", "negative part of the integral of F x2"),
    "efficiency": ("", "mechanical_work_positive / supply_energy"),
    "knee_speed_peak": ("rad/s", "largest knee speed (plant.load = leg)"),
    "knee_angle_min": ("rad", "smallest knee angle (plant.load = leg)"),
    "knee_angle_max": ("rad", "largest knee angle (plant.load = leg)"),
    "knee_limits_exceeded": ("", "the knee left its safe range or speed (plant.leg)"),
    "interaction_torque_rms": ("N m", "RMS of the human's knee torque ([human] table)"),
    "interaction_torque_peak": ("N m", "largest |human's knee torque| ([human] table)"),
    "steps": ("", "integration steps taken"),
    "simulated_time": ("s", "time simulated (up to the event, if any)"),
    "settle_time": ("s", "time after which the settled metrics accumulate"),
    "kb": ("m", "the error bound kb of the run"),
    "stopped_early": ("", "an event stopped the run"),
    "event_time": ("s", "time of the event (NaN: none)"),
    "violated": ("", "|z1| >= kb was reached (first_violation_time is defined)"),
}
#: Event name -> status code of the kernel (0: the run completed).
EVENT_CODES = {name: code for code, name in L.EVENTS.items() if name is not None}


@dataclass(frozen=True)
class Variable:
    """A per-run variable of the store: name, dtype, unit, meaning."""

    name: str
    dtype: str
    unit: str
    meaning: str


def metric_schema(config: Config) -> list[Variable]:
    """The per-run variables of the store, read off the metrics
    :func:`~hydroknee.sim.results.metrics_from` returns (without running anything):
    booleans stay booleans, integers int64, every other scalar float64 (``None`` is
    NaN); the ``event`` record gives ``event`` (status code) and ``event_time``; nested
    records of other metrics give one variable per number (``name.field``)."""
    from ..sim.results import metrics_before_start

    sample = metrics_before_start(config)[0]  # only the types are read
    out = []
    for name, value in sample.items():
        if name == "event":
            out.append(Variable("event", "int8", "", "event that stopped the run, as the "
                                "kernel's status code (flag_meanings)"))
            out.append(Variable("event_time", "float64", *METRIC_DOCS["event_time"]))
        elif isinstance(value, bool):
            out.append(Variable(name, "bool", *METRIC_DOCS.get(name, ("", name))))
        elif isinstance(value, int):
            out.append(Variable(name, "int64", *METRIC_DOCS.get(name, ("", name))))
        elif value is None or isinstance(value, float):
            out.append(Variable(name, "float64", *METRIC_DOCS.get(name, ("", name))))
        elif isinstance(value, dict):
            for sub, v in value.items():
                if v is None or isinstance(v, (int, float)) and not isinstance(v, bool):
                    out.append(Variable(f"{name}.{sub}", "float64", "", f"{name}: {sub}"))
    out.append(Variable("violated", "bool", *METRIC_DOCS["violated"]))
    return out


def metric_values(schema: list[Variable], metrics: dict) -> dict:
    """The values of one run for each variable of ``schema``."""
    out = {}
    for var in schema:
        if var.name == "event":
            ev = metrics.get("event")
            out["event"] = EVENT_CODES[ev["type"]] if ev else L.OK
        elif var.name == "event_time":
            ev = metrics.get("event")
            out["event_time"] = ev["time"] if ev else math.nan
        elif var.name == "violated":
            out["violated"] = metrics.get("first_violation_time") is not None
        elif "." in var.name:
            head, _, sub = var.name.partition(".")
            rec = metrics.get(head) or {}
            v = rec.get(sub) if isinstance(rec, dict) else None
            out[var.name] = math.nan if v is None else v
        else:
            v = metrics.get(var.name)
            out[var.name] = (math.nan if var.dtype == "float64" else 0) if v is None else v
    return out


def series_channels() -> list[str]:
    """The time-series channels a store with traces holds (``series.NAME``)."""
    from ..sim.results import CSV_COLUMNS

    return list(CSV_COLUMNS)


def trace_times(config: Config) -> np.ndarray:
    """Times of the logged rows of a complete run [s]: every ``log_every`` steps and the
    last step."""
    from ..sim.packing import n_steps

    n, every = n_steps(config), config.simulation.log_every
    rows = -(-n // every) + 1
    return np.minimum(np.arange(rows) * every, n) * config.simulation.dt


def _key_doc(key: str) -> tuple[str, str]:
    """A swept key's description and unit; an entry of a free table (a user's law's
    gain) has the units its law's author documents, which hydroknee does not know."""
    free = free_entry(key)
    if free is not None:
        table, entry = free
        return f"{entry}, an entry of {table} (the user's law's own)", ""
    text, unit = field_doc(*key_field(key))
    return text, unit


def template(plan: SweepPlan):
    """The store's Dataset before any run: coordinates, draws, attributes, and metric
    arrays that are not yet written (lazy, chunked like the sweep)."""
    import dask.array as da
    import xarray as xr

    spec = plan.spec
    cfg0 = plan.base_config(spec.controllers[0])
    coords = {}
    for dim, values in plan.coords().items():
        attrs = {}
        if dim in spec.grid:
            text, unit = _key_doc(dim)
            attrs = {"long_name": text, "units": unit, "role": "grid key"}
        elif dim == "seed":
            attrs = {"long_name": "seed of the random disturbance (simulation.seed)"}
        elif dim == "sample":
            attrs = {"long_name": "Monte Carlo draw"}
        elif dim == "controller":
            attrs = {"long_name": "controller (hydroknee.params.FEEDBACK_CONTROLLERS)"}
        coords[dim] = (dim, values, attrs)
    data = {}
    chunks = plan.chunk_shape
    for var in metric_schema(cfg0):
        fill = math.nan if var.dtype == "float64" else 0
        attrs = {"long_name": var.meaning, "units": var.unit}
        if var.name == "event":
            attrs.update(flag_values=list(range(len(L.EVENTS))),
                         flag_meanings=" ".join(L.EVENTS[c] or "none"
                                                for c in range(len(L.EVENTS))))
        data[var.name] = (plan.dims, da.full(plan.shape, fill, dtype=var.dtype, chunks=chunks),
                          attrs)
    for key, values in plan.samples.items():
        text, unit = _key_doc(key)
        data[key] = ("sample", values, {
            "long_name": text, "units": unit, "role": "random key",
            "distribution": json.dumps(spec.random.parameters[key].to_dict())})
    if spec.traces:
        times = trace_times(cfg0)
        coords["time"] = ("time", times, {"long_name": "time of a logged row of a complete "
                                          "run", "units": "s"})
        from ..sim.results import CSV_COLUMNS

        for ch in series_channels():
            data[f"series.{ch}"] = (plan.dims + ("time",),
                                    da.full(plan.shape + (times.size,), math.nan,
                                            chunks=chunks + (times.size,)),
                                    {"units": CSV_COLUMNS[ch], "long_name": f"logged {ch}"})
    by_controller = {c: spec.base.with_controller(c).sha256() for c in spec.controllers}
    record = prov.record(spec.base, "sweep", list(spec.controllers), scenario_file="attrs",
                         repeat=f"hydroknee sweep run {spec.source} --out DIR.zarr",
                         sweep_sha256=spec.sha256(), runs=plan.n_runs,
                         chunks=plan.n_chunks, scenario_sha256_by_controller=by_controller)
    attrs = {
        "title": "hydroknee sweep",
        "hydroknee_version": __version__,
        "sweep_spec": spec.text,
        "sweep_source": spec.source,
        "sweep_canonical": json.dumps(spec.canonical(), sort_keys=True),
        "sweep_sha256": spec.sha256(),
        "scenario": prov.scenario_text(spec.base, "the base scenario of the sweep: each run "
                                       "applies its controller, grid values, draws and seed"),
        "scenario_schema_version": SCHEMA_VERSION,
        "scenario_sha256": spec.base.sha256(),
        "scenario_sha256_by_controller": json.dumps(by_controller),
        "provenance": prov.to_json(record),
        "sweep_dimensions": " ".join(plan.dims),
        "chunk_shape": json.dumps(list(chunks)),
        "sweep_metrics": " ".join(v.name for v in metric_schema(cfg0)),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


class SweepStore:
    """An open result store (written by :func:`prepare`).

    Attributes
    ----------
    path : Path
    plan : SweepPlan
    """

    def __init__(self, path: Path, plan: SweepPlan):
        import zarr

        self.path = Path(path)
        self.plan = plan
        self.group = zarr.open_group(str(self.path), mode="r+", zarr_format=ZARR_FORMAT)
        self.schema = metric_schema(plan.base_config(plan.spec.controllers[0]))

    def completed(self) -> np.ndarray:
        """Boolean per chunk: recorded complete."""
        return np.asarray(self.group[f"{STATE_GROUP}/{COMPLETE}"][:]).astype(bool)

    def write(self, chunk: int, arrays: dict[str, np.ndarray]) -> None:
        """Write one chunk's arrays into its region, then mark it complete."""
        region = self.plan.region(chunk)
        for name, values in arrays.items():
            self.group[name][region] = values
        self.group[f"{STATE_GROUP}/{COMPLETE}"][chunk] = 1


def identity(path: str | os.PathLike) -> dict | None:
    """The ``sweep_canonical`` record of the store at ``path``, or ``None`` when it is
    not a sweep store."""
    import zarr

    try:
        group = zarr.open_group(str(path), mode="r", zarr_format=ZARR_FORMAT)
        return json.loads(group.attrs["sweep_canonical"])
    except Exception:  # not a Zarr group, or not a sweep's
        return None


def difference(old: dict, new: dict) -> list[str]:
    """Names of the parts in which two canonical spec records differ."""
    names = sorted(set(old) | set(new))
    return [n for n in names if old.get(n) != new.get(n)]


def prepare(path: str | os.PathLike, plan: SweepPlan, force: bool = False) -> tuple[SweepStore, bool]:
    """Open the store of ``plan`` at ``path`` to continue it, or create it.

    - No store there: create it (staged, then renamed into place).
    - A store of the same sweep (equal ``sweep_sha256``): continue it.
    - A store of another sweep, or anything else at ``path``: refused with
      :class:`~hydroknee.outputs.OutputExistsError` naming the differences, unless
      ``force``, which replaces it with a new store.

    Returns
    -------
    (SweepStore, bool)
        The store, and whether it was continued (``True``) or created.
    """
    path = Path(path)
    if path.exists() or path.is_symlink():
        old = identity(path)
        new = json.loads(json.dumps(plan.spec.canonical(), sort_keys=True))
        if old is not None and old == new:
            return SweepStore(path, plan), True
        if not force:
            if old is None:
                raise OutputExistsError(f"{path} exists and is not a sweep store; choose "
                                        "another --out or pass --force to replace it")
            raise OutputExistsError(
                f"{path} holds another sweep (it differs in: {', '.join(difference(old, new))}"
                f"; store {old.get('hydroknee_version')} / this spec {__version__}); choose "
                "another --out, re-run with the spec that wrote it, or pass --force to "
                "replace it")
    else:
        check_writable(path, force)
    create(path, plan, force=True)
    return SweepStore(path, plan), False


def create(path: str | os.PathLike, plan: SweepPlan, force: bool = False) -> Path:
    """Write the empty store of ``plan`` (staged directory, renamed into place)."""
    import zarr

    ds = template(plan)
    encoding = {name: {"chunks": ds[name].data.chunksize}
                for name in ds.data_vars if hasattr(ds[name].data, "chunksize")}
    with staged_directory(path, force) as stage:
        ds.to_zarr(str(stage), mode="w", compute=False, encoding=encoding,
                   consolidated=False, zarr_format=ZARR_FORMAT)
        group = zarr.open_group(str(stage), mode="r+", zarr_format=ZARR_FORMAT)
        state = group.create_group(STATE_GROUP)
        state.create_array(COMPLETE, shape=(plan.n_chunks,), chunks=(1,), dtype="uint8",
                           fill_value=0)
        state.attrs["meaning"] = ("1: every array of this chunk of runs is written "
                                  "(SweepPlan.region(chunk)); 0: not yet")
    return Path(path)


class IncompleteStoreError(ValueError):
    """A store whose sweep has not finished."""


def progress_of(path: str | os.PathLike) -> tuple[int, int]:
    """``(complete chunks, chunks)`` of the store at ``path``."""
    import zarr

    group = zarr.open_group(str(path), mode="r", zarr_format=ZARR_FORMAT)
    done = np.asarray(group[f"{STATE_GROUP}/{COMPLETE}"][:])
    return int(done.sum()), int(done.size)


def open_dataset(path: str | os.PathLike, require_complete: bool = True):
    """The sweep's Dataset, read from its store (lazily).

    Raises
    ------
    FileNotFoundError, ValueError
        ``path`` is not a sweep store.
    IncompleteStoreError
        With ``require_complete``, when chunks are missing.
    """
    import xarray as xr

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such sweep store")
    if identity(path) is None:
        raise ValueError(f"{path} is not a sweep store (no sweep_canonical attribute of a "
                         "Zarr group)")
    if require_complete:
        done, total = progress_of(path)
        if done < total:
            raise IncompleteStoreError(
                f"{path} is incomplete: {done} of {total} chunks are complete; resume it "
                f"with the command that wrote it (hydroknee sweep run SPEC --out {path})")
    return xr.open_zarr(str(path), consolidated=False, zarr_format=ZARR_FORMAT, chunks=None)


__all__ = ["metric_schema", "metric_values", "template", "prepare", "create", "SweepStore",
           "open_dataset", "identity", "progress_of", "IncompleteStoreError", "EVENT_CODES",
           "Variable", "trace_times", "series_channels", "ZARR_FORMAT"]
