"""``hydroknee batch``: many independent runs in parallel, one metrics row per run."""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path

import click

from .outputs import atomic_file

#: Metric columns of the batch table, in order.
METRIC_COLUMNS = ("rms_z1", "max_abs_z1", "rms_z1_settled", "max_abs_z1_settled",
                  "first_violation_time", "rms_u", "max_abs_u", "min_pressure",
                  "max_pressure", "stopped_early")


def parse_seeds(text: str) -> list[int]:
    """``"0-99"``, ``"1,2,5"`` or a mix (``"0-3,10"``) to a list of seeds >= 0."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        try:
            if sep:
                a, b = int(lo), int(hi)
                if b < a:
                    raise ValueError
                seeds += list(range(a, b + 1))
            else:
                seeds.append(int(part))
        except ValueError:
            raise click.BadParameter(
                f"{part!r}: expected a seed (integer >= 0) or a range A-B with A <= B",
                param_hint="--seeds") from None
    if not seeds:
        raise click.BadParameter("no seed given", param_hint="--seeds")
    return seeds


def parse_vary(items: tuple[str, ...]) -> list[dict[str, str]]:
    """``KEY=V1,V2`` options to the list of variations (their cartesian product)."""
    axes = []
    for item in items:
        key, sep, values = item.partition("=")
        vals = [v.strip() for v in values.split(",") if v.strip()]
        if not sep or not key.strip() or not vals:
            raise click.BadParameter(f"{item!r}: expected KEY=V1,V2,... e.g. "
                                     "plant.valve_gain=1e-6,3e-6", param_hint="--vary")
        axes.append([(key.strip(), v) for v in vals])
    return [dict(combo) for combo in itertools.product(*axes)] if axes else [{}]


def rows_of(runs, vary_keys) -> tuple[list[str], list[list]]:
    """Header and rows of the batch table."""
    header = ["index", "seed", *vary_keys, *METRIC_COLUMNS, "event", "event_time"]
    rows = []
    for r in runs:
        m = r.metrics
        ev = m["event"]
        rows.append([r.index, r.seed, *(r.overrides.get(k, "") for k in vary_keys),
                     *("" if m[c] is None else m[c] for c in METRIC_COLUMNS),
                     ev["type"] if ev else "", ev["time"] if ev else ""])
    return header, rows


def write_table(path: Path, header, rows) -> None:
    """Write the table as CSV, atomically (temporary file, then rename)."""
    with atomic_file(path) as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def write_provenance(table: Path, base, preset: str, controller: str, seeds, variations):
    """``NAME.scenario.toml`` (the base scenario) and ``NAME.provenance.json`` (version,
    controller, seeds, variations) beside the batch table ``NAME.csv``, each atomically:
    with them the batch can be repeated exactly."""
    from .runner import _json, provenance, scenario_text
    from .scenario import Scenario

    scenario = Scenario.from_config(base, preset=preset).with_controller(controller)
    stem = table.with_suffix("")
    note = ("hydroknee batch runs this scenario for every seed and variation listed in "
            f"{stem.name}.provenance.json")
    with atomic_file(Path(f"{stem}.scenario.toml")) as fh:
        fh.write(scenario_text(scenario, note))
    record = provenance(scenario, "batch", [controller], seeds=list(seeds),
                        variations=[dict(v) for v in variations], table=table.name)
    record["scenario"] = f"{stem.name}.scenario.toml"
    record["repeat"] = ("hydroknee.sim.batch.run_batch(hydroknee.scenario.load("
                        f"'{stem.name}.scenario.toml').config(), '{controller}', "
                        "seeds=<seeds>, variations=<variations>)")
    with atomic_file(Path(f"{stem}.provenance.json")) as fh:
        fh.write(_json(record))


def summary_of(runs) -> dict:
    """Counts, events and the distribution of the RMS errors over a batch [m]."""
    import numpy as np

    completed = [r for r in runs if not r.metrics["stopped_early"]]
    events: dict[str, int] = {}
    for r in runs:
        if r.metrics["event"]:
            events[r.metrics["event"]["type"]] = events.get(r.metrics["event"]["type"], 0) + 1
    out = {"runs": len(runs), "completed": len(completed), "events": events}
    for key in ("rms_z1", "rms_z1_settled", "max_abs_z1"):
        values = [r.metrics[key] for r in completed if r.metrics[key] is not None]
        if values:
            a = np.asarray(values)
            out[key] = {"min": float(a.min()), "median": float(np.median(a)),
                        "max": float(a.max())}
    return out


def make_command(resolve, input_error, progress_factory):
    """Build the click command; the shared pieces come from :mod:`hydroknee.cli`."""
    from .params import CONTROLLERS

    @click.command()
    @click.option("--controller", required=True, type=click.Choice(list(CONTROLLERS)),
                  help="which controller of the study")
    @click.option("--preset", default="paper", show_default=True,
                  help="named base configuration")
    @click.option("--seeds", default="0", show_default=True,
                  help="seeds, e.g. 0-99 or 1,2,5")
    @click.option("--vary", multiple=True, metavar="KEY=V1,V2,...",
                  help="values of a key to run; several --vary run their cartesian product")
    @click.option("--duration", type=float, default=None, help="simulated horizon [s]")
    @click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
                  help="override a key of the base configuration; repeatable")
    @click.option("--threads", type=click.IntRange(min=1), default=None,
                  help="worker threads (default: all cores)")
    @click.option("--out", "out_csv", type=click.Path(dir_okay=False), default=None,
                  help="write one metrics row per run to this CSV file")
    @click.option("--traces", "traces_dir", type=click.Path(file_okay=False), default=None,
                  help="also write each run's time series as DIR/run_<index>.csv")
    @click.option("--quiet", is_flag=True, help="no progress bar")
    def batch(controller, preset, seeds, vary, duration, overrides, threads, out_csv,
              traces_dir, quiet):
        """Run many simulations in parallel (seeds x variations); print a summary as JSON."""
        from .cli import parse_set
        from .sim.batch import run_batch
        from .sim.results import write_csv

        values = parse_set(overrides)
        if duration is not None:
            values["sim.duration"] = str(duration)
        base = resolve(preset, values)
        try:
            seed_list = parse_seeds(seeds)
        except click.BadParameter as exc:
            raise input_error(exc.format_message()) from None
        if any(s < 0 for s in seed_list):
            raise input_error("--seeds: seeds must be >= 0")
        try:
            variations = parse_vary(vary)
        except click.BadParameter as exc:
            raise input_error(exc.format_message()) from None
        for v in variations:  # validate every variation before running any
            resolve(preset, {**values, **v})
        bar = progress_factory(not quiet)
        try:
            runs = run_batch(base, controller, seeds=seed_list, variations=variations,
                             keep_series=traces_dir is not None, threads=threads,
                             progress=lambda d, n: bar("runs", d, n, "run"))
        finally:
            bar.close()
        vary_keys = list(variations[0])
        if out_csv:
            write_table(Path(out_csv), *rows_of(runs, vary_keys))
            write_provenance(Path(out_csv), base, preset, controller, seed_list, variations)
        if traces_dir:
            for r in runs:
                write_csv(Path(traces_dir) / f"run_{r.index:05d}.csv", r.series)
        click.echo(json.dumps(summary_of(runs), indent=2))

    return batch
