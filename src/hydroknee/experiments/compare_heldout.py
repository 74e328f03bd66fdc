"""The held-out evaluation of the comparison: each controller, with its tuned gains, over
the Monte Carlo of the robustness study (docs/robustness.md), run by the sweep machinery.

For each plant and controller one sweep (:func:`heldout_spec`): the tuned preset as the
base, ``samples`` draws of the plant's uncertain keys, each uniform within +-20 % of the
preset's value and seeded with :data:`HELDOUT_RANDOM_SEED` (the draws do not depend on the
other keys, so every controller meets the same plants: the runs are paired), on the
held-out disturbance seeds. Every controller keeps the nominal model (equal knowledge):
the spec fixes the controller's model of the plant, ``controller.valve_gain``,
``mass``, ``bulk_modulus``, ``deadband_upper`` and ``deadband_lower``, at the nominal
plant's values (:data:`hydroknee.params.CONTROLLER_MODEL`), so every draw is a model error for every law:
the backstepping laws' m and beta_e, the deadband inverses' widths, the valve gain of
all. On the paper's plant the uncertain keys are the robustness study's (bulk
modulus, mass, valve gain, both deadband widths); on the physical-2026a plant the bulk modulus,
the mass, the rated flow, both deadband (overlap) widths and the Coulomb friction; on the
physical plant the liquid's modulus and its air, the rated flow, the null leakage, the Coulomb
friction and the leg's mass and inertia (the backstepping laws' model mass stays the
nominal leg's equivalent mass).

:func:`summarise` turns the stores into the numbers docs/comparison.md shows.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..outputs import atomic_file
from ..params import CONTROLLER_MODEL
from ..plant.servo_valve import model_valve_gain
from ..presets import get as get_preset
from ..sim.packing import controller_model
from ..stats import mean_interval, wilson_interval
from .compare import tuned_preset
from .entries import split_name

#: Seed of the Monte Carlo draws (the robustness study's).
HELDOUT_RANDOM_SEED = 2026
#: The uncertain keys of each plant, each uniform within +-20 %.
UNCERTAIN_KEYS: dict[str, tuple[str, ...]] = {
    "retuned": ("plant.bulk_modulus", "plant.mass", "plant.valve_gain",
                "plant.deadband_upper", "plant.deadband_lower"),
    "physical-2026a": ("plant.bulk_modulus", "plant.mass", "plant.rated_flow",
                 "plant.deadband_upper", "plant.deadband_lower", "plant.coulomb_friction"),
    # the sized, zero-lapped valve (no overlap to vary: its null leakage instead), the
    # fluid with its air, and the leg
    "physical": ("plant.bulk_modulus", "plant.air_fraction", "plant.rated_flow",
            "plant.null_leakage", "plant.coulomb_friction", "leg.mass", "leg.inertia"),
}


def heldout_spec(plant: str, controller: str, *, samples: int, seeds: str,
                 duration: float) -> str:
    """The sweep spec (TOML text) of one controller's held-out evaluation."""
    preset = tuned_preset(plant, controller)
    controller = split_name(controller)[0]
    nominal = get_preset(preset)
    kv = model_valve_gain(nominal)
    lines = [f"# held-out evaluation of {controller} on the {plant} plant "
             "(hydroknee.experiments.compare_heldout)",
             f'preset = "{preset}"',
             f'description = "{controller}, tuned gains, +-20 % uniform on '
             f'{", ".join(k.split(".")[1] for k in UNCERTAIN_KEYS[plant])}"',
             f'controllers = ["{controller}"]', f'seeds = "{seeds}"',
             f"duration = {float(duration)!r}", "",
             "[controller]  # the nominal model: every draw is a model error",
             f"valve_gain = {kv!r}"]
    model = controller_model(nominal)  # the nominal controller's, fixed for every draw
    lines += [f"{name} = {float(model[name])!r}" for name in CONTROLLER_MODEL]
    lines.append("")
    lines += ["[random]", f"samples = {int(samples)}", f"seed = {HELDOUT_RANDOM_SEED}"]
    lines += [f'"{k}" = {{ dist = "uniform", relative = 0.2 }}' for k in UNCERTAIN_KEYS[plant]]
    return "\n".join(lines) + "\n"


def run_heldout(plant: str, controllers: Sequence[str], out_dir: str | os.PathLike, *,
                samples: int = 100, seeds: str = "10-11", duration: float = 3.0,
                workers: int = 2, progress: Callable[[str], None] | None = None) -> dict:
    """Run the held-out sweeps of ``controllers`` on ``plant`` into ``out_dir`` (one
    ``<controller>.toml`` spec and ``<controller>.zarr`` store each, resumable; an entry
    ``NAME@PRESET`` runs NAME with PRESET's gains) and return :func:`summarise` of them."""
    from .. import sweep

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in controllers:
        text = heldout_spec(plant, name, samples=samples, seeds=seeds, duration=duration)
        with atomic_file(out / f"{name}.toml") as fh:  # complete or not at all
            fh.write(text)
        plan, _ = sweep.load(text=text)
        sweep.run(plan, out / f"{name}.zarr", scheduler="local", workers=workers)
        if progress is not None:
            progress(name)
    return summarise(plant, controllers, out)


def summarise(plant: str, controllers: Sequence[str], out_dir: str | os.PathLike) -> dict:
    """Per controller: runs, P(|z1| >= kb) with its Wilson interval, runs stopped by an
    event, the settled RMS error's mean (95 % Student interval over the runs) and its 5,
    50 and 95 % quantiles, the largest settled |z1| and |u|; and the paired ratio of the
    settled RMS to the first controller's, draw by draw (geometric mean with its 95 %
    interval, and the fraction of draws in which the controller's error is lower)."""
    from .. import sweep

    out = Path(out_dir)
    data = {}
    for name in controllers:
        ds = sweep.open_dataset(out / f"{name}.zarr").sel(controller=split_name(name)[0])
        rms = ds["rms_z1_settled"].values.ravel()
        stopped = ds["stopped_early"].values.ravel()
        data[name] = {
            "rms": np.where(stopped, np.nan, rms),
            "violated": ds["violated"].values.ravel(),
            "stopped": stopped,
            "max_settled": ds["max_abs_z1_settled"].values.ravel(),
            "max_u": ds["max_abs_u"].values.ravel(),
            "max_u_settled": ds["max_abs_u_settled"].values.ravel(),
        }
        spec = (out / f"{name}.toml").read_text()
    first = controllers[0]
    rows = []
    for name in controllers:
        d = data[name]
        n = int(d["rms"].size)
        k = int(d["violated"].sum())
        lo, hi = wilson_interval(k, n)
        ok = np.isfinite(d["rms"])
        row = {"controller": name, "preset": tuned_preset(plant, name), "runs": n,
               "violations": k, "p_violation": k / n, "p_low": lo, "p_high": hi,
               "stopped": int(d["stopped"].sum())}
        if ok.any():
            mean, mlo, mhi = mean_interval(d["rms"][ok])
            q5, q50, q95 = np.quantile(d["rms"][ok], [0.05, 0.5, 0.95])
            row.update(rms_mean=mean, rms_low=mlo, rms_high=mhi, rms_q05=float(q5),
                       rms_q50=float(q50), rms_q95=float(q95),
                       max_settled=float(np.nanmax(d["max_settled"][ok])),
                       max_u=float(np.nanmax(d["max_u"][ok])),
                       max_u_settled=float(np.nanmax(d["max_u_settled"][ok])))
        both = ok & np.isfinite(data[first]["rms"])
        if both.any():
            logs = np.log(d["rms"][both] / data[first]["rms"][both])
            m, llo, lhi = mean_interval(logs)
            row.update(ratio=math.exp(m), ratio_low=math.exp(llo), ratio_high=math.exp(lhi),
                       lower_than_first=float(np.mean(logs < 0.0)), paired_runs=int(both.sum()))
        rows.append(row)
    return {"plant": plant, "controllers": list(controllers), "spec_example": spec,
            "rows": rows}


def heldout_table(summary: dict) -> str:
    """The held-out table of docs/comparison.md (Markdown, lengths in mm) from a
    :func:`summarise` record."""
    from ..fmt import sig

    def mm(v):
        return "-" if v is None else sig(v * 1e3)

    first = summary["controllers"][0]
    lines = [f"| controller | gains (preset) | runs | P(\\|z1\\| >= kb) [95 % Wilson] | "
             f"stopped | settled RMS [mm], mean [95 % CI] | 5 / 50 / 95 % [mm] | ratio to "
             f"{first}, paired [95 % CI] | draws better than {first} | max settled "
             "\\|z1\\| [mm] | max \\|u\\| after 1 s [V] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary["rows"]:
        rms = "-" if "rms_mean" not in r else \
            f"{mm(r['rms_mean'])} [{mm(r['rms_low'])}, {mm(r['rms_high'])}]"
        qs = "-" if "rms_q50" not in r else \
            f"{mm(r['rms_q05'])} / {mm(r['rms_q50'])} / {mm(r['rms_q95'])}"
        ratio = "-" if "ratio" not in r else \
            f"{sig(r['ratio'])} [{sig(r['ratio_low'])}, {sig(r['ratio_high'])}]"
        better = "-" if "lower_than_first" not in r or r["controller"] == first else \
            f"{sig(100 * r['lower_than_first'])} %"
        lines.append(
            f"| {r['controller']} | {r['preset']} | {r['runs']} | {sig(r['p_violation'])} "
            f"[{sig(r['p_low'])}, {sig(r['p_high'])}] | {r['stopped']} | {rms} | {qs} | "
            f"{ratio} | {better} | {mm(r.get('max_settled'))} | "
            f"{'-' if r.get('max_u_settled') is None else sig(r['max_u_settled'])} |")
    return "\n".join(lines) + "\n"


def summary_table(summaries: Sequence[dict]) -> str:
    """The README's table: per controller, on each plant, the held-out settled RMS error
    (mean and its 95 % interval) and P(|z1| >= kb) (Markdown, mm)."""
    from ..fmt import sig

    names = list(dict.fromkeys(n for s in summaries for n in s["controllers"]))
    head = "| controller | " + " | ".join(
        f"{s['plant']}: settled RMS [mm] (95 % CI) | {s['plant']}: P(\\|z1\\| >= kb)"
        for s in summaries) + " |"
    lines = [head, "|---|" + "---|---|" * len(summaries)]
    for name in names:
        cells = []
        for s in summaries:
            r = next((x for x in s["rows"] if x["controller"] == name), None)
            if r is None or "rms_mean" not in r:
                cells += ["-", "-" if r is None else f"{sig(r['p_violation'])}"]
                continue
            cells.append(f"{sig(r['rms_mean'] * 1e3)} ({sig(r['rms_low'] * 1e3)}-"
                         f"{sig(r['rms_high'] * 1e3)})"
                         + (f", {r['stopped']} of {r['runs']} stopped" if r["stopped"] else ""))
            cells.append(f"{r['violations']}/{r['runs']}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
