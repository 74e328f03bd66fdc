"""The report of a complete sweep: statistics, figures, markdown, and the commands that
re-create its runs.

Per controller and grid point (pooled over samples and seeds):

- ``P(|z1| >= kb)``: the share of runs in which ``|z1|`` reached ``kb`` at some step
  (``violated``, i.e. ``first_violation_time`` is defined; a barrier law stops there with
  the ``barrier_violation`` event, the other laws go on), with its 95 % Wilson score
  interval (:func:`wilson_interval`);
- quantiles of the settled RMS error (``rms_z1_settled``) over the runs that completed
  their horizon (the RMS over the whole run when the horizon is not longer than
  ``simulation.settle_time``);
- the share of runs per event (``none``: completed);
- what a reviewer reads of the completed runs (:mod:`hydroknee.sweep.review`): the
  chatter of the rod velocity and the runs in a limit cycle, the runs with cavitation
  and their episodes, the energy drawn from the supply.

Across each grid key (pooled over the other grid keys): the violation probability with
its intervals, and the error quantiles, as figures. For the random keys: Spearman's rank
correlation of each drawn value with the settled RMS error of the completed runs of each
controller, within each grid point and combined over the grid points by Fisher's z, with
a 95 % interval, ranked by its mean absolute value over the controllers (the sensitivity
ranking).
"""

from __future__ import annotations

import json
import math
import os
import shlex
from pathlib import Path

import numpy as np

from .. import provenance as prov
from ..outputs import check_writable
from ..stats import Z95, wilson_interval  # noqa: F401 - the report's interval
from .coords import python_value, selections
from .report_markdown import report_markdown
from .review import review_table
from .store import EVENT_CODES, open_dataset

#: Quantiles of the settled RMS error in the report.
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
#: The stored metrics of a notable run that the report records beside its command, for
#: comparison with what the command gives.
RECORDED_METRICS = ("rms_z1", "rms_z1_settled", "max_abs_z1", "max_abs_u", "steps",
                    "first_violation_time", "chatter_velocity_rms", "supply_energy")


def _dims(ds) -> list[str]:
    return ds.attrs["sweep_dimensions"].split()


def grid_keys(ds) -> list[str]:
    """The grid keys of a sweep Dataset (the dimensions between controller and
    sample/seed)."""
    return [d for d in _dims(ds) if d not in ("controller", "sample", "seed")]


def random_keys(ds) -> list[str]:
    """The random keys of a sweep Dataset (variables over ``sample``)."""
    return [v for v in ds.data_vars if ds[v].dims == ("sample",)]


def _pool_dims(ds, keep: list[str]) -> list[str]:
    return [d for d in _dims(ds) if d not in keep]


def _settled_name(ds) -> str:
    settled = ds["rms_z1_settled"].where(~ds["stopped_early"])
    return "rms_z1_settled" if bool(np.isfinite(settled.values).any()) else "rms_z1"


def violation_table(ds, keep: list[str] | None = None) -> list[dict]:
    """``P(|z1| >= kb)`` with 95 % Wilson intervals per combination of ``keep``
    (default: controller and every grid key), pooled over the other dimensions."""
    keep = ["controller", *grid_keys(ds)] if keep is None else keep
    pool = _pool_dims(ds, keep)
    out = []
    for sel in selections(ds, keep):
        part = ds.sel(sel)
        v = part["violated"].values
        n, k = int(v.size), int(v.sum())
        stopped = int(part["stopped_early"].values.sum())
        lo, hi = wilson_interval(k, n)
        out.append({**sel, "runs": n, "violations": k, "p": k / n if n else math.nan,
                    "wilson_low": lo, "wilson_high": hi, "stopped_early": stopped})
    del pool
    return out


def quantile_table(ds, keep: list[str] | None = None,
                   quantiles: tuple[float, ...] = QUANTILES) -> tuple[str, list[dict]]:
    """Quantiles of the settled RMS error [m] of the completed runs per combination of
    ``keep``. Returns the metric used and the rows."""
    keep = ["controller", *grid_keys(ds)] if keep is None else keep
    name = _settled_name(ds)
    out = []
    for sel in selections(ds, keep):
        part = ds.sel(sel)
        values = part[name].values[~part["stopped_early"].values]
        values = values[np.isfinite(values)]
        row = {**sel, "completed": int(values.size)}
        for q in quantiles:
            row[f"q{round(q * 100):02d}"] = float(np.quantile(values, q)) if values.size \
                else math.nan
        row["max"] = float(values.max()) if values.size else math.nan
        out.append(row)
    return name, out


def event_table(ds, keep: list[str] | None = None) -> list[dict]:
    """Share of runs per event (``none``: completed) per combination of ``keep``."""
    keep = ["controller", *grid_keys(ds)] if keep is None else keep
    names = {code: name for name, code in EVENT_CODES.items()}
    names[0] = "none"
    present = sorted({int(c) for c in np.unique(ds["event"].values)})
    out = []
    for sel in selections(ds, keep):
        codes = ds.sel(sel)["event"].values.ravel()
        row = {**sel, "runs": int(codes.size)}
        for c in present:
            row[names[c]] = float(np.mean(codes == c))
        out.append(row)
    return out


def sensitivity_table(ds) -> tuple[str, list[dict]]:
    """Spearman's rank correlation of each random key with the settled RMS error of
    the completed runs, per controller, ranked by the mean of ``|rho|``.

    With a grid, the correlation is taken within each grid point (where only the draws
    and the seeds vary) and the grid points are combined by Fisher's z: ``rho =
    tanh(sum w_i atanh(rho_i) / sum w_i)`` with ``w_i = n_i - 3``, and the 95 % interval
    ``tanh(z -+ 1.96 / sqrt(sum w_i))``. Without a grid this is Spearman's rho of all
    the controller's completed runs.

    Returns the metric used and one row per random key: ``key``, ``rank``,
    ``mean_abs_rho`` and per controller ``rho``, its interval and the number of runs.
    """
    from scipy.stats import spearmanr

    keys = random_keys(ds)
    name = _settled_name(ds)
    grid = grid_keys(ds)
    rows = []
    for key in keys:
        row = {"key": key, "controllers": {}}
        for c in ds["controller"].values:
            num = den = 0.0
            runs = 0
            for sel in selections(ds, grid):
                part = ds.sel({"controller": c, **sel})
                y = part[name]
                ok = (~part["stopped_early"] & np.isfinite(y)).values
                xv = part[key].broadcast_like(y).values[ok]
                yv = y.values[ok]
                if xv.size > 3 and np.ptp(xv) > 0 and np.ptp(yv) > 0:
                    r = float(spearmanr(xv, yv).statistic)
                    r = min(max(r, -0.999999999), 0.999999999)
                    num += (xv.size - 3) * math.atanh(r)
                    den += xv.size - 3
                    runs += int(xv.size)
            if den > 0:
                zbar, h = num / den, Z95 / math.sqrt(den)
                rho, lo, hi = math.tanh(zbar), math.tanh(zbar - h), math.tanh(zbar + h)
            else:
                rho = lo = hi = math.nan
            row["controllers"][str(c)] = {"rho": rho, "low": lo, "high": hi, "runs": runs}
        finite = [abs(v["rho"]) for v in row["controllers"].values() if math.isfinite(v["rho"])]
        row["mean_abs_rho"] = float(np.mean(finite)) if finite else math.nan
        rows.append(row)
    rows.sort(key=lambda r: -r["mean_abs_rho"] if math.isfinite(r["mean_abs_rho"]) else 1.0)
    for i, r in enumerate(rows):
        r["rank"] = i + 1
    return name, rows


# ---- re-creating a run ------------------------------------------------------------------

def _set_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def simulate_command(ds, index: dict, scenario_file: str | os.PathLike) -> str:
    """The ``hydroknee simulate`` command that re-creates one run of the sweep.

    Parameters
    ----------
    ds : Dataset
        The sweep.
    index : dict
        Dimension -> coordinate value of the run (every dimension).
    scenario_file : path
        The sweep's base scenario (the store's ``scenario`` attribute, which the report
        writes as ``scenario.toml``).
    """
    parts = ["hydroknee", "simulate", "--scenario", str(scenario_file),
             "--controller", str(index["controller"]), "--seed", str(int(index["seed"]))]
    for key in grid_keys(ds):
        parts += ["--set", f"{key}={_set_value(python_value(index[key]))}"]
    if "sample" in index:
        for key in random_keys(ds):
            value = python_value(ds[key].sel(sample=index["sample"]).values[()])
            parts += ["--set", f"{key}={_set_value(value)}"]
    return " ".join(shlex.quote(p) for p in parts)


def _index_of(ds, flat: int, dims: list[str], shape: tuple) -> dict:
    pos = np.unravel_index(flat, shape)
    return {d: python_value(ds[d].values[i]) for d, i in zip(dims, pos)}


def notable_runs(ds) -> list[tuple[str, dict]]:
    """Runs worth re-creating: per controller, the largest settled (or whole-run) RMS
    error among completed runs, and the earliest ``|z1| >= kb``."""
    dims = _dims(ds)
    name = _settled_name(ds)
    out = []
    for ci, c in enumerate(ds["controller"].values):
        part = ds.isel(controller=ci)
        sub_dims = [d for d in dims if d != "controller"]
        values = part[name].transpose(*sub_dims).values
        done = ~part["stopped_early"].transpose(*sub_dims).values & np.isfinite(values)
        if done.any():
            flat = int(np.nanargmax(np.where(done, values, -np.inf)))
            idx = {"controller": str(c), **_index_of(part, flat, sub_dims, values.shape)}
            out.append((f"{c}: largest {name} of a completed run "
                        f"({np.nanmax(np.where(done, values, np.nan)) * 1e3:.4g} mm)", idx))
        first = part["first_violation_time"].transpose(*sub_dims).values
        if np.isfinite(first).any():
            flat = int(np.nanargmin(first))
            idx = {"controller": str(c), **_index_of(part, flat, sub_dims, first.shape)}
            out.append((f"{c}: earliest |z1| >= kb (t = {np.nanmin(first):.4g} s)", idx))
    return out


# ---- figures ----------------------------------------------------------------------------

def _figure_names(ds) -> list[str]:
    """The files :func:`_figures` writes, in order."""
    return ([f"across_{key}.png" for key in grid_keys(ds)] or ["by_controller.png"]) + (
        ["sensitivity.png"] if random_keys(ds) else [])


def _figures(ds, folder: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    controllers = [str(c) for c in ds["controller"].values]
    metric, _ = quantile_table(ds, ["controller"])
    for key in grid_keys(ds) or [None]:
        keep = ["controller"] + ([key] if key else [])
        viol = violation_table(ds, keep)
        _, quant = quantile_table(ds, keep)
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
        for i, c in enumerate(controllers):
            rows = [r for r in viol if r["controller"] == c]
            qrows = [r for r in quant if r["controller"] == c]
            x = np.array([r[key] for r in rows], dtype=float) if key else np.array([i])
            p = np.array([r["p"] for r in rows])
            err = np.clip(np.array([[r["p"] - r["wilson_low"] for r in rows],
                                    [r["wilson_high"] - r["p"] for r in rows]]), 0, None)
            style = dict(marker="osD^vP*X"[i % 8], markersize=9 - 1.2 * (i % 4),
                         linestyle=("-", "--", ":", "-.")[i % 4] if key else "none")
            a1.errorbar(x, p, yerr=err, capsize=3, label=c, **style)
            med = np.array([r["q50"] for r in qrows]) * 1e3
            lo = np.array([r["q05"] for r in qrows]) * 1e3
            hi = np.array([r["q95"] for r in qrows]) * 1e3
            a2.errorbar(x, med, yerr=np.clip([med - lo, hi - med], 0, None), capsize=3,
                        label=c, **style)
        for ax in (a1, a2):
            if key:
                ax.set_xlabel(key)
                if np.all(np.asarray(ds[key].values, dtype=float) > 0) and \
                        float(ds[key].max() / ds[key].min()) > 20:
                    ax.set_xscale("log")
                    ax.set_xticks(np.asarray(ds[key].values, dtype=float),
                                  [f"{v:g}" for v in ds[key].values])
                    ax.xaxis.set_minor_formatter(NullFormatter())
                    ax.tick_params(axis="x", labelrotation=30)
            else:
                ax.set_xticks(range(len(controllers)), controllers)
            ax.grid(True, alpha=0.3)
        finite = np.array([r["q05"] for r in quant] + [r["q95"] for r in quant], dtype=float)
        finite = finite[np.isfinite(finite)]
        if finite.size and finite.min() > 0 and finite.max() / finite.min() > 50:
            a2.set_yscale("log")
        a1.set_ylabel("P(|z1| >= kb), 95 % Wilson interval")
        a1.set_ylim(-0.02, 1.02)
        a2.set_ylabel(f"{metric} [mm]: median, 5 % - 95 %")
        a1.legend(fontsize="small")
        fig.suptitle("across " + (key + " (pooled over the other grid keys)" if key
                                  else "controllers"), fontsize="medium")
        fig.tight_layout()
        name = f"across_{key}.png" if key else "by_controller.png"
        fig.savefig(folder / name, dpi=110)
        plt.close(fig)
        written.append(name)
    if random_keys(ds):
        _, sens = sensitivity_table(ds)
        fig, ax = plt.subplots(figsize=(8, 1.0 + 0.5 * len(sens) * max(1, len(controllers)) / 2))
        h = 0.8 / max(1, len(controllers))
        for i, c in enumerate(controllers):
            y = np.arange(len(sens)) + i * h
            rho = [r["controllers"][c]["rho"] for r in sens]
            lo = [r["controllers"][c]["rho"] - r["controllers"][c]["low"] for r in sens]
            hi = [r["controllers"][c]["high"] - r["controllers"][c]["rho"] for r in sens]
            ax.barh(y, rho, height=h, xerr=np.nan_to_num(np.clip([lo, hi], 0, None)), capsize=2,
                    label=c)
        ax.set_yticks(np.arange(len(sens)) + 0.4 - h / 2, [r["key"] for r in sens])
        ax.invert_yaxis()
        ax.axvline(0, color="k", lw=0.8)
        ax.set_xlim(-1, 1)
        ax.set_xlabel(f"Spearman rank correlation with {metric} (completed runs), 95 %")
        ax.legend(fontsize="small")
        ax.grid(True, axis="x", alpha=0.3)
        fig.tight_layout()
        fig.savefig(folder / "sensitivity.png", dpi=110)
        plt.close(fig)
        written.append("sensitivity.png")
    return written


# ---- writing ----------------------------------------------------------------------------

def _csv(rows: list[dict], path: Path) -> None:
    import csv

    if not rows:
        path.write_text("")
        return
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)


def summarize(ds, scenario_file: str | os.PathLike = "scenario.toml") -> dict:
    """Every table of the report (with the reviewer's, ``review``:
    :func:`hydroknee.sweep.review.review_table`), the headline and the commands of the
    notable runs, each with its stored :data:`RECORDED_METRICS`, as one record."""
    viol = violation_table(ds)
    metric, quant = quantile_table(ds)
    events = event_table(ds)
    sens_metric, sens = sensitivity_table(ds) if random_keys(ds) else (metric, [])
    by_controller = violation_table(ds, ["controller"])
    headline = [f"{r['controller']}: P(|z1| >= kb) = {r['violations']}/{r['runs']} = "
                f"{r['p']:.4g}, 95 % Wilson interval [{r['wilson_low']:.4g}, "
                f"{r['wilson_high']:.4g}] (pooled over every grid point)"
                for r in by_controller]
    commands = [{"what": what, "index": idx, "command": simulate_command(ds, idx, scenario_file),
                 "metrics": {m: python_value(ds[m].sel(idx).values[()]) for m in RECORDED_METRICS
                             if m in ds}}
                for what, idx in notable_runs(ds)]
    return {"runs": int(ds["violated"].size), "dimensions": _dims(ds),
            "sweep_sha256": ds.attrs.get("sweep_sha256"), "violation": viol,
            "violation_by_controller": by_controller, "quantile_metric": metric,
            "quantiles": quant, "events": events, "sensitivity_metric": sens_metric,
            "sensitivity": sens, "review": review_table(ds, ["controller", *grid_keys(ds)]),
            "headline": headline, "commands": commands}


def _clean(value):
    """``value`` with non-finite floats as ``None`` (valid JSON)."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_report(store: str | os.PathLike, out: str | os.PathLike, force: bool = False,
                 html: bool = False) -> dict:
    """Write the report of the complete sweep in ``store`` to the directory ``out``:
    ``report.md``, ``summary.json``, ``violation.csv``, ``quantiles.csv``,
    ``events.csv``, ``sensitivity.csv``, ``review.csv``, ``figures/*.png``,
    ``scenario.toml`` (the base scenario the commands use), ``provenance.json`` and, with
    ``html``, ``report.html`` (:mod:`hydroknee.report_html`); staged, then moved into
    place.

    Returns
    -------
    dict
        :func:`summarize`'s record.
    """
    from ..result import ExperimentResult, write_result
    from ..scenario import load

    out = Path(out)
    check_writable(out, force)
    ds = open_dataset(store).load()
    scenario_text = ds.attrs["scenario"]
    base = load(text=scenario_text)
    summary = summarize(ds, out / "scenario.toml")
    figures = _figure_names(ds)
    sensitivity = [{"rank": r["rank"], "key": r["key"], "mean_abs_rho": r["mean_abs_rho"],
                    **{f"rho_{c}": v["rho"] for c, v in r["controllers"].items()}}
                   for r in summary["sensitivity"]]
    result = ExperimentResult(
        command="sweep report", scenario=base,
        controllers=tuple(str(c) for c in ds["controller"].values),
        rows={"violation.csv": lambda p: _csv(summary["violation"], p),
              "quantiles.csv": lambda p: _csv(summary["quantiles"], p),
              "events.csv": lambda p: _csv(summary["events"], p),
              "sensitivity.csv": lambda p: _csv(sensitivity, p),
              "review.csv": lambda p: _csv(summary["review"], p)},
        # the figures as the store's report draws them (110 dpi), into figures/
        files={"figures": lambda p: _figures(ds, p)},
        metrics=_clean(summary), metrics_file="summary.json",
        report=report_markdown(ds, summary, figures, str(store)),
        scenario_text=scenario_text,  # the store's own record of its base scenario
        repeat=f"hydroknee sweep report {store} --out NEW_DIR",
        provenance={"store": str(store), "sweep_sha256": ds.attrs.get("sweep_sha256"),
                    "sweep_provenance": json.loads(ds.attrs["provenance"])})
    write_result(result, out, force=force, html=html)
    return summary


__all__ = ["wilson_interval", "violation_table", "quantile_table",
           "event_table", "sensitivity_table", "simulate_command", "notable_runs",
           "summarize", "write_report", "grid_keys", "random_keys", "Z95", "QUANTILES"]
