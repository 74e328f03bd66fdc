"""The design of an identification experiment (``hydroknee experiment``): a rig's input
file and the scenario that replays it, checked by simulating it first.

The signal is one of :data:`KINDS`, sampled at the rig's rate ``fs`` and held per
sample (the recorded command the open-loop controller replays, ``input.kind =
"table"``, :mod:`hydroknee.input_table`):

- ``chirp``: a logarithmic sweep ``A sin(2 pi f_lo D / ln r (r^(t/D) - 1))``, ``r =
  f_hi / f_lo``, whose instantaneous frequency rises from ``f_lo`` to ``f_hi`` over
  the duration ``D``, spending equal time per decade;
- ``multisine``: up to :data:`MULTISINE_LINES` sines on the record's frequency grid
  ``k / D`` spread log-evenly over the band, Schroeder phases (a low crest factor),
  scaled to the peak ``A``;
- ``prbs``: a maximum-length pseudo-random binary sequence of +-A whose bit lasts
  ``round(fs / (2.5 f_hi))`` samples (its spectrum is flat to about ``f_hi``);
- ``steps``: steps of alternating sign, magnitudes uniform in ``[A/2, A]``, each held
  a time uniform in ``[1/(2 f_hi), 1/(2 f_lo)]`` (seeded).

A valve drives the rod's velocity, so any signal with a net flow walks the rod to an
end stop. The signal is offset by :func:`~hydroknee.experiments.bode.zero_flow_offset`
(no mean flow through the valve's quasi-static model), then by up to
:data:`DRIFT_ITERATIONS` corrections from the simulated drift. The rod starts in the
middle of what it can travel, the disturbance is off. Before anything is written the
experiment is simulated on the scenario (validated as any run): an event (an end stop,
the reach) refuses it, and :func:`margins` says where it comes near a limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..params import Config
from ..scenario import apply_overrides

#: The signals of ``hydroknee experiment``.
KINDS = ("chirp", "multisine", "prbs", "steps")
#: Most sines of a multisine [-].
MULTISINE_LINES = 40
#: Corrections of the offset from the simulated drift [-].
DRIFT_ITERATIONS = 3
#: A limit is "near" within this fraction of its range [-].
NEAR = 0.1
#: The input file and the scenario file an experiment writes.
INPUT_FILE, SCENARIO_NAME = "input.csv", "experiment.toml"


def signal(kind: str, amplitude: float, band: tuple[float, float], duration: float,
           rate: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The excitation's samples (module docstring), without its offset.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    amplitude : float
        Peak of the signal [V].
    band : (float, float)
        Lowest and highest frequency to excite [Hz].
    duration : float
        Length of the record [s].
    rate : float
        Sample rate of the rig [Hz].
    seed : int
        Seed of the steps' levels and dwell times.

    Returns
    -------
    (t, u)
        Sample times ``k / rate`` [s] and commands [V].
    """
    f_lo, f_hi = band
    n = int(round(duration * rate))
    t = np.arange(n) / rate
    if kind == "chirp":
        r = f_hi / f_lo
        phase = f_lo * duration / math.log(r) * (np.power(r, t / duration) - 1.0)
        return t, amplitude * np.sin(2.0 * np.pi * phase)
    if kind == "multisine":
        k_lo, k_hi = max(1, math.ceil(f_lo * duration)), math.floor(f_hi * duration)
        ks = np.unique(np.round(np.geomspace(k_lo, k_hi, MULTISINE_LINES)).astype(int))
        m = len(ks)
        phases = -np.pi * np.arange(m) * (np.arange(m) + 1) / m  # Schroeder
        u = np.sum(np.sin(2.0 * np.pi * np.outer(t, ks) / duration + phases), axis=1)
        return t, amplitude * u / np.max(np.abs(u))
    if kind == "prbs":
        from scipy.signal import max_len_seq

        bit = max(1, int(round(rate / (2.5 * f_hi))))
        bits = -(-n // bit)
        nbits = max(4, math.ceil(math.log2(bits + 1)))
        seq = max_len_seq(nbits, length=bits)[0]
        return t, amplitude * (2.0 * np.repeat(seq, bit)[:n] - 1.0)
    if kind == "steps":
        rng = np.random.default_rng(seed)
        u = np.empty(n)
        i, sign = 0, 1.0
        while i < n:
            hold = max(1, int(round(rate * rng.uniform(0.5 / f_hi, 0.5 / f_lo))))
            u[i:i + hold] = sign * amplitude * rng.uniform(0.5, 1.0)
            i += hold
            sign = -sign
        return t, u
    raise ValueError(f"unknown kind {kind!r}; expected one of {', '.join(KINDS)}")


def experiment_config(base: Config, input_file: str, duration: float, rate: float) -> Config:
    """``base`` as the experiment: the open-loop controller replaying ``input_file``
    every ``1 / rate`` s (``base``'s delay line kept, a property of the rig), the
    disturbance off, the rod at rest in the middle of what it can travel (chamber range
    and reach), one logged row per sample."""
    from ..plant.cylinder import stroke_limits
    from ..plant.linkage import geometry
    from ..sim.simulate import resolve_step

    pl = base.plant
    xmin, xmax = stroke_limits(pl.area_b, pl.area_s, pl.volume_b, pl.volume_s)
    r_lo, r_hi = geometry(base.kinematics).rod_range
    x0 = 0.5 * (max(xmin, r_lo) + min(xmax, r_hi))
    T = 1.0 / rate
    cfg = apply_overrides(base, {
        "controller.open_loop": True, "controller.backstepping.output_feedback": False,
        "controller.backstepping.disturbance_observer": False, "controller.backstepping.barrier": False,
        "controller.deadband_inverse": False, "controller.kind": "backstepping",
        "controller.sample_period": T, "disturbance.scale": 0.0,
        "initial.rod_position": x0, "initial.rod_velocity": 0.0,
        "input.kind": "table", "input.file": input_file, "input.time_column": "time",
        "input.value_column": "u", "input.table_start": 0.0,
        "simulation.duration": duration})
    dt = cfg.simulation.dt
    if dt == "auto":  # the plant's step at the rig's rate (the check needs no input file)
        dt = resolve_step(apply_overrides(cfg, {"input.kind": "constant"}))[0].simulation.dt
    return apply_overrides(cfg, {"simulation.log_every": max(1, int(round(T / dt)))})


def write_input(path, t, u) -> None:
    """The rig's input file: ``time`` [s] and ``u`` [V], every digit."""
    from ..input_table import forget

    with open(path, "w") as fh:
        fh.write("time,u\n")
        for ti, ui in zip(t, u):
            fh.write(f"{float(ti)!r},{float(ui)!r}\n")
    forget()


@dataclass(frozen=True)
class Design:
    """A designed and simulated experiment (:func:`design`).

    Attributes
    ----------
    config : Config
        The experiment (its ``input.file`` the staged input file).
    t, u : ndarray
        The input file's times [s] and commands [V].
    offset : float
        The offset added to the signal [V].
    run : RunResult
        The simulated experiment.
    margins : list of dict
        :func:`margins`.
    """

    config: Config
    t: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    offset: float
    run: object = field(repr=False)
    margins: list


def design(base: Config, kind: str, amplitude: float, band, duration: float, rate: float,
           input_path, seed: int = 0, offset: float | None = None,
           validate=None) -> Design:
    """Design the experiment and simulate it on ``base``, writing the input file to
    ``input_path`` (a staged file: the caller removes it when this raises).

    ``offset`` ``None``: the zero-flow offset, corrected from the simulated drift;
    otherwise as given. ``validate(config)`` checks the experiment before each run
    (default :func:`hydroknee.validation.validate`; it raises
    :class:`~hydroknee.scenario.ScenarioError`).

    Raises
    ------
    ScenarioError
        The experiment is not valid on the scenario.
    RuntimeError
        The simulated experiment stopped at an event (naming it, its time and what to
        change).
    """
    from ..scenario import Scenario
    from ..sim.simulate import simulate
    from ..validation import validate as validate_scenario
    from .bode import zero_flow_offset

    validate = validate or (lambda c: validate_scenario(
        c if isinstance(c, Scenario) else Scenario(**dict(c))))
    t, s = signal(kind, amplitude, band, duration, rate, seed)
    cfg = experiment_config(base, str(input_path), duration, rate)
    u0 = zero_flow_offset(cfg, s) if offset is None else float(offset)
    run = None
    for it in range(DRIFT_ITERATIONS + 1):
        write_input(input_path, t, s + u0)
        validate(cfg)
        run = simulate(cfg)
        if offset is not None or it == DRIFT_ITERATIONS:
            break
        x, span = run.series["x1"], float(run.series["t"][-1]) or 1.0
        drift = (x[-1] - x[0]) / span  # the mean rod speed [m/s]
        if not run.stopped_early and abs(drift) * duration < 0.02 * _travel(cfg):
            break
        du = 0.05 * amplitude
        slope = (_quasi_speed(cfg, s, u0 + du) - _quasi_speed(cfg, s, u0 - du)) / (2 * du)
        if not slope > 0:
            break
        u0 -= drift / slope
    if run.stopped_early:
        ev = run.metrics["event"]
        raise RuntimeError(
            f"the simulated experiment stopped at t = {ev['time']:.4g} s ({ev['type']}): "
            "lower --amplitude, raise the band's lower end, shorten --duration or set "
            "--offset")
    return Design(config=cfg, t=t, u=s + u0, offset=u0, run=run, margins=margins(cfg, run))


def _quasi_speed(cfg: Config, s, u0: float) -> float:
    """Mean quasi-static rod speed of ``u0 + s`` [m/s] (the model of
    :func:`~hydroknee.experiments.bode.zero_flow_offset`)."""
    from ..plant.servo_valve import linearised_flow_gains

    pl = cfg.plant
    kv_ext, kv_ret = (linearised_flow_gains(pl, 0.0) if pl.valve_model == "orifice"
                      else (pl.valve_gain, pl.valve_gain))
    u = u0 + np.asarray(s)
    if pl.command_limit > 0:
        u = np.clip(u, -pl.command_limit, pl.command_limit)
    return float(np.mean(kv_ext * np.maximum(u - pl.deadband_upper, 0.0) / pl.area_b
                         + kv_ret * np.minimum(u + pl.deadband_lower, 0.0) / pl.area_s))


def _limits(cfg: Config):
    """``(x_lo, x_hi)``: the rod's travel, chamber range and reach [m]."""
    from ..plant.cylinder import stroke_limits
    from ..plant.linkage import geometry

    pl = cfg.plant
    xmin, xmax = stroke_limits(pl.area_b, pl.area_s, pl.volume_b, pl.volume_s)
    r_lo, r_hi = geometry(cfg.kinematics).rod_range
    return max(xmin, r_lo), min(xmax, r_hi)


def _travel(cfg: Config) -> float:
    lo, hi = _limits(cfg)
    return hi - lo


def margins(cfg: Config, run) -> list[dict]:
    """Where the simulated experiment comes near a limit.

    Returns
    -------
    list of dict
        One per limit (``stroke``, ``pressure``, ``command``): ``limit`` (what it is),
        ``reached`` (the extreme the run reached), ``margin`` (the distance left as a
        fraction of the limit's range) and ``near`` (``margin < NEAR``).
    """
    from ..plant.servo_valve import relief_pressure

    s, pl = run.series, cfg.plant
    lo, hi = _limits(cfg)
    x_lo, x_hi = float(np.min(s["x1"])), float(np.max(s["x1"]))
    m_x = min(x_lo - lo, hi - x_hi) / (hi - lo)
    out = [dict(limit="stroke", what=f"rod travel ({lo * 1e3:.4g}, {hi * 1e3:.4g}) mm "
                f"(chamber range and the linkage's reach)",
                reached=f"{x_lo * 1e3:.4g} to {x_hi * 1e3:.4g} mm", margin=m_x)]
    p_lo = min(float(np.min(s["Pb"])), float(np.min(s["Ps"])))
    p_hi = max(float(np.max(s["Pb"])), float(np.max(s["Ps"])))
    floor = pl.min_pressure if pl.pressure_clamp else 0.0
    ceiling = relief_pressure(pl) if pl.pressure_clamp else (pl.supply_pressure or math.inf)
    span = (ceiling - floor) if math.isfinite(ceiling) else max(p_hi - floor, 1.0)
    m_p = min(p_lo - floor, ceiling - p_hi) / span
    out.append(dict(limit="pressure", what=f"chamber pressures ({floor / 1e6:.4g}, "
                    f"{ceiling / 1e6:.4g}) MPa (cavitation floor, relief or supply)",
                    reached=f"{p_lo / 1e6:.4g} to {p_hi / 1e6:.4g} MPa", margin=m_p))
    u_max = float(np.max(np.abs(s["u"])))
    if pl.command_limit > 0:
        m_u = 1.0 - u_max / pl.command_limit
        out.append(dict(limit="command", what=f"the valve's rated input +-{pl.command_limit:g} V"
                        " (plant.command_limit)", reached=f"|u| up to {u_max:.4g} V",
                        margin=m_u))
    else:
        out.append(dict(limit="command", what="no command limit (plant.command_limit = 0)",
                        reached=f"|u| up to {u_max:.4g} V", margin=math.inf))
    for m in out:
        m["near"] = bool(m["margin"] < NEAR)
    return out


def report_text(d: Design, kind: str, amplitude: float, band, duration: float,
                rate: float) -> str:
    """``report.md`` of an experiment: the signal and where the simulated run comes near
    a limit."""
    lines = [f"# Identification experiment: {kind}", "",
             f"{kind}, {amplitude:g} V peak around an offset of {d.offset:.4g} V, band "
             f"{band[0]:g}-{band[1]:g} Hz, {duration:g} s at {rate:g} Hz "
             f"({len(d.t)} samples in `{INPUT_FILE}`; `{SCENARIO_NAME}` replays it).", "",
             "Simulated on the scenario before it was written:", "",
             "| limit | range | reached | margin left | |", "|---|---|---|---|---|"]
    for m in d.margins:
        left = "-" if not math.isfinite(m["margin"]) else f"{100 * m['margin']:.3g} %"
        lines.append(f"| {m['limit']} | {m['what']} | {m['reached']} | {left} | "
                     f"{'**near**' if m['near'] else ''} |")
    return "\n".join(lines) + "\n"


def figure(d: Design):
    """The simulated experiment: command, rod position within its travel, pressures."""
    from .plotting import plt

    s = d.run.series
    fig, (a, b, c) = plt.subplots(3, 1, figsize=(7.5, 6.5), sharex=True, layout="constrained")
    a.plot(s["t"], s["u"], lw=0.6, color="black")
    a.set_ylabel("u [V]")
    b.plot(s["t"], s["x1"] * 1e3, lw=0.8, color="tab:blue")
    for x in _limits(d.config):
        b.axhline(x * 1e3, color="tab:red", ls="--", lw=0.8)
    b.set_ylabel("x1 [mm]")
    c.plot(s["t"], s["Pb"] / 1e6, lw=0.6, label="Pb")
    c.plot(s["t"], s["Ps"] / 1e6, lw=0.6, label="Ps")
    c.set_ylabel("pressure [MPa]")
    c.set_xlabel("t [s]")
    c.legend(fontsize=8)
    a.set_title("the experiment simulated on the scenario (dashed: the rod's travel)")
    return fig


def write_experiment(base, out, kind: str, amplitude: float, band, duration: float,
                     rate: float, *, seed: int = 0, offset: float | None = None,
                     force: bool = False, command: str = "experiment") -> Design:
    """Design the experiment, simulate it and write ``out/`` through the one result
    writer: :data:`INPUT_FILE`, :data:`SCENARIO_NAME` (its ``input.file`` the input file
    beside it), ``report.md``, ``experiment.png`` and ``provenance.json``. The design
    runs first, on an input file in a temporary directory, so nothing is written when
    it fails (:func:`design`'s exceptions)."""
    import hashlib
    import tempfile

    from .. import provenance as prov
    from ..outputs import jsonable
    from ..result import ExperimentResult, write_result
    from ..scenario import Scenario

    with tempfile.TemporaryDirectory(prefix="hydroknee-experiment-") as tmp:
        d = design(base, kind, amplitude, band, duration, rate, Path(tmp) / INPUT_FILE,
                   seed=seed, offset=offset)
        data = (Path(tmp) / INPUT_FILE).read_bytes()
        preset = getattr(base, "preset", "paper")
        sc = Scenario(**{**dict(apply_overrides(d.config, {"input.file": INPUT_FILE})),
                         "preset": preset,
                         "description": f"identification experiment: {kind} of "
                                        "hydroknee experiment"})
        result = ExperimentResult(
            command=command, scenario=Scenario(**{**dict(d.config), "preset": preset}),
            controllers=("open-loop",), rows={INPUT_FILE: data},
            report=report_text(d, kind, amplitude, band, duration, rate),
            figures={"experiment": lambda: figure(d)}, formats=("png",),
            scenario_file=SCENARIO_NAME, scenario_text=prov.scenario_text(
                sc, f"hydroknee experiment: the open-loop replay of {INPUT_FILE}"),
            provenance=jsonable(dict(
                kind=kind, amplitude=amplitude, band=list(band), duration=duration,
                rate=rate, seed=seed, offset=d.offset, margins=d.margins,
                input_table={"file": INPUT_FILE,  # beside the record
                             "sha256": hashlib.sha256(data).hexdigest()})),
            repeat=f"hydroknee simulate --scenario {SCENARIO_NAME} --out NEW.csv")
        write_result(result, out, force=force)
    return d


__all__ = ["KINDS", "MULTISINE_LINES", "DRIFT_ITERATIONS", "NEAR", "INPUT_FILE",
           "SCENARIO_NAME", "signal", "experiment_config", "write_input", "Design", "design",
           "margins", "report_text", "figure", "write_experiment"]
