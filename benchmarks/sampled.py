"""Sampled-data control: speed, time to a given accuracy, and the real-time step.

Measured in one run on this machine, as ratios where a target is a ratio:

1. steps per second of the default (the law sampled every step, logging every 100th
   step) on the ``retuned`` preset's state feedback, 3 s;
2. plant steps per second at 1 kHz control with the plant at dt = 1e-5 s (gains for
   1 kHz: k2 = 300, k3 = 500, kd = 50, others retuned; the retuned gains diverge there);
3. the marginal speed of ``hydroknee simulate`` (a 30 s run minus a 0.1 s run, as
   subprocesses) against a plain Python loop of the same equations (the same kernels
   run uncompiled, NUMBA_DISABLE_JIT=1);
4. 1 s of simulated time at 1 kHz control with the automatic plant step;
5. work-precision on the retuned loop sampled at 10 kHz, the random term held per
   sample period: wall time against the largest |x1 - x1_ref| at the sample times,
   x1_ref the same loop at dt = 6.25e-7 s (the default step / 16), for hydroknee at
   fixed steps and at "auto", and ``solve_ivp`` LSODA, RK45 and DOP853 between samples
   (:func:`hydroknee.sim.scipy_path.solve_ivp_sampled`, the kernel's own sampler and
   plant right-hand side);
6. the latency of one :meth:`hydroknee.realtime.Controller.step` from Python, and of
   :func:`hydroknee.realtime.step_kernel` called from numba-compiled code;
7. a profile: each piece of a step (the plant's right-hand side, the time-only inputs,
   the controller's sample, the metrics and state check, the RK4 arithmetic) timed in
   its own compiled loop, and its share of a 1 kHz and of a default step.

    python benchmarks/sampled.py [--write] [--smoke]

``--write`` replaces the "Sampled-data control" section of benchmarks/RESULTS.md and
writes docs/figures/sampled/work_precision.png.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _results import write_section  # noqa: E402  (the one writer of RESULTS.md)
ROOT = HERE.parent
SECTION = "## Sampled-data control"


def _cfg(**over):
    from hydroknee.presets import get
    from hydroknee.scenario import apply_overrides

    return apply_overrides(get("retuned"), over)


SLOW_GAINS = {"controller.backstepping.k2": 300.0, "controller.backstepping.k3": 500.0, "controller.backstepping.kd": 50.0}


def _best(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def steps_per_second(horizon, repeats):
    from hydroknee import simulate

    rows = {}
    cases = {
        "default (law every step, dt = 1e-5 s, log every 100)": _cfg(**{"simulation.duration": horizon}),
        "1 kHz control, plant dt = 1e-5 s": _cfg(**{"simulation.duration": horizon,
                                                   "controller.sample_period": 1e-3,
                                                   **SLOW_GAINS}),
        "continuous control (law at every RK4 stage)": _cfg(**{"simulation.duration": horizon,
                                                               "controller.sample_period": 0.0}),
        "default without logging": _cfg(**{"simulation.duration": horizon, "simulation.log_every": 10**9}),
    }
    for name, cfg in cases.items():
        simulate(cfg, "sf")  # compile or load
        t, r = _best(lambda: simulate(cfg, "sf"), repeats)
        rows[name] = (t, r.metrics["steps"], r.metrics["steps"] / t)
    return rows


def kernel_profile(n=400_000):
    """ns per call of each piece of a step, each in its own compiled loop over a state
    near the retuned run's: the plant's right-hand side (four per step), the time-only
    inputs (reference and disturbances at the step's end, disturbances at mid-step), the
    controller's sample (reference, measure, law, delay line), the metric accumulators,
    the state check, the RK4 stage arithmetic; and a chain of dependent multiply-adds,
    the machine's own speed."""
    import numba

    from hydroknee import layout as L
    from hydroknee.sim.closed_loop import (_accumulate, disturbances_at, exogenous,
                                           plant_rhs, sample_controller, state_status)
    from hydroknee.sim.integrators import rk4_combine, rk4_stage
    from hydroknee.sim.packing import initial_state, pack, sampler_state
    from hydroknee.params import with_controller

    cfg = with_controller(_cfg(), "sf")
    p = pack(cfg)
    X0 = initial_state(cfg)
    X0[L.XP], X0[L.VP], X0[L.PB], X0[L.PS] = -0.03, 0.05, 3e6, 7e6
    S0 = sampler_state(cfg)
    noise = np.zeros((n + 1, 3))

    @numba.njit
    def rhs(X, p, n):
        dX = np.empty(X.shape[0])
        s = 0.0
        for k in range(n):
            plant_rhs(X, 1.0 + k * 1e-12, 0.1, 0.2, p, dX)
            s += dX[L.PB]
        return s

    @numba.njit
    def inputs(p, n):
        s = 0.0
        for k in range(n):
            a, b = disturbances_at((k + 0.5) * 1e-5, p)
            c, d, e, f = exogenous((k + 1) * 1e-5, p)
            s += a + b + c + d + e + f
        return s

    @numba.njit
    def law(X, S, p, noise, n):
        s = 0.0
        for k in range(n):
            X[L.XP] = -0.03 + 1e-9 * (k % 7)
            sample_controller(k * 1e-5, X, S, p, noise)
            s += S[L.S_UCMD]
        return s

    @numba.njit
    def bookkeeping(X, p, n):
        acc = np.zeros(L.N_ACC)
        s = 0
        for k in range(n):
            X[L.XP] = -0.03 + 1e-9 * (k % 7)
            _accumulate(acc, k * 1e-5, 1e-4, 1.0, 1.0, X, p, 1.0, 0.01, 1e-5,
                        k % 10 == 0, 0.1)
            s += state_status(X, p, L.N_PLANT)
        return s + acc[0]

    @numba.njit
    def stages(X, n):
        m = L.N_PLANT
        k1 = np.full(m, 1e-3)
        Xs = np.empty(m)
        Y = X[:m].copy()
        for k in range(n):
            rk4_stage(Xs, Y, 5e-6, k1, m)
            rk4_stage(Xs, Y, 5e-6, Xs, m)
            rk4_stage(Xs, Y, 1e-5, Xs, m)
            rk4_combine(Y, 1e-12, k1, Xs, Xs, k1, m)
        return Y[0]

    @numba.njit
    def fma(n):
        s = 0.0
        for k in range(n):
            s = s * 0.999 + k * 1e-9
        return s

    cases = {
        "plant right-hand side (x4 per step)": lambda m: rhs(X0.copy(), p, m),
        "time-only inputs (end and mid-step)": lambda m: inputs(p, m),
        "controller sample (measure, law, delay)": lambda m: law(X0.copy(), S0.copy(), p,
                                                                 noise, m),
        "metrics and state check": lambda m: bookkeeping(X0.copy(), p, m),
        "RK4 stage arithmetic": lambda m: stages(X0.copy(), m),
        "one dependent multiply-add (machine speed)": lambda m: fma(m),
    }
    out = {}
    for name, fn in cases.items():
        fn(10)
        t, _ = _best(lambda: fn(n), 5)
        out[name] = t / n * 1e9
    return out


def marginal_simulate(short=0.1, long=30.0):
    """(marginal ns/step of the CLI, uncompiled ns/step, ratio)."""
    def cli(duration):
        args = ["simulate", "--preset", "retuned", "--controller", "sf", "--duration",
                str(duration), "--quiet"]
        code = "import sys; from hydroknee.cli import main; sys.argv[0] = 'hydroknee'; main()"
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code, *args], check=True, capture_output=True)
        return time.perf_counter() - t0

    cli(short)  # warm the cache
    t_short = min(cli(short) for _ in range(2))
    t_long = cli(long)
    steps = (long - short) / 1e-5
    marginal = (t_long - t_short) / steps * 1e9
    code = ("import time; from hydroknee import simulate; from hydroknee.presets import get; "
            "from hydroknee.scenario import apply_overrides; "
            "c = apply_overrides(get('retuned'), {'simulation.duration': 0.005}); simulate(c, 'sf'); "
            "t0 = time.perf_counter(); r = simulate(c, 'sf'); "
            "print((time.perf_counter() - t0) / r.metrics['steps'] * 1e9)")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True)
    python = float(out.stdout.strip().splitlines()[-1])
    return marginal, python, python / marginal


def auto_at_1khz(repeats):
    from hydroknee import simulate

    # the random term drawn once per sample: a period every candidate step divides
    cfg = _cfg(**{"simulation.duration": 1.0, "controller.sample_period": 1e-3, "simulation.dt": "auto",
                  "disturbance.random_period": 1e-3, **SLOW_GAINS})
    simulate(cfg, "sf")
    t, r = _best(lambda: simulate(cfg, "sf"), repeats)
    fixed = _cfg(**{"simulation.duration": 1.0, "controller.sample_period": 1e-3,
                    "simulation.dt": r.metrics["dt"], "disturbance.random_period": 1e-3,
                    **SLOW_GAINS})
    simulate(fixed, "sf")
    t_fixed, _ = _best(lambda: simulate(fixed, "sf"), repeats)
    return t, t_fixed, r.metrics["dt"], r.metrics["dt_check"]


def work_precision(horizon, smoke=False):
    """Rows (method, setting, wall time [s], max |x1 - x1_ref| [m])."""
    from hydroknee import simulate
    from hydroknee.sim.scipy_path import solve_ivp_sampled

    T = 1e-4

    def cfg(dt):
        n = round(T / dt) if dt != "auto" else 1
        return _cfg(**{"simulation.duration": horizon, "controller.sample_period": T,
                       "simulation.dt": dt, "simulation.log_every": n if dt != "auto" else 1,
                       "disturbance.random_period": T})

    ref_dt = 1e-5 / 16
    ref = _cfg(**{"simulation.duration": horizon, "controller.sample_period": T, "simulation.dt": ref_dt,
                  "simulation.log_every": round(T / ref_dt),
                  "disturbance.random_period": T})
    x_ref = simulate(ref, "sf").series["x1"]
    rows = []
    for dt in (1e-5, 2e-5, 5e-5):
        c = cfg(dt)
        simulate(c, "sf")
        t, r = _best(lambda: simulate(c, "sf"), 3)
        rows.append(("hydroknee RK4", f"dt = {dt:g} s", t, float(np.max(np.abs(
            r.series["x1"] - x_ref)))))
    # auto: the random term is held over one sample, as in the fixed-step runs
    c = _cfg(**{"simulation.duration": horizon, "controller.sample_period": T, "simulation.dt": "auto",
                "simulation.tolerance": 1e-6, "disturbance.random_period": T})
    simulate(c, "sf")
    t, r = _best(lambda: simulate(c, "sf"), 3)
    n = round(T / r.metrics["dt"])
    exact = _cfg(**{"simulation.duration": horizon, "controller.sample_period": T,
                    "simulation.dt": r.metrics["dt"], "simulation.log_every": n,
                    "disturbance.random_period": T})
    t_exact, r_exact = _best(lambda: simulate(exact, "sf"), 3)
    rows.append(("hydroknee RK4", f"auto (chose dt = {r.metrics['dt']:g} s, tolerance 1e-6 m; "
                 "time includes the check)", t,
                 float(np.max(np.abs(r_exact.series["x1"] - x_ref)))))
    ivp_cfg = cfg(1e-5)
    for method in ("LSODA", "RK45", "DOP853"):
        for rtol in ((1e-6,) if smoke else (1e-4, 1e-6, 1e-8)):
            t0 = time.perf_counter()
            run = solve_ivp_sampled(ivp_cfg, method=method, rtol=rtol)
            t = time.perf_counter() - t0
            err = float(np.max(np.abs(run.plant[:len(x_ref), 0] - x_ref[:len(run.t)])))
            rows.append((f"solve_ivp {method}", f"rtol = {rtol:g}", t, err))
    try:
        import control  # noqa: F401
    except ImportError:
        return rows
    for rtol in ((1e-6,) if smoke else (1e-6, 1e-8)):
        t, x1 = python_control_sampled(ivp_cfg, rtol)
        rows.append(("python-control", f"input_output_response RK45, rtol = {rtol:g}", t,
                     float(np.max(np.abs(x1 - x_ref[:len(x1)])))))
    return rows


def python_control_sampled(config, rtol):
    """python-control on the same sampled-data loop: the kernel's sampler at every
    sample (:func:`hydroknee.sim.closed_loop.sample_controller`), the plant system of
    :mod:`hydroknee.interop.python_control` simulated by ``input_output_response``
    between samples under the held command (the disturbances given at the ends of each
    sample period, linearly interpolated; the random term held per period). Returns
    ``(wall time [s], x1 at the samples)``."""
    import control as ct

    from hydroknee.disturbance import random_disturbance, random_samples, steps_per_draw
    from hydroknee.interop.python_control import plant_system
    from hydroknee.params import with_controller
    from hydroknee import layout as L
    from hydroknee.sim.closed_loop import disturbances_at, sample_controller
    from hydroknee.sim.packing import (initial_state, n_steps, pack, sample_steps,
                                       sampler_state)

    cfg = with_controller(config, "sf")
    plant = plant_system(cfg)
    n_plant = plant.nstates
    p = pack(cfg)
    X, S = initial_state(cfg), sampler_state(cfg)
    noise = np.zeros((1, 3))
    N, dt, steps = sample_steps(cfg), cfg.simulation.dt, n_steps(cfg)
    T = N * dt
    per_draw = steps_per_draw(cfg.disturbance, dt)
    rand = random_samples(cfg.disturbance, steps, per_draw, cfg.simulation.seed)
    x1 = [X[0]]
    t0 = time.perf_counter()
    for k in range(steps // N):
        tk = (k * N) * dt
        sample_controller(tk, X, S, p, noise)
        u = S[L.S_UVALVE]
        fr = random_disturbance(rand[(k * N) // per_draw],
                                p[L.DIST_SCALE], p[L.FD_RAND])
        ts = np.array([tk, tk + T])
        ends = [disturbances_at(t, p) for t in ts]
        U = np.array([[u, u], [ends[0][0] + fr, ends[1][0] + fr], [ends[0][1], ends[1][1]],
                      [0.0, 0.0]])  # no human torque
        r = ct.input_output_response(plant, ts, U, X[:n_plant], solve_ivp_method="RK45",
                                     solve_ivp_kwargs={"rtol": rtol})
        X[:n_plant] = r.states[:, -1]
        x1.append(X[0])
    return time.perf_counter() - t0, np.array(x1)


def controller_latency(n=20_000):
    import numba

    from hydroknee.realtime import Controller, step_kernel

    ctrl = Controller(_cfg(), "sf")
    meas = {"x1": -0.0375, "x2": 0.0, "Pb": 3e6, "Ps": 7e6}
    per = []
    for k in range(n):
        t0 = time.perf_counter_ns()
        ctrl.step(k * 1e-5, meas)
        per.append(time.perf_counter_ns() - t0)
    py = (statistics.median(per) / 1e3, float(np.percentile(per, 99)) / 1e3)
    ctrl.reset()
    X, S, p = ctrl.arrays()

    @numba.njit
    def calls(X, S, p, k0, m):
        u = 0.0
        for k in range(k0, k0 + m):
            st, u, z1 = step_kernel(k * 1e-5, -0.0375, 0.0, 3e6, 7e6, X, S, p)
        return u

    calls(X, S, p, 0, 10)
    batch = 100
    per = []
    for j in range(n // batch):
        t0 = time.perf_counter_ns()
        calls(X, S, p, j * batch, batch)
        per.append((time.perf_counter_ns() - t0) / batch)
    nb = (statistics.median(per) / 1e3, float(np.percentile(per, 99)) / 1e3)
    return py, nb


def figure(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    groups = {}
    for method, setting, t, err in rows:
        groups.setdefault(method, []).append((max(err, 1e-13), t, setting))
    for method, pts in groups.items():
        pts.sort()
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=method)
    ax.axvline(1e-6, color="grey", ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("max |x1 - x1_ref| at the sample times [m]")
    ax.set_ylabel("wall time [s]")
    ax.set_title("Work-precision: retuned state feedback sampled at 10 kHz")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150, metadata={"Software": None})
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--smoke", action="store_true", help="short horizons, to test the script")
    args = ap.parse_args(argv)
    horizon = 0.05 if args.smoke else 3.0
    reps = 1 if args.smoke else 3
    out = []
    say = out.append
    say(SECTION)
    say("")
    say(f"`python benchmarks/sampled.py` on {os.cpu_count()} cores, Python "
        f"{sys.version.split()[0]}, load average {os.getloadavg()[0]:.1f} at the start; "
        "`retuned` preset, state feedback unless said.")
    say("")
    say("| loop | wall time [s] | steps | steps/s |")
    say("|---|---|---|---|")
    sps = steps_per_second(horizon, reps)
    for name, (t, n, rate) in sps.items():
        say(f"| {name} | {t:.4g} | {n} | {rate:.3g} |")
    default = sps["default (law every step, dt = 1e-5 s, log every 100)"]
    khz = sps["1 kHz control, plant dt = 1e-5 s"]
    nolog = sps["default without logging"]
    prof = kernel_profile(20_000 if args.smoke else 400_000)
    ns = 1e9 / default[2]
    ns_khz = 1e9 / khz[2]
    ns_nolog = 1e9 / nolog[2]
    say("")
    say(f"Targets: default >= 5e6 steps/s: {default[2]:.3g} "
        f"({'met' if default[2] >= 5e6 else 'not met'}); 1 kHz control >= 1.2e7 plant "
        f"steps/s: {khz[2]:.3g} ({'met' if khz[2] >= 1.2e7 else 'not met'}).")
    say("")
    say("Profile: each piece of a step in its own compiled loop, in this run (ns per call; "
        "the 1 kHz loop runs the controller every 100th step, the default every step):")
    say("")
    say("| piece | ns per call | calls per 1 kHz step | share of it | calls per default step | share of it |")
    say("|---|---|---|---|---|---|")
    calls = {"plant right-hand side (x4 per step)": 4.0,
             "controller sample (measure, law, delay)": 0.01}
    ctrl_ns = prof["controller sample (measure, law, delay)"]
    for name, c in prof.items():
        if name.startswith("one dependent"):
            continue
        k = calls.get(name, 1.0)
        k_default = 1.0 if name.startswith("controller") else k
        say(f"| {name} | {c:.1f} | {k:g} | {c * k / ns_khz:.0%} | {k_default:g} | "
            f"{c * k_default / ns:.0%} |")
    known = sum(c * calls.get(n_, 1.0) for n_, c in prof.items() if not n_.startswith("one"))
    known_default = known + ctrl_ns * (1.0 - 0.01)
    say(f"| the loop's own work (logging, branches, copies): the rest | | | "
        f"{(ns_khz - known) / ns_khz:.0%} | | {(ns - known_default) / ns:.0%} |")
    say("")
    say(f"One dependent multiply-add takes {prof['one dependent multiply-add (machine speed)']:.1f} "
        f"ns on this machine. Steps: {ns:.0f} ns (default), {ns_khz:.0f} ns (1 kHz), "
        f"{ns_nolog:.0f} ns (default without logging).")
    short, long = (0.01, 0.05) if args.smoke else (0.1, 30.0)
    marginal, python, ratio = marginal_simulate(short, long)
    say("")
    say(f"`hydroknee simulate`, marginal (a {long:g} s run minus a {short:g} s run): "
        f"{marginal:.0f} ns/step; the same kernels run as plain Python "
        f"(NUMBA_DISABLE_JIT=1): {python:.0f} ns/step; ratio {ratio:.0f}x (target >= 150x: "
        f"{'met' if ratio >= 150 else 'not met'}).")
    t_auto, t_fixed, dt_auto, check = auto_at_1khz(reps)
    say("")
    say(f"1 kHz control with the automatic plant step (gains for 1 kHz): 1 s of simulated "
        f"time in {t_auto * 1e3:.3g} ms, the step check included (target <= 2 ms: "
        f"{'met' if t_auto <= 2e-3 else 'not met'}); chose dt = {dt_auto:g} s after "
        f"{len(check['tried'])} candidate(s), estimate {check['error_estimate']:.2g} m. "
        f"The same run at that fixed step takes {t_fixed * 1e3:.3g} ms "
        f"({round(1.0 / dt_auto)} steps), so the check is "
        f"{(t_auto - t_fixed) / t_auto:.0%} of the time.")
    rows = work_precision(0.05 if args.smoke else 0.5, args.smoke)
    say("")
    say(f"Work-precision ({'0.05' if args.smoke else '0.5'} s, sampled at 10 kHz, random "
        "term held per sample; x1_ref at dt = 6.25e-7 s):")
    say("")
    say("| method | setting | wall time [s] | max abs x1 - x1_ref [m] |")
    say("|---|---|---|---|")
    for method, setting, t, err in rows:
        say(f"| {method} | {setting} | {t:.4g} | {err:.2e} |")
    good = [(t, m, s) for m, s, t, e in rows if e <= 1e-6]
    ours = [t for t, m, s in good if m.startswith("hydroknee") and "1e-05" in s]
    theirs = [t for t, m, s in good if m.startswith("solve_ivp")]
    say("")
    if ours and theirs:
        r = min(theirs) / ours[0]
        say(f"At max error <= 1e-6 m: hydroknee's default step (dt = 1e-5 s) "
            f"{ours[0]:.3g} s, the fastest solve_ivp {min(theirs):.3g} s: {r:.0f}x "
            f"(target >= 3x: {'met' if r >= 3 else 'not met'}). python-control has no "
            "sampled-data loop in one call: it is restarted at every sample, as solve_ivp here "
            "(next line).")
    pc = [t for t, m, s in good if m == "python-control"]
    if ours and pc:
        r = min(pc) / ours[0]
        say(f"python-control between samples, fastest at <= 1e-6 m: {min(pc):.3g} s, "
            f"{r:.0f}x hydroknee's default (target >= 30x: {'met' if r >= 30 else 'not met'}).")
    else:
        say("No solve_ivp setting reached max error <= 1e-6 m in this run.")
    (py_med, py_p99), (nb_med, nb_p99) = controller_latency(2000 if args.smoke else 20_000)
    say("")
    say(f"`Controller.step` latency: from Python median {py_med:.1f} us, p99 {py_p99:.1f} us; "
        f"`step_kernel` from numba-compiled code median {nb_med:.2f} us, p99 {nb_p99:.2f} us "
        "per call (batches of 100 calls).")
    text = "\n".join(out) + "\n"
    print(text)
    if args.write:
        figure(rows, ROOT / "docs" / "figures" / "sampled" / "work_precision.png")
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
