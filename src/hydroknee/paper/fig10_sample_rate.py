"""The study's sampled-data rows and Fig. 10: the constrained controllers of the
``retuned`` preset sampled at 10 kHz, 2 kHz and 1 kHz with one sample of delay (the
report's rows), and the settled error against the sample rate (the figure, which adds
20 kHz and 5 kHz and the study's own 100 kHz runs, sampled every step without delay).

These runs are not refused by validation: they show where the laws stop working. Each
row also gives validation's verdict on its sample period
(:func:`hydroknee.validation.check`), so a reader sees where the two agree.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from .. import presets as preset_module
from ..params import Config, with_controller
from ..scenario import apply_overrides
from ..sim.batch import simulate_many
from ..validation import check
from .claims import CONSTRAINED
from ..experiments.plotting import STYLE, save

#: Sample rates of the report's rows [Hz], with :data:`DELAY` samples of delay.
ROW_RATES = (10_000.0, 2_000.0, 1_000.0)
#: Sample rates of the figure [Hz].
FIGURE_RATES = (20_000.0, 10_000.0, 5_000.0, 2_000.0, 1_000.0)
#: Samples of delay of every row and point.
DELAY = 1


def rate_config(config: Config, rate: float, delay: int = DELAY) -> Config:
    """``config`` sampled at ``rate`` [Hz] with ``delay`` samples of delay."""
    return apply_overrides(config, {"controller.sample_period": 1.0 / rate,
                                    "controller.delay_samples": delay})


def verdict(config: Config, name: str) -> str:
    """Validation's word on a configuration for one controller: ``ok``, ``warning`` or
    ``refused``."""
    found = check(config, [name])
    if any(p.severity == "error" for p in found):
        return "refused"
    return "warning" if found else "ok"


def run_rates(seed: int, duration: float | None = None, rates=FIGURE_RATES,
              controllers=CONSTRAINED, progress=None) -> dict:
    """Simulate the ``retuned`` preset's controllers at each rate for ``duration`` [s]
    (default the preset's); ``{"name@rate": {"controller", "rate", "metrics",
    "validation"}}``, all runs in parallel."""
    base = preset_module.get("retuned")
    sim = {"seed": seed} if duration is None else {"seed": seed, "duration": duration}
    base = base.model_copy(update={"simulation": base.simulation.model_copy(update=sim)})
    jobs = [(name, rate) for rate in rates for name in controllers]
    configs = [with_controller(rate_config(base, rate), name) for name, rate in jobs]
    results = simulate_many(configs, [n for n, _ in jobs], keep_series=False, progress=progress)
    return {f"{name}@{rate:g}": {"controller": name, "rate": rate, "metrics": r.metrics,
                                 "validation": verdict(c, name)}
            for (name, rate), c, r in zip(jobs, configs, results)}


def points(rates: dict, study: dict) -> dict[str, list[tuple[float, dict]]]:
    """Per constrained controller, ``(sample rate [Hz], metrics)`` of its runs, sorted by
    rate: the rows of :func:`run_rates` and the study's own run (``study``, sampled every
    plant step without delay) where there is one."""
    out = {}
    for name in CONSTRAINED:
        pts = [(e["rate"], e["metrics"]) for e in rates.values() if e["controller"] == name]
        if name in study:
            pts.append((1.0 / study[name].config.controller.sample_period,
                        study[name].metrics))
        out[name] = sorted(pts, key=lambda p: p[0])
    return out


def make(rates: dict, study: dict, out_dir: Path, formats=("png", "pdf")) -> list[Path]:
    """Draw :func:`figure` and save it as ``fig10_sample_rate`` in ``formats``."""
    return save(figure(rates, study), out_dir, "fig10_sample_rate", formats)


def figure(rates: dict, study: dict):
    """Fig. 10: the settled RMS error against the sample rate, one line per controller
    (top), and how long each run lasted (bottom): a completed run at its horizon (o), a
    run stopped by an event at the event's time (x). Runs at one rate are drawn side by
    side (rates scaled by 0.955 ... 1.045 on the log axis)."""
    fig, (ax, life) = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True,
                                   height_ratios=(3, 2))
    horizon = None
    for i, (name, pts) in enumerate(points(rates, study).items()):
        colour, label = STYLE[name]
        ok = [(r, m["rms_z1_settled"] * 1e3) for r, m in pts if not m["stopped_early"]
              and m["rms_z1_settled"] is not None]
        if ok:
            ax.plot(*zip(*ok), "o-", color=colour, label=label)
        else:  # still in the legend: its runs are in the bottom panel
            ax.plot([], [], "o-", color=colour, label=label + " (no run completed)")
        shift = 1.0 + 0.03 * (i - 1.5)  # side by side at one rate (log axis)
        done = [(r * shift, m["simulated_time"]) for r, m in pts if not m["stopped_early"]]
        stopped = [(r * shift, m["event"]["time"]) for r, m in pts if m["stopped_early"]]
        if done:
            life.plot(*zip(*done), "o", color=colour, ms=6, mfc="none")
            horizon = max(horizon or 0.0, max(t for _, t in done))
        if stopped:
            life.plot(*zip(*stopped), "x", color=colour, ms=8, mew=1.8)
    ax.set_xscale("log")
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("RMS z1 after 1 s [mm]\n(completed runs)")
    ax.set_title("Fig. 10: settled error against the sample rate (retuned preset)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="center left", fontsize=8)
    life.set_yscale("log")
    life.set_ylabel("time reached [s]")
    life.set_xlabel("sample rate [Hz] (one sample of delay; the study's own runs: every "
                    "step, no delay)")
    life.grid(True, which="both", alpha=0.3)
    life.plot([], [], "o", color="black", mfc="none",
              label="completed" + (f" ({horizon:g} s)" if horizon else ""))
    life.plot([], [], "x", color="black", mew=1.8, label="stopped at an event, at its time")
    life.legend(loc="lower right", fontsize=8)
    fig.subplots_adjust(left=0.12, right=0.97, top=0.94, bottom=0.10, hspace=0.08)
    return fig


__all__ = ["ROW_RATES", "FIGURE_RATES", "DELAY", "run_rates", "points", "figure", "make",
           "rate_config", "verdict"]
