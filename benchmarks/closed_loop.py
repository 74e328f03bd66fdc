"""Closed-loop simulation speed, side by side with the alternatives a user would pick.

Run ``python benchmarks/closed_loop.py`` (add ``--write`` to update
``benchmarks/RESULTS.md``; ``--smoke`` for a tiny horizon that only checks that every
path runs). Everything is measured in this one process run, on the ``retuned`` preset's
state-feedback loop (a loop whose valve opens: its command leaves the 1.5 V deadband
within the first milliseconds, so the trajectories compared are not those of a closed
valve) with the identical disturbance sequence:

- the compiled kernel with the control held over each step (the default) and with the
  control evaluated at every stage (continuous control: the ODE the adaptive solvers
  integrate, and the reference for the differences);
- the same kernels uncompiled (``NUMBA_DISABLE_JIT=1``, in a subprocess, on a shorter
  horizon, scaled);
- ``scipy.integrate.solve_ivp`` (RK45, DOP853) on the same right-hand side;
- python-control's ``input_output_response`` on the plant and the controller as I/O
  systems (``hydroknee.interop.python_control``), the disturbance as an input signal.

The random term is piecewise constant per integration step (seed 0) in the first
table and replaced by its mean in the second. The horizon is 0.5 s (5e4 steps of
1e-5 s). Each row gives the window over which its trajectory is compared with the
compiled continuous-control run and the largest ``|u|`` in that window (full rate).
The adaptive solvers crawl through the per-step jumps of the random term, so in the
first table they run a shorter window and their time is scaled to the horizon; in the
second they run the whole horizon.

It then measures how closely the fixed-step kernel agrees with ``solve_ivp``: with
continuous control on the smooth nominal loop (as ``tests/sim/test_scipy_path.py``),
and with the command held over each step (the default) against ``solve_ivp`` run on
the same held input (:func:`sampled_data_ivp`). Last, it reports compile, cache-load
and import times, the batch speed-up, and ``hydroknee reproduce`` wall time and peak
memory, cold and warm. No figure printed here is asserted by a test: the machines are
shared and noisy; ratios are measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
#: Heading of the section that ``kernel_history.py --write`` maintains in RESULTS.md.
HISTORY_HEADING = "## Kernel optimisation history"
PY = sys.executable
#: Preset of the closed-loop tables.
PRESET = "retuned"


def _median_time(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _config(horizon, random=True, hold=True):
    from hydroknee.presets import get
    from hydroknee.scenario import apply_overrides

    return apply_overrides(get(PRESET), {
        "simulation.duration": horizon, "controller.sample_period": 1e-5 if hold else 0.0,
        "disturbance.random": random,
        "controller.backstepping.output_feedback": False, "controller.backstepping.disturbance_observer": True,
        "controller.backstepping.barrier": True, "simulation.log_every": 100})


def _rand_per_step(config):
    from hydroknee.disturbance import random_samples, steps_per_draw
    from hydroknee.sim.packing import n_steps

    per_draw = steps_per_draw(config.disturbance, config.simulation.dt)
    return random_samples(config.disturbance, n_steps(config), per_draw, config.simulation.seed)


def run_compiled(config):
    from hydroknee import simulate

    r = simulate(config)
    return r.series["t"], r.series["x1"]


def max_abs_u(config):
    """Largest ``|u|`` of the compiled run of ``config`` (every step) [V]."""
    from hydroknee import simulate

    return simulate(config).metrics["max_abs_u"]


def run_solve_ivp(config, method, rtol, atol):
    """solve_ivp on closed_loop_rhs_at with the random sample of the current step."""
    from scipy.integrate import solve_ivp

    from hydroknee.disturbance import steps_per_draw
    from hydroknee.sim.closed_loop import closed_loop_rhs_at
    from hydroknee.sim.packing import initial_state, n_steps, pack

    p = pack(config)
    rand = _rand_per_step(config)
    dt = config.simulation.dt
    hold = steps_per_draw(config.disturbance, dt)
    n = n_steps(config)
    X0 = initial_state(config)
    dX = np.zeros_like(X0)

    def f(t, X):
        k = min(int(t / dt), n - 1) // hold
        closed_loop_rhs_at(t, X, rand[k], p, dX)
        return dX.copy()

    t_eval = np.arange(0, n + 1, config.simulation.log_every) * dt
    sol = solve_ivp(f, (0.0, n * dt), X0, method=method, t_eval=t_eval, rtol=rtol, atol=atol)
    return sol.t, sol.y[0]


def run_python_control(config):
    import control as ct

    from hydroknee.disturbance import disturbances, steps_per_draw
    from hydroknee.interop.python_control import closed_loop_system
    from hydroknee.sim.packing import n_steps

    sys_, x0 = closed_loop_system(config)
    n = n_steps(config)
    dt = config.simulation.dt
    T = np.arange(n + 1) * dt
    rand = _rand_per_step(config)
    idx = np.minimum(np.arange(n + 1), n - 1) // steps_per_draw(config.disturbance, dt)
    d = config.disturbance
    fd, fe = disturbances(T, rand[idx], d.scale, d.frequency, d.fd_sin, d.fd_cos, d.fd_random,
                          d.fd_const, d.fe_sin, d.fe_cos, d.fe_const)
    t_eval = T[::config.simulation.log_every]
    resp = ct.input_output_response(sys_, T, [fd, fe, 0.0 * T], x0, t_eval=t_eval,
                                    solve_ivp_kwargs=dict(rtol=1e-8, atol=1e-10))
    return resp.time, resp.outputs[0]


_UNCOMPILED = textwrap.dedent("""
    import json, sys, time
    sys.path.insert(0, {here!r})
    from closed_loop import _config, run_compiled
    cfg = _config({horizon!r}, random={random!r}, hold=False)
    t0 = time.perf_counter(); t, x1 = run_compiled(cfg); wall = time.perf_counter() - t0
    print(json.dumps({{"wall": wall, "x1": list(map(float, x1))}}))
""")


def run_uncompiled(horizon, random):
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    code = _UNCOMPILED.format(here=str(HERE), horizon=horizon, random=random)
    out = subprocess.run([PY, "-c", code], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def speed_table(horizon, short_horizon, slow_horizon, random, repeats, slow_repeats):
    """Rows of (name, wall [s] for the horizon, steps/s, ratio, max |dx1| [m],
    compared window [s], max |u| in that window [V]).

    The compiled paths run the whole ``horizon``; the adaptive solvers and
    python-control run ``slow_horizon`` and the uncompiled path ``short_horizon``, each
    timing scaled to the whole horizon and compared with the compiled continuous-control
    run of the same length.
    """
    dt = 1e-5
    n = round(horizon / dt)
    cfg_hold = _config(horizon, random, hold=True)
    cfg_cont = _config(horizon, random, hold=False)
    run_compiled(cfg_hold)  # compile / load outside the timing
    t_held, (_, x_held) = _median_time(lambda: run_compiled(cfg_hold), repeats)
    t_cont, (t_ref, x_ref) = _median_time(lambda: run_compiled(cfg_cont), repeats)
    u_full = max_abs_u(cfg_cont)
    table = [("compiled, law sampled every step (default)", t_held, n / t_held, 1.0,
              float(np.max(np.abs(x_held - x_ref))), horizon, u_full),
             ("compiled, continuous control", t_cont, n / t_cont, t_cont / t_held, 0.0,
              horizon, u_full)]
    m = round(slow_horizon / dt)
    cfg_slow = _config(slow_horizon, random, hold=False)
    t_slow_ref, x_slow_ref = run_compiled(cfg_slow)
    u_slow = max_abs_u(cfg_slow)
    slow = [(f"scipy solve_ivp {method} (rtol 1e-8, atol 1e-10)",
             lambda m_=method: run_solve_ivp(cfg_slow, m_, 1e-8, 1e-10))
            for method in ("RK45", "DOP853")]
    slow.append(("python-control input_output_response (RK45, rtol 1e-8)",
                 lambda: run_python_control(cfg_slow)))
    for name, fn in slow:
        wall, (ts, xs) = _median_time(fn, slow_repeats)
        wall *= n / m
        scaled = f", {m} steps scaled" if m != n else ""
        table.append((name + scaled, wall, n / wall, wall / t_held,
                      float(np.max(np.abs(np.interp(t_slow_ref, ts, xs) - x_slow_ref))),
                      slow_horizon, u_slow))
    k = round(short_horizon / dt)
    res = run_uncompiled(short_horizon, random)
    cfg_short = _config(short_horizon, random, hold=False)
    _, x_short = run_compiled(cfg_short)
    wall = res["wall"] * n / k
    table.append((f"uncompiled (NUMBA_DISABLE_JIT=1), {k} steps scaled", wall, n / wall,
                  wall / t_held, float(np.max(np.abs(np.array(res["x1"]) - x_short))),
                  short_horizon, max_abs_u(cfg_short)))
    return table


# ---- agreement of the fixed-step kernel with solve_ivp --------------------------------

def sampled_data_ivp(config, rtol=1e-12):
    """``solve_ivp`` (DOP853) on the sampled-data loop the kernel integrates: the kernel's
    own sampler at every sample, the plant between samples by DOP853 at ``rtol``
    (:func:`hydroknee.sim.scipy_path.solve_ivp_sampled`). Returns ``(t, x1)`` at every
    sample."""
    from hydroknee.sim.scipy_path import solve_ivp_sampled

    run = solve_ivp_sampled(config, method="DOP853", rtol=rtol)
    return run.t, run.plant[:, 0]


def _nominal(horizon, hold, x2_0=0.0):
    """The nominal state-feedback loop of the tests (``tests/conftest.py``): no deadband,
    disturbance or leakage, direction-aware gain, kv = 3e-6, k3 = 3000, kd = 50."""
    from hydroknee.presets import get
    from hydroknee.scenario import apply_overrides

    return apply_overrides(get("paper"), {
        "plant.valve_gain": 3e-6, "plant.deadband_upper": 0.0, "plant.deadband_lower": 0.0,
        "plant.internal_leakage": 0.0, "plant.external_leakage": 0.0,
        "disturbance.scale": 0.0, "controller.backstepping.direction_aware_gain": True,
        "controller.backstepping.k3": 3000.0, "controller.backstepping.kd": 50.0, "controller.backstepping.output_feedback": False,
        "controller.backstepping.disturbance_observer": True, "controller.backstepping.barrier": True,
        "initial.rod_velocity": x2_0, "controller.sample_period": 1e-5 if hold else 0.0,
        "simulation.duration": horizon,
        "simulation.log_every": 1})


def agreement_table(horizon):
    """Rows of (loop, control, reference, max |dx1| [m], max |u| [V]) over ``horizon``."""
    from hydroknee import simulate
    from hydroknee.scenario import apply_overrides
    from hydroknee.sim.scipy_path import solve_ivp_closed_loop

    rows = []
    cont = _nominal(horizon, hold=False)
    kernel = simulate(cont)
    ivp = solve_ivp_closed_loop(cont, method="DOP853", rtol=1e-10)
    rows.append(("nominal (smooth right-hand side), x2(0) = 0", "continuous",
                 "solve_ivp DOP853 (rtol 1e-10), same right-hand side",
                 float(np.max(np.abs(kernel.series["x1"] - ivp.series["x1"]))),
                 kernel.metrics["max_abs_u"]))
    held_cases = [("nominal, x2(0) = 0", _nominal(horizon, hold=True)),
                  ("nominal, x2(0) = -0.01 m/s", _nominal(horizon, hold=True, x2_0=-0.01)),
                  (f"`{PRESET}` (deadband, leakage, random term per step)",
                   apply_overrides(_config(horizon, random=True, hold=True),
                                   {"simulation.log_every": 1}))]
    for name, cfg in held_cases:
        kernel = simulate(cfg)
        _, x1 = sampled_data_ivp(cfg)
        rows.append((name, "sampled every step (default)",
                     "solve_ivp DOP853 (rtol 1e-12) between samples, same sampler",
                     float(np.max(np.abs(kernel.series["x1"] - x1))),
                     kernel.metrics["max_abs_u"]))
        cont = simulate(apply_overrides(cfg, {"controller.sample_period": 0.0}))
        rows.append((name, "sampled every step (default)",
                     "the same kernel with continuous control (the sampling's own effect)",
                     float(np.max(np.abs(kernel.series["x1"] - cont.series["x1"]))),
                     kernel.metrics["max_abs_u"]))
    return rows


def fmt_agreement(rows, horizon):
    lines = [f"| loop ({horizon:g} s, state feedback) | control | compared with | "
             "max abs x1 diff [m] | max abs u [V] |", "|---|---|---|---|---|"]
    for loop, control, ref, diff, u in rows:
        lines.append(f"| {loop} | {control} | {ref} | {diff:.2e} | {u:.3g} |")
    return "\n".join(lines)


def _subprocess_time(code, env=None):
    t0 = time.perf_counter()
    out = subprocess.run([PY, "-c", code], env=env, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, out.stdout


def compile_times():
    cache = tempfile.mkdtemp(prefix="hk-numba-cache-")
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    code = textwrap.dedent("""
        import time; t0 = time.perf_counter()
        import hydroknee; t1 = time.perf_counter()
        from hydroknee.presets import get
        from hydroknee.scenario import apply_overrides
        cfg = apply_overrides(get('paper'), {'simulation.duration': 0.001})
        hydroknee.simulate(cfg, 'sf'); t2 = time.perf_counter()
        print(t1 - t0, t2 - t1)
    """)
    _, cold = _subprocess_time(code, env)
    _, warm = _subprocess_time(code, env)
    imp, cold_run = map(float, cold.split())
    _, warm_run = map(float, warm.split())
    return {"import [s]": imp, "first run, cold cache (compile) [s]": cold_run,
            "first run, warm cache (load) [s]": warm_run}


def reproduce_figures(smoke):
    """Wall time and peak RSS of ``hydroknee reproduce`` cold and warm (subprocesses)."""
    cache = tempfile.mkdtemp(prefix="hk-numba-cache-")
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    extra = ["--set", "simulation.duration=0.02", "--no-compare"] if smoke else []
    code = textwrap.dedent("""
        import resource, sys, time, json
        from click.testing import CliRunner
        t0 = time.perf_counter()
        from hydroknee.cli import main
        import hydroknee.paper.study as study
        sims = []
        orig = study.simulate_many
        def timed(*a, **k):
            t = time.perf_counter(); r = orig(*a, **k); sims.append(time.perf_counter() - t); return r
        study.simulate_many = timed
        args = sys.argv[1:]
        res = CliRunner().invoke(main, args)
        assert res.exit_code == 0, res.output
        wall = time.perf_counter() - t0
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(json.dumps({"wall": wall, "all_sims": sum(sims), "peak_mb": peak}))
    """)
    out = {}
    for label in ("cold cache", "warm cache"):
        d = tempfile.mkdtemp(prefix="hk-repro-")
        args = ["reproduce", "--out", f"{d}/out", "--quiet"] + extra
        r = subprocess.run([PY, "-c", code, *args], env=env, capture_output=True, text=True,
                           check=True)
        out[label] = json.loads(r.stdout.strip().splitlines()[-1])
    return out


def study_speed(horizon, repeats):
    """Wall time of the six study simulations of the paper preset (warm, in process)."""
    from hydroknee.paper.study import run_study
    from hydroknee.presets import get
    from hydroknee.scenario import apply_overrides

    cfg = apply_overrides(get("paper"), {"simulation.duration": horizon})
    run_study(cfg)
    res = {}
    for preset in ("paper", "retuned"):
        cfg = apply_overrides(get(preset), {"simulation.duration": horizon})
        res[preset] = _median_time(lambda c=cfg: run_study(c), repeats)[0]
    return res


def batch_speed(n_runs, horizon):
    from hydroknee.presets import get
    from hydroknee.scenario import apply_overrides
    from hydroknee.sim.batch import run_batch

    base = apply_overrides(get("retuned"), {"simulation.duration": horizon})
    run_batch(base, "sf", seeds=range(2), threads=1)  # compile
    res = {}
    for threads in (1, 2):
        t0 = time.perf_counter()
        run_batch(base, "sf", seeds=range(n_runs), threads=threads)
        res[threads] = time.perf_counter() - t0
    return res


def fmt_table(rows):
    lines = ["| path | wall time [s] | steps/s | time / compiled | compared over [s] | "
             "max abs u there [V] | max abs x1 diff [m] |",
             "|---|---|---|---|---|---|---|"]
    for name, wall, sps, ratio, diff, window, u in rows:
        lines.append(f"| {name} | {wall:.4g} | {sps:.3g} | {ratio:.3g}x | {window:g} | "
                     f"{u:.3g} | {diff:.2e} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--smoke", action="store_true", help="tiny horizon: check that it runs")
    ap.add_argument("--write", action="store_true", help="write benchmarks/RESULTS.md")
    args = ap.parse_args(argv)
    horizon, short, reps, slow = (0.002, 0.001, 1, 1) if args.smoke else (0.5, 0.005, 5, 1)
    #: horizon of the adaptive solvers: short where the per-step random jumps make them
    #: crawl, the whole horizon where the disturbance is smooth
    slow_horizon = {True: min(horizon, 0.02), False: horizon}
    n_batch, batch_h = (4, 0.002) if args.smoke else (1000, 1.0)
    agree_h = 0.002 if args.smoke else 0.3
    sections = []
    cfg = _config(horizon)
    head = (f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"Python {platform.python_version()}; `{PRESET}` preset, state feedback, "
            f"{horizon:g} s at dt = 1e-5 s ({round(horizon / 1e-5)} RK4 steps); valve "
            f"deadband {cfg.plant.deadband_upper:g} V / {cfg.plant.deadband_lower:g} V.")
    sections.append(head)
    print(head)
    pyctrl = {}
    for random, title in ((True, "random term piecewise constant per step (seed 0)"),
                          (False, "random term replaced by its mean")):
        rows = speed_table(horizon, short, slow_horizon[random], random, reps, slow)
        text = f"### Closed loop, {title}\n\n{fmt_table(rows)}"
        print("\n" + text)
        sections.append(text)
        held = rows[0]
        uncompiled = rows[-1]
        pyctrl[random] = [r for r in rows if r[0].startswith("python-control")][0]
        ratios = (f"compiled: {1e9 / held[2]:.0f} ns/step ({held[2]:.3g} steps/s; target >= 5e6); "
                  f"uncompiled / compiled = {uncompiled[3]:.0f}x (target >= 150x); "
                  f"python-control / compiled = {pyctrl[random][3]:.0f}x (both ratios below)")
        print(ratios)
        sections.append(ratios)
    per_step, mean = pyctrl[True][3], pyctrl[False][3]
    text = "\n".join([
        "### python-control against the compiled kernel (target >= 500x)", "",
        "| disturbance input | python-control / compiled | python-control run over |",
        "|---|---|---|",
        f"| identical: random term per step ({round(horizon / 1e-5):.0f} jumps in "
        f"{horizon:g} s) | {per_step:.0f}x | "
        f"{pyctrl[True][5]:g} s, time scaled to {horizon:g} s |",
        f"| random term replaced by its mean (smooth) | {mean:.0f}x | {pyctrl[False][5]:g} s |",
        "",
        f"Target: {'met' if mean >= 500 else 'not met'} for the smooth input ({mean:.0f}x"
        f"{'' if mean >= 500 else ' < 500x'}). The per-step ratio ({per_step:.0f}x) is "
        "extrapolated from a short run and measures how an adaptive solver copes with an "
        "input that jumps at every fixed step; it does not decide the target alone. A user "
        "who picks python-control drives it with a smooth input (a trajectory, a sum of "
        "sines, the mean disturbance), where the solver takes its natural steps: the "
        "smooth-input ratio is the one such a user meets."])
    print("\n" + text)
    sections.append(text)
    rows = agreement_table(agree_h)
    text = (f"### Fixed-step RK4 against solve_ivp (state feedback, {agree_h:g} s)\n\n"
            f"{fmt_agreement(rows, agree_h)}\n\n"
            "With the command held over each step, the right-hand side inside a step is "
            "piecewise: the valve's flow branch (3) follows the sign of the rod velocity while "
            "the command stays fixed, so RK4 is no longer fourth order where the velocity "
            "changes sign. Both loops start at rest (x2(0) = 0), on that switch; started at "
            f"x2(0) = -0.01 m/s the nominal loop agrees to {rows[3][3]:.1e} m, the rest of "
            "the difference coming from the velocity reversals later on.")
    print("\n" + text)
    sections.append(text)
    ct = compile_times()
    text = "### Start-up\n\n" + "\n".join(f"- {k}: {v:.3g}" for k, v in ct.items())
    print("\n" + text)
    sections.append(text)
    b = batch_speed(n_batch, batch_h)
    text = (f"### Batch: {n_batch} runs of {batch_h:g} s (`retuned`, sf)\n\n"
            f"- 1 thread: {b[1]:.3g} s; 2 threads: {b[2]:.3g} s; speed-up {b[1] / b[2]:.2f}x "
            f"(target >= 1.8x; 1000 x 1 s target <= 30 s)")
    print("\n" + text)
    sections.append(text)
    rp = reproduce_figures(args.smoke)
    six = study_speed(0.02 if args.smoke else 10.0, 1 if args.smoke else 3)
    lines = ["### The study's six simulations (one parallel batch, warm cache)", ""]
    lines += [f"- `{k}` preset, 6 x {0.02 if args.smoke else 10.0:g} s: {v:.3g} s"
              for k, v in six.items()]
    lines += ["", "### `hydroknee reproduce` (paper preset figures + all three presets compared)",
              "", "| cache | whole command [s] | its simulations [s] | peak RSS [MB] |",
              "|---|---|---|---|"]
    for label, r in rp.items():
        lines.append(f"| {label} | {r['wall']:.3g} | {r['all_sims']:.3g} | {r['peak_mb']:.0f} |")
    text = "\n".join(lines) + ("\n\nTargets: six simulations <= 1.5 s warm, whole command "
                               "<= 8 s warm and <= 20 s cold, peak RSS <= 400 MB.")
    print("\n" + text)
    sections.append(text)
    if args.write:
        body = "# Benchmark results\n\nWritten by `python benchmarks/closed_loop.py --write`.\n\n"
        path = HERE / "RESULTS.md"
        old = path.read_text() if path.exists() else ""
        keep = old[old.index(HISTORY_HEADING):] if HISTORY_HEADING in old else ""
        path.write_text(body + "\n\n".join(sections) + "\n" + ("\n" + keep if keep else ""))
        print(f"\nwrote {HERE / 'RESULTS.md'}")


if __name__ == "__main__":
    main()
