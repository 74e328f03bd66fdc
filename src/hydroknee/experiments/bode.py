"""The plant's frequency response from an open-loop chirp (``hydroknee bode``).

The open-loop controller (``controller.open_loop``) drives the valve with a linear chirp
``offset + amplitude sin(phase)`` from ``f0`` to ``f1`` (``[input]``), applied every
integration step; the rod velocity ``x2`` is the output (the rod position integrates it).
The estimate is the empirical transfer function of the whole record, smoothed over
log-spaced bands (:func:`estimate_response`)::

    H(f_k) = sum_band Y(f) U*(f) / sum_band |U(f)|^2,
    coherence(f_k) = |sum_band Y U*|^2 / (sum_band |U|^2 sum_band |Y|^2),

the H1 estimator with the band sums in place of segment averages: a sweep puts each
frequency's energy in a short part of the record, which segment averaging (Welch) would
mostly miss. ``U`` and ``Y`` are the FFTs of the detrended, Tukey-windowed command the
valve received (``u_valve``) and velocity.

The plant with the orifice valve is not linear: the spool overlap (the paper's deadband)
passes nothing below 1.5 V, and the valve extends faster than it retracts. The estimate
is then the response to this amplitude (a describing function), and the chirp's
``offset`` decides the operating point. :func:`centring_offset` picks the offset at which
the valve's quasi-static mean flow over a cycle is zero, so that the rod does not drift
out of its stroke during the sweep. The controller's own model of the plant, (3) with
its ``kv`` and the cylinder (1)-(2) linearised at the start, is drawn beside the
estimate (:func:`model_response`).
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..params import Config
from ..plant.servo_valve import linearised_flow_gains, model_valve_gain
from ..result import ExperimentResult, write_result
from ..scenario import Scenario, apply_overrides
from ..sim.results import RunResult, write_csv
from ..api import simulate
from ..fmt import sig

#: Defaults of :func:`chirp_config` (and of ``hydroknee bode``).
BODE_F0, BODE_F1 = 5.0, 300.0
BODE_AMPLITUDE = 6.0
BODE_DURATION = 2.0


def centring_offset(config: Config, amplitude: float) -> float:
    """The chirp offset [V] at which a slow sine of ``amplitude`` drives no mean flow
    (:func:`zero_flow_offset` of one period of the sine)."""
    theta = np.linspace(0.0, 2 * np.pi, 4001)[:-1]
    return zero_flow_offset(config, amplitude * np.sin(theta))


def zero_flow_offset(config: Config, signal) -> float:
    """The offset [V] that, added to ``signal`` [V], drives no mean flow.

    Quasi-statically the rod velocity follows the opening: extending at
    ``kv_ext E(u) / Ab`` and retracting at ``kv_ret E(u) / As`` (the orifice valve's
    linearised gains at no load, :func:`~hydroknee.plant.servo_valve.linearised_flow_gains`;
    for the paper's valve ``kv E(u)/Ab`` and ``kv E(u)/As`` of (3)). The offset solves
    ``mean over the signal of v(offset + signal) = 0`` (bisection); 0 when no offset
    in the signal's range does.
    """
    pl = config.plant
    if pl.valve_model == "orifice":
        kv_ext, kv_ret = linearised_flow_gains(pl, 0.0)
    else:
        kv_ext = kv_ret = pl.valve_gain
    signal = np.asarray(signal, dtype=float)

    def mean_speed(u0):
        u = u0 + signal
        if pl.command_limit > 0:
            u = np.clip(u, -pl.command_limit, pl.command_limit)
        up = np.maximum(u - pl.deadband_upper, 0.0)
        down = np.minimum(u + pl.deadband_lower, 0.0)
        return float(np.mean(kv_ext * up / pl.area_b + kv_ret * down / pl.area_s))

    amplitude = float(np.max(np.abs(signal))) if signal.size else 0.0
    lo, hi = -amplitude - pl.deadband_lower, amplitude + pl.deadband_upper
    if mean_speed(lo) * mean_speed(hi) > 0:
        return 0.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if mean_speed(lo) * mean_speed(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def chirp_config(base: Config, *, f0: float = BODE_F0, f1: float = BODE_F1,
                 amplitude: float = BODE_AMPLITUDE, offset: float | None = None,
                 duration: float = BODE_DURATION) -> Config:
    """``base`` as an open-loop chirp experiment: the input applied every step
    (``controller.sample_period = sim.dt``, no delay; an automatic ``dt`` is first chosen
    for ``base``'s own sampling, from the experiment's start), the disturbance off, the rod
    starting at the middle of the range it can travel, the series logged at least
    twenty times per period of ``f1``. ``offset`` ``None``: :func:`centring_offset`."""
    from ..plant.cylinder import stroke_limits
    from ..plant.linkage import geometry

    xmin, xmax = stroke_limits(base.plant.area_b, base.plant.area_s, base.plant.volume_b,
                               base.plant.volume_s)
    r_lo, r_hi = geometry(base.kinematics).rod_range
    x0 = 0.5 * (max(xmin, r_lo) + min(xmax, r_hi))
    if base.simulation.dt == "auto":
        # the step the automatic choice makes for base's sampling, from the experiment's
        # own start (a scenario starting near an end of the stroke would choose it for
        # chamber volumes the chirp never sees)
        from ..sim.simulate import resolve_step

        at_x0 = apply_overrides(base, {"initial.rod_position": x0,
                                       "initial.rod_velocity": 0.0})
        base = base.model_copy(update={"simulation": resolve_step(at_x0)[0].simulation})
    dt = base.simulation.dt
    log_every = max(1, int(1.0 / (20.0 * f1 * dt)))
    cfg = apply_overrides(base, {
        "controller.open_loop": True, "controller.backstepping.output_feedback": False,
        "controller.backstepping.disturbance_observer": False, "controller.backstepping.barrier": False,
        "controller.sample_period": dt, "controller.delay_samples": 0,
        "sensor.position_noise": 0.0, "sensor.pressure_noise": 0.0,
        "sensor.position_resolution": 0.0, "sensor.velocity": "exact",
        "disturbance.scale": 0.0, "initial.rod_position": x0, "initial.rod_velocity": 0.0,
        "input.kind": "chirp", "input.frequency": f0, "input.frequency_end": f1,
        "input.amplitude": amplitude, "input.start_time": 0.0, "input.offset": 0.0,
        "simulation.duration": duration, "simulation.log_every": log_every})
    u0 = centring_offset(cfg, amplitude) if offset is None else float(offset)
    return apply_overrides(cfg, {"input.offset": u0})


def estimate_response(t, u, y, f0: float, f1: float, points_per_decade: int = 20):
    """Empirical transfer function ``y / u`` on log-spaced bands between ``f0`` and
    ``f1`` [Hz] (see the module docstring).

    Returns
    -------
    tuple of ndarray
        ``(f [Hz], H (complex), coherence [-])``; bands without an FFT bin are left out.
    """
    from scipy.signal.windows import tukey

    t, u, y = (np.asarray(a, dtype=float) for a in (t, u, y))
    dt = float(np.median(np.diff(t)))
    w = tukey(t.size, 0.05)
    U = np.fft.rfft((u - u.mean()) * w)
    Y = np.fft.rfft((y - y.mean()) * w)
    f = np.fft.rfftfreq(t.size, dt)
    n = max(2, int(round(points_per_decade * math.log10(f1 / f0))) + 1)
    edges = np.geomspace(f0, f1, n + 1)
    fc, H, coh = [], [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (f >= lo) & (f < hi)
        if not np.any(sel):
            continue
        yu = np.sum(Y[sel] * np.conj(U[sel]))
        uu = np.sum(np.abs(U[sel]) ** 2)
        yy = np.sum(np.abs(Y[sel]) ** 2)
        fc.append(math.sqrt(lo * hi))
        H.append(yu / uu)
        coh.append(float(abs(yu) ** 2 / (uu * yy)) if uu * yy > 0 else 0.0)
    return np.array(fc), np.array(H), np.array(coh)


def model_response(config: Config, f) -> np.ndarray:
    """The controller's model of the plant, command [V] to rod velocity [m/s], at ``f``
    [Hz]: the spool's lag (none at ``spool_bandwidth = 0``) times (3) with the model's
    ``kv`` (extending branch) into (1)-(2) linearised at the initial rod position, no
    leakage::

        G(s) = kv beta (Ab / Vb' + As / (tau Vs')) / (m s^2 + c s + beta (Ab^2/Vb' + As^2/Vs'))

    With entrained air (``plant.air_fraction > 0``) each chamber's ``beta`` is its
    effective modulus at its initial pressure
    (:func:`hydroknee.analysis.rates.operating_moduli`). ``m`` is the mass the rod moves:
    ``plant.mass`` for the paper's load, and for the leg (``plant.load = "leg"``, where
    ``plant.mass`` is the rod's own) the leg's equivalent mass at the rod, ``J / r^2 +
    m_rod`` at the reference's mean angle (:func:`hydroknee.plant.leg.model_mass`).
    """
    from ..analysis.rates import operating_moduli
    from ..plant.leg import model_mass
    from ..reference_table import initial_rod_state

    pl = config.plant
    m = model_mass(config) if pl.load == "leg" else pl.mass
    x0 = initial_rod_state(config.initial, config.reference, config.kinematics)[0]
    Vb, Vs = pl.volume_b + pl.area_b * x0, pl.volume_s - pl.area_s * x0
    tau = pl.area_b / pl.area_s
    kv = model_valve_gain(config)
    s = 2j * np.pi * np.asarray(f, dtype=float)
    if pl.air_fraction == 0.0:
        b = pl.bulk_modulus
        G = kv * b * (pl.area_b / Vb + pl.area_s / (tau * Vs)) / (
            m * s ** 2 + pl.damping * s + b * (pl.area_b ** 2 / Vb + pl.area_s ** 2 / Vs))
    else:  # oil with air: each chamber's beta_e (F2) at its initial pressure
        bb, bs = operating_moduli(config)
        G = kv * (bb * pl.area_b / Vb + bs * pl.area_s / (tau * Vs)) / (
            m * s ** 2 + pl.damping * s
            + bb * pl.area_b ** 2 / Vb + bs * pl.area_s ** 2 / Vs)
    if pl.spool_bandwidth > 0:
        w = 2 * np.pi * pl.spool_bandwidth
        G = G * w * w / (s * s + 2 * pl.spool_damping * w * s + w * w)
    return G


@dataclass(frozen=True)
class BodeResult:
    """A chirp run and the frequency response estimated from it.

    Attributes
    ----------
    config : Config
        The chirp experiment's configuration (:func:`chirp_config`).
    run : RunResult
        The open-loop run.
    f, H, coherence : ndarray
        The estimate (:func:`estimate_response`) [Hz], [m/(s V)], [-].
    model : ndarray
        :func:`model_response` at ``f``.
    """

    config: Config
    run: RunResult = field(repr=False)
    f: np.ndarray = field(repr=False)
    H: np.ndarray = field(repr=False)
    coherence: np.ndarray = field(repr=False)
    model: np.ndarray = field(repr=False)


def run_bode(base: Config, *, f0: float = BODE_F0, f1: float = BODE_F1,
             amplitude: float = BODE_AMPLITUDE, offset: float | None = None,
             duration: float = BODE_DURATION,
             progress: Callable[[int, int], None] | None = None,
             validate: bool = True) -> BodeResult:
    """Run the chirp of :func:`chirp_config` on ``base`` and estimate the response.

    ``validate``: check the chirp experiment first (:func:`hydroknee.simulate`); ``False``
    when the caller has (``hydroknee bode``).

    Raises
    ------
    ScenarioError
        With ``validate``, if the chirp experiment is not valid.
    RuntimeError
        If an event stopped the chirp run (the rod reached a stop: lower the amplitude,
        shorten the sweep or set the offset).
    """
    cfg = chirp_config(base, f0=f0, f1=f1, amplitude=amplitude, offset=offset,
                       duration=duration)
    run = simulate(cfg, progress=progress, validate=validate)
    if run.stopped_early:
        ev = run.metrics["event"]
        raise RuntimeError(f"the chirp run stopped at t = {ev['time']:.4g} s ({ev['type']}); "
                           "lower input.amplitude, raise the start frequency or set the "
                           "offset")
    s = run.series
    f, H, coh = estimate_response(s["t"], s["u_valve"], s["x2"], f0, f1)
    return BodeResult(config=cfg, run=run, f=f, H=H, coherence=coh,
                      model=model_response(cfg, f))


def bode_figure(result: BodeResult, title: str | None = None):
    """Magnitude and phase of the estimate and of the controller's model, and the
    coherence."""
    from .plotting import plt

    fig, (ax_m, ax_p, ax_c) = plt.subplots(3, 1, figsize=(7.5, 7.5), sharex=True,
                                           layout="constrained", height_ratios=(3, 2, 1))
    f = result.f
    ax_m.loglog(f, np.abs(result.H), "o-", ms=3, color="tab:blue",
                label="estimate from the chirp (u_valve -> x2)")
    ax_m.loglog(f, np.abs(result.model), "--", color="black",
                label="the controller's model, (3) + (1)-(2) linearised")
    ax_m.set_ylabel("|x2 / u| [m/(s V)]")
    ax_m.legend(fontsize=8)
    ax_m.grid(alpha=0.3, which="both")
    ax_p.semilogx(f, np.degrees(np.unwrap(np.angle(result.H))), "o-", ms=3, color="tab:blue")
    ax_p.semilogx(f, np.degrees(np.unwrap(np.angle(result.model))), "--", color="black")
    ax_p.set_ylabel("phase [deg]")
    ax_p.grid(alpha=0.3, which="both")
    ax_c.semilogx(f, result.coherence, "o-", ms=3, color="tab:green")
    ax_c.set_ylim(0, 1.05)
    ax_c.set_ylabel("coherence")
    ax_c.set_xlabel("frequency [Hz]")
    ax_c.grid(alpha=0.3, which="both")
    inp = result.config.input
    ax_m.set_title(title or f"open-loop chirp {sig(inp.frequency)}-{sig(inp.frequency_end)} Hz, "
                   f"{sig(inp.amplitude)} V around {sig(inp.offset)} V")
    return fig


def response_csv(result: BodeResult) -> str:
    """``response.csv``: frequency, estimate and model (magnitude, phase), coherence."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["f_Hz", "magnitude_m_per_s_V", "phase_deg", "coherence",
                "model_magnitude_m_per_s_V", "model_phase_deg"])
    for fk, h, c, g in zip(result.f, result.H, result.coherence, result.model):
        w.writerow([f"{fk:.6g}", f"{abs(h):.6g}", f"{math.degrees(np.angle(h)):.6g}",
                    f"{c:.6g}", f"{abs(g):.6g}", f"{math.degrees(np.angle(g)):.6g}"])
    return buf.getvalue()


def bode_result(result: BodeResult, scenario: Scenario | None = None) -> ExperimentResult:
    """A Bode run as it is written: ``response.csv``, the chirp run's ``timeseries.csv``,
    ``bode.png``/``.pdf``, ``scenario.toml`` (the chirp experiment, so that ``hydroknee
    simulate --scenario`` repeats it; ``scenario`` gives the preset's name) and
    ``provenance.json``."""
    sc = Scenario(**{**dict(result.config),
                     "preset": scenario.preset if scenario else "paper",
                     "description": "open-loop chirp of hydroknee bode"})
    inp = result.config.input

    def series(path):
        write_csv(path, result.run.series)

    return ExperimentResult(
        command="bode", scenario=sc, controllers=("open-loop",),
        rows={"response.csv": response_csv(result), "timeseries.csv": series},
        figures={"bode": lambda: bode_figure(result)},
        scenario_note="hydroknee bode: the open-loop chirp experiment it ran",
        repeat="hydroknee simulate --scenario scenario.toml --out NEW_DIR",
        provenance={"f0": inp.frequency, "f1": inp.frequency_end,
                    "amplitude": inp.amplitude, "offset": inp.offset})


def write_bode(result: BodeResult, out: str | os.PathLike, *, force: bool = False,
               scenario: Scenario | None = None, html: bool = False) -> Path:
    """Write a Bode run's directory (:func:`bode_result`) and, with ``html``,
    ``report.html`` (:mod:`hydroknee.report_html`); staged and moved into place when
    complete (:func:`hydroknee.result.write_result`)."""
    return write_result(bode_result(result, scenario), out, force=force, html=html)


__all__ = ["BODE_F0", "BODE_F1", "BODE_AMPLITUDE", "BODE_DURATION", "BodeResult",
           "centring_offset", "zero_flow_offset", "chirp_config", "estimate_response",
           "model_response", "run_bode", "bode_figure", "response_csv", "bode_result",
           "write_bode"]
