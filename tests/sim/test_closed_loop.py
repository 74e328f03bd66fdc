"""The compiled closed loop: its right-hand side against the plant equations, the
compiled path against the uncompiled one, determinism, the barrier invariant and the
stopping events."""

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from hydroknee import simulate
from hydroknee.plant.cylinder import f_drift, g_gain, h_leakage, input_map, leakage_flows
from hydroknee.plant.linkage import geometry, knee_angle
from hydroknee.plant.valve import deadband
from hydroknee import layout as L
from hydroknee.control.law import W0, W1, W2, ZHAT
from hydroknee.disturbance import random_samples
from hydroknee.sim.closed_loop import (
    closed_loop_rhs,
    closed_loop_rhs_at,
    exogenous,
    init_accumulators,
    run_closed_loop,
)
from hydroknee.sim.packing import initial_state, pack
from hydroknee.sim.results import CSV_COLUMNS

KB = 0.05
#: Chamber s end stop Vs/As = 7e-6 / 3e-4 = 0.0233333 m (Table 1).
X_MAX = 7e-6 / 3e-4
#: x1d(0) = L(90 deg) - d7 = sqrt(0.037) - 0.22986010 = 0.19235384 - 0.22986010 m
#: (tests/plant/test_linkage.py works L(90 deg) out from the mount points).
X1D0 = -0.03750626
#: Bound on the reference's rod speed |dx1d/dt| = |dx1/dq| |dq/dt|. By the law of sines
#: dx1/dq = d5 d6 sin(q2)/L = d6 sin(angle at the shank mount) <= d6 = 0.1 m/rad, and
#: |dq/dt| <= 27 deg * 2 pi/s = 0.15 pi * 2 pi = 2.9608813 rad/s: 0.29608813 m/s.
DX1D_MAX = 0.29608813


# ---- the right-hand side --------------------------------------------------------------

def rhs_at(config, t, X, rand=0.5):
    dX = np.full(X.shape[0], np.nan)
    out = closed_loop_rhs_at(t, X, rand, pack(config), dX)
    return out, dX


@pytest.mark.parametrize("vp", [0.12, -0.12])
@pytest.mark.parametrize("controller", ["sf", "of"])
def test_rhs_is_the_plant_of_eq5(retuned, make, vp, controller):
    """The kernel's plant derivative, checked with the parameters taken from the
    configuration (not from the packed vector): x1' = x2, x2' = x3 - c/m x2 - fd - fe,
    x3' = f + g B(E(u)) + h, eqs (5)-(10)."""
    cfg = make(retuned(), controller={"backstepping": {"output_feedback": controller == "of"}})
    pl, ds = cfg.plant, cfg.disturbance
    X = initial_state(cfg)
    X[L.XP], X[L.VP], X[L.PB], X[L.PS] = 0.004, vp, 3.4e6, 6.1e6
    X[ZHAT], X[W1], X[W2] = 1.5, 0.003, 0.002 * 0.1
    X[W0:] = np.linspace(-1, 1, X.shape[0] - W0)
    t, r = 0.137, 0.3
    (status, u, z1, x2c, D_hat), dX = rhs_at(cfg, t, X, r)
    assert status == L.OK and np.all(np.isfinite(dX))
    m, c, Ab, As = pl.mass, pl.damping, pl.area_b, pl.area_s
    w = 2 * math.pi * ds.frequency * t
    fd = ds.fd_sin * math.sin(w) + ds.fd_cos * math.cos(w) + ds.fd_random * r + ds.fd_const
    fe = ds.fe_sin * math.sin(w) + ds.fe_cos * math.cos(w) + ds.fe_const
    x3 = (X[L.PB] * Ab - X[L.PS] * As) / m
    assert dX[L.XP] == vp
    assert dX[L.VP] == pytest.approx(x3 - c / m * vp - fd - fe, rel=1e-12)
    tau = Ab / As
    Qli, Qle1, Qle2 = leakage_flows(X[L.PB], X[L.PS], pl.internal_leakage, pl.external_leakage,
                                   pl.tank_pressure)
    args = (m, Ab, As, pl.volume_b, pl.volume_s, pl.bulk_modulus)
    xn = deadband(u, pl.deadband_upper, pl.deadband_lower)
    x3_dot = (f_drift(0.004, vp, *args) + g_gain(0.004, *args, pl.valve_gain, tau) * input_map(xn, vp, tau)
              + h_leakage(0.004, Qli, Qle1, Qle2, *args))
    assert (Ab * dX[L.PB] - As * dX[L.PS]) / m == pytest.approx(x3_dot, rel=1e-9, abs=1e-6)
    # the velocity the controller uses
    assert x2c == pytest.approx(0.1 if controller == "of" else vp, rel=1e-14)
    if controller == "sf":
        assert dX[W1] == 0.0 and dX[W2] == 0.0
    else:
        assert dX[W1] == pytest.approx(X[W2] / 0.002)


def test_plant_at_rest_with_a_closed_valve_leaks_to_the_tank_pressure(make):
    """Hand calculation through the compiled plant: Table 1 at x1 = 0, rod at rest, the
    command inside the deadband (valve closed), Pb = 3 MPa, Ps = 7 MPa, Cli = 1e-13,
    Cle = 1e-14 m^3/(s Pa) and the surroundings at plant.tank_pressure = 1 bar:
    Qli = 1e-13 (3e6 - 7e6) = -4e-7, Qle1 = 1e-14 (3e6 - 1e5) = 2.9e-8,
    Qle2 = 1e-14 (7e6 - 1e5) = 6.9e-8 m^3/s;
    dPb = -beta/Vb (Qli + Qle1) = -9.7826087e12 * (-3.71e-7) = 3.6293478e6 Pa/s,
    dPs = beta/Vs (Qli - Qle2) = 1.2857143e14 * (-4.69e-7) = -6.03e7 Pa/s."""
    from hydroknee.sim.closed_loop import plant_rhs

    cfg = make(plant={"internal_leakage": 1e-13, "external_leakage": 1e-14,
                      "tank_pressure": 1e5},
               initial={"rod_position": 0.0, "rod_velocity": 0.0, "pressure_b": 3e6,
                        "pressure_s": 7e6})
    X = initial_state(cfg)
    dX = np.zeros_like(X)
    assert plant_rhs(X, 1.0, 0.0, 0.0, pack(cfg), dX) == L.OK
    assert dX[L.PB] == pytest.approx(3.6293478e6, rel=1e-7)
    assert dX[L.PS] == pytest.approx(-6.03e7, rel=1e-7)


def test_chamber_rate_and_the_halvings_near_an_end_stop(make):
    """Hand values, Table 1. At x1 = 0 the hydraulic natural frequency
    sqrt(9e7 (49e-8/92e-6 + 9e-8/7e-6)) = 1279.25 rad/s dominates the leakage rate
    0.9e9 * 1.1e-13 (1/92e-6 + 1/7e-6) = 15.2 1/s; dt = 1e-5 s needs no halving. With
    Cli = Cle = 5e-11 and chamber s at Vs' = 0.09 * 1e-5 / 7 = 1.2857e-7 m^3
    (x1 = (7e-6 - Vs')/3e-4), dt * rate = 1e-5 * 0.9e9 * 1e-10 (1/Vs' + 1/Vb') = 7.008:
    two halvings bring it to 1.75 <= 2. At 1e-14 m^3 (0.03 nm from the stop)
    dt * rate = 9e7 > 2 * 2^24 = 3.4e7: more than MAX_HALVINGS = 24 would be needed (-1:
    the stop); at 1e-13 m^3, 9e6 / 2^23 = 1.07 needs 23."""
    from hydroknee.sim.closed_loop import MAX_HALVINGS, chamber_rate, halvings_needed

    p = pack(make())
    assert chamber_rate(0.0, p) == pytest.approx(1279.25, rel=1e-5)
    X = np.zeros(L.N_PLANT)
    assert halvings_needed(X, 1e-5, p) == 0
    leaky = pack(make(plant={"internal_leakage": 5e-11, "external_leakage": 5e-11}))
    vs = 0.09 * 1e-5 / 7.0
    X[L.XP] = (7e-6 - vs) / 3e-4
    vb = 92e-6 + 7e-4 * X[L.XP]
    assert 1e-5 * chamber_rate(X[L.XP], leaky) == pytest.approx(
        1e-5 * 0.9e9 * 1e-10 * (1 / vs + 1 / vb), rel=1e-12)
    assert halvings_needed(X, 1e-5, leaky) == 2
    X[L.XP] = (7e-6 - 1e-13) / 3e-4
    assert halvings_needed(X, 1e-5, leaky) == 23
    X[L.XP] = (7e-6 - 1e-14) / 3e-4
    assert MAX_HALVINGS == 24 and halvings_needed(X, 1e-5, leaky) == -1


def test_plant_rhs_under_the_laws_command_is_the_closed_loop_plant_part(retuned):
    """The continuous closed loop is the law followed by the plant: plant_rhs under the
    command the law computed gives the same plant rates; another command changes only
    the pressures' rates (the valve acts on the pressures, (2)-(3))."""
    from hydroknee.sim.closed_loop import plant_rhs

    cfg = retuned()
    p = pack(cfg)
    X = initial_state(cfg)
    X[L.VP] = -0.05
    x1d, dx1d, fd0, fe = exogenous(0.2, p)
    dA, dB = np.empty_like(X), np.empty_like(X)
    out = closed_loop_rhs(X, x1d, dx1d, fd0, fe, p, dA)
    assert plant_rhs(X, out[1], fd0, fe, p, dB) == L.OK
    np.testing.assert_array_equal(dA[:L.N_PLANT], dB[:L.N_PLANT])
    dC = dB.copy()
    plant_rhs(X, out[1] + 5.0, fd0, fe, p, dC)
    changed = np.flatnonzero(dB[:L.N_PLANT] != dC[:L.N_PLANT])
    assert set(changed) == {L.PB, L.PS}


def test_rhs_status_codes(retuned, make):
    cfg = retuned()
    p = pack(cfg)
    # just beyond Vs/As = 0.0233333 m and -Vb/Ab = -92e-6/7e-4 = -0.1314286 m
    for xp, code in [(0.0234, L.END_STOP_S), (-0.1315, L.END_STOP_B)]:
        X = initial_state(make(cfg, initial={"rod_position": xp}))
        assert closed_loop_rhs_at(0.0, X, 0.5, p, np.empty_like(X))[0] == code
    # |z1| >= kb under the barrier law: x1d(0) = -37.506 mm, so x1 = 12.6 mm gives
    # z1 = 50.106 mm > kb
    X = initial_state(make(cfg, initial={"rod_position": 0.0126}))
    out = closed_loop_rhs_at(0.0, X, 0.5, p, np.empty_like(X))
    assert out[0] == L.BARRIER and out[2] >= KB
    # the quadratic law has no such limit
    p_q = pack(make(cfg, controller={"backstepping": {"barrier": False}}))
    assert closed_loop_rhs_at(0.0, X, 0.5, p_q, np.empty_like(X))[0] == L.OK


# ---- simulate(): series and logging -----------------------------------------------------

def test_series_layout_and_log_times(nominal):
    cfg = nominal(duration=0.0105, dt=1e-4, log_every=10)
    r = simulate(cfg, "sf")
    assert list(r.series) == list(CSV_COLUMNS)
    # rows every 10 steps and the final step (105 steps)
    np.testing.assert_allclose(r.series["t"], np.r_[np.arange(0, 105, 10), 105] * 1e-4,
                               rtol=0, atol=1e-15)
    assert not r.stopped_early and r.metrics["event"] is None
    assert r.metrics["steps"] == 105
    geom = geometry(cfg.kinematics)
    np.testing.assert_allclose(r.series["q"], knee_angle(r.series["x1"], geom), rtol=1e-14)
    np.testing.assert_allclose(r.series["z1"], r.series["x1"] - r.series["x1d"], atol=1e-17)
    assert r.series["qd"][0] == pytest.approx(math.pi / 2)
    np.testing.assert_array_equal(r.final_state[L.XP], r.series["x1"][-1])


def test_metrics_match_series(retuned):
    r = simulate(retuned(duration=0.2, log_every=1), "sf", seed=4)
    z1 = r.series["z1"][:-1]  # the accumulators see the state at the start of each step
    assert r.metrics["rms_z1"] == pytest.approx(np.sqrt(np.mean(z1 ** 2)), rel=1e-12)
    assert r.metrics["max_abs_z1"] == pytest.approx(np.abs(z1).max(), rel=1e-15)
    assert r.metrics["max_abs_u"] == pytest.approx(np.abs(r.series["u"][:-1]).max(), rel=1e-15)
    # z1(0) = x1(0) - x1d(0) = 0 - X1D0, worked by hand; SPEC 2 item 5: from x1(0) = 0 the
    # initial error is the largest of the run
    assert z1[0] == pytest.approx(-X1D0, abs=1e-8)
    assert r.metrics["max_abs_z1"] == abs(z1[0])


# ---- determinism ------------------------------------------------------------------------

def test_same_seed_same_run_different_seed_different_run(retuned):
    cfg = retuned(duration=0.1, log_every=10)
    a = simulate(cfg, "of", seed=11)
    b = simulate(cfg, "of", seed=11)
    c = simulate(cfg, "of", seed=12)
    for k in a.series:
        assert np.array_equal(a.series[k], b.series[k]), k
    assert np.array_equal(a.final_state, b.final_state)
    assert a.metrics == b.metrics
    assert not np.array_equal(a.series["f_total"], c.series["f_total"])
    assert not np.array_equal(a.series["x1"], c.series["x1"])
    # the seed argument and config.simulation.seed are the same thing
    d = simulate(cfg.model_copy(update={"simulation": cfg.simulation.model_copy(update={"seed": 11})}), "of")
    assert np.array_equal(a.series["x1"], d.series["x1"])


# ---- compiled against uncompiled ----------------------------------------------------------

_SCRIPT = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    sys.path.insert(0, {tests!r})
    from conftest import retuned_config
    from hydroknee import simulate
    from hydroknee.control.pid import PidParams
    out, metrics = {{}}, {{}}
    cases = {{
        "sf": (retuned_config(0.01, 1e-5, 10, controller={{"sample_period": 0.0}},
                              initial={{"rod_position": 0.005, "rod_velocity": 0.1}}), "sf"),
        "of": (retuned_config(0.01, 1e-5, 10, initial={{"rod_position": 0.005}}), "of-nodob"),
        "event": (retuned_config(0.01, 1e-5, 1, initial={{"rod_position": 0.012,
                                                          "rod_velocity": 2.0}}), "sf"),
        "pid": (retuned_config(0.01, 1e-5, 10, controller={{"sample_period": 1e-4,
                                                            "pid": PidParams(kd=0.5),
                                                            "deadband_inverse": True}}), "pid"),
        "ladrc": (retuned_config(0.01, 1e-5, 10, controller={{"sample_period": 1e-4}}),
                  "ladrc"),
        "smc": (retuned_config(0.01, 1e-5, 10, controller={{"sample_period": 1e-4,
                                                            "deadband_inverse": True}}),
                "smc"),
        "sf-dbi": (retuned_config(0.01, 1e-5, 10), "sf-dbi"),
    }}
    for name, (cfg, ctrl) in cases.items():
        r = simulate(cfg, ctrl, seed=3)
        for k, v in r.series.items():
            out[name + "/" + k] = v
        out[name + "/final"] = r.final_state
        metrics[name] = r.metrics
    np.savez(sys.argv[1], **out)
    with open(sys.argv[2], "w") as fh:
        json.dump(metrics, fh)
    """
)


def _run_cases(tmp_path, tag, disable_jit):
    script = tmp_path / "run_cases.py"
    script.write_text(_SCRIPT.format(tests=str(Path(__file__).resolve().parents[1])))
    env = dict(os.environ)
    env.pop("NUMBA_DISABLE_JIT", None)
    if disable_jit:
        env["NUMBA_DISABLE_JIT"] = "1"
    npz, js = tmp_path / f"{tag}.npz", tmp_path / f"{tag}.json"
    subprocess.run([sys.executable, str(script), str(npz), str(js)], env=env, check=True,
                   timeout=300)
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files}
    return arrays, json.loads(js.read_text())


def test_compiled_equals_uncompiled(tmp_path):
    """The same source run by numba and by the interpreter (NUMBA_DISABLE_JIT=1), both
    in fresh processes: every integrated series, the final states and the metrics are
    bit for bit equal. The one exception is the knee angle q, computed after the run by
    the vectorised arccos, which numba and numpy may round differently: measured at most
    1 ulp (4.4e-16 rad), tolerance 2 ulp."""
    compiled, m_c = _run_cases(tmp_path, "jit", False)
    interpreted, m_i = _run_cases(tmp_path, "nojit", True)
    assert compiled.keys() == interpreted.keys()
    for k in compiled:
        if k.endswith("/q"):
            np.testing.assert_allclose(interpreted[k], compiled[k], rtol=4.5e-16, atol=0)
        else:
            assert np.array_equal(interpreted[k], compiled[k]), k
    assert m_c == m_i
    assert m_c["event"]["event"]["type"] == "barrier_violation"


# ---- the barrier invariant ------------------------------------------------------------------

DTS = (1e-5, 5e-6)


@pytest.fixture(scope="module")
def blf_and_quadratic_runs(retuned):
    """SPEC 2 item 5 setting (kv = 3e-6, k3 = 3000, kd = 50, direction-aware gain, the
    published deadband, leakage and disturbances), started with x1(0) = 10 mm (z1(0) =
    47.5 mm) and x2(0) = 1.5 m/s towards the bound, one second of state feedback with
    and without the barrier, at two steps."""
    runs = {}
    for dt in DTS:
        cfg = retuned(duration=1.0, dt=dt, log_every=int(round(1e-4 / dt)),
                             initial={"rod_position": 0.010, "rod_velocity": 1.5})
        runs[dt] = {law: simulate(cfg, law, seed=0) for law in ("sf", "sf-noblf")}
    return runs


def test_barrier_keeps_error_below_kb_where_quadratic_law_exceeds_it(blf_and_quadratic_runs):
    """Theory invariant: under the BLF law |z1| < kb for all time; the quadratic law,
    from the same state, crosses kb (claim C4). Each verdict must not be a
    discretisation artefact: the change of max|z1| when the step is halved (an estimate
    of the integration error) is a small fraction of the verdict's distance from kb."""
    coarse, fine = (blf_and_quadratic_runs[dt] for dt in DTS)
    for runs in (coarse, fine):
        blf, quad = runs["sf"], runs["sf-noblf"]
        assert not blf.stopped_early and not quad.stopped_early
        assert blf.metrics["max_abs_z1"] < KB
        assert blf.metrics["first_violation_time"] is None
        assert np.abs(blf.series["z1"]).max() < KB
        assert quad.metrics["max_abs_z1"] > KB
    for law in ("sf", "sf-noblf"):
        a, b = coarse[law].metrics["max_abs_z1"], fine[law].metrics["max_abs_z1"]
        assert abs(a - b) < 0.01 * abs(b - KB), (law, a, b)


def test_quadratic_law_crossing_time(blf_and_quadratic_runs):
    """The quadratic law's first |z1| >= kb: z1 must grow from z1(0) = 10 mm - X1D0 =
    47.506 mm to kb = 50 mm, at a rate |dz1/dt| <= |x2| + |dx1d/dt| <= max|x2| +
    DX1D_MAX, which bounds the time from below. Both steps see the crossing in the same
    step up to one coarse step (each reports the first step start at or past it)."""
    times = []
    for dt in DTS:
        quad = blf_and_quadratic_runs[dt]["sf-noblf"]
        t_fv = quad.metrics["first_violation_time"]
        v_max = np.abs(quad.series["x2"]).max() + np.abs(np.diff(quad.series["x2"])).max()
        assert t_fv >= (KB - (0.010 - X1D0)) / (v_max + DX1D_MAX)
        times.append(t_fv)
    assert abs(times[0] - times[1]) <= DTS[0] + 1e-12


def test_barrier_output_feedback_keeps_bound_where_quadratic_law_does_not(retuned):
    """Output feedback from x1(0) = 8 mm (z1(0) = 45.5 mm): the BLF law stays below kb
    over one second; without it the error crosses kb and the rod runs into the
    s-chamber end stop. There z1 = x1 - x1d >= X_MAX - (one step's travel) -
    (X1D0 + DX1D_MAX t): a bound on the error from the geometry alone."""
    cfg = retuned(duration=1.0, initial={"rod_position": 0.008})
    blf = simulate(cfg, "of", seed=0)
    quad = simulate(cfg, "of-noblf", seed=0)
    assert not blf.stopped_early
    assert blf.metrics["max_abs_z1"] < KB
    ev = quad.metrics["event"]
    assert ev is not None and ev["type"] == "end_stop_s"
    assert 0.0 < quad.metrics["first_violation_time"] <= ev["time"]
    travel = abs(ev["state"]["rod_velocity"]) * 2 * cfg.simulation.dt
    bound = X_MAX - travel - (X1D0 + DX1D_MAX * ev["time"])
    assert bound > KB
    assert quad.metrics["max_abs_z1"] >= bound


# ---- events ---------------------------------------------------------------------------------

def assert_series_ends_at_event(r):
    ev = r.metrics["event"]
    assert r.stopped_early and ev is not None
    assert r.series["t"][-1] == pytest.approx(ev["time"], abs=1e-15)
    assert r.series["x1"][-1] == ev["state"]["rod_position"]
    assert r.series["Pb"][-1] == ev["state"]["pressure_b"] or math.isnan(ev["state"]["pressure_b"])
    assert r.final_state[L.XP] == ev["state"]["rod_position"]
    # the metrics count the start state of the step that failed (valid, but not
    # integrated from), so the reported simulated time can exceed the event time by dt
    dt = r.config.simulation.dt
    assert ev["time"] - 1e-12 <= r.metrics["simulated_time"] <= ev["time"] + dt + 1e-12
    for k in ("x1", "x2", "Pb", "Ps", "z1"):
        assert np.all(np.isfinite(r.series[k][:-1])), k


def assert_event_is_where_the_rod_went(r, limit):
    """Kinematic consistency of an event logged at every step (log_every = 1).

    - The last valid state is inside, within one step's travel of the limit it
      reports: |limit - x| < (|v| + max|dv per step|) dt.
    - Mean value theorem: the rod covered x_event - x(0) at speeds between the least
      and the largest it had, so x_event - x(0) = v_mean t_event with v_mean in that
      range (widened by the largest velocity change over a step), which brackets
      the event time."""
    ev = r.metrics["event"]
    dt = r.config.simulation.dt
    x, v = r.series["x1"], r.series["x2"]
    assert np.all(np.sign(v) == np.sign(v[0]))  # the rod moves one way until the event
    dv = np.abs(np.diff(v)).max()
    x_ev = ev["state"]["rod_position"]
    assert (x_ev - limit) * np.sign(v[0]) < 0  # inside
    assert abs(limit - x_ev) < (abs(ev["state"]["rod_velocity"]) + dv) * dt
    travel = abs(x_ev - x[0])
    speeds = np.abs(v)
    assert travel / (speeds.max() + dv) <= ev["time"] <= travel / (speeds.min() - dv)


def test_end_stop_s(retuned):
    """Rod started 0.33 mm short of the s-chamber limit Vs/As = 23.3 mm, moving out."""
    r = simulate(retuned(duration=0.05, log_every=1,
                         initial={"rod_position": 0.023, "rod_velocity": 0.5}), "sf-noblf")
    assert r.metrics["event"]["type"] == "end_stop_s"
    assert_series_ends_at_event(r)
    assert_event_is_where_the_rod_went(r, X_MAX)


def test_end_stop_b(retuned):
    """A short b chamber (Vb = 10 cm^3, limit -Vb/Ab = -14.3 mm), rod retracting."""
    cfg = retuned(duration=0.05, log_every=1, plant={"volume_b": 10e-6},
                  initial={"rod_position": -0.014, "rod_velocity": -1.0})
    # validation refuses the short chamber (the reference leaves its stroke): run anyway
    r = simulate(cfg, "sf-noblf", validate=False)
    assert r.metrics["event"]["type"] == "end_stop_b"
    assert_series_ends_at_event(r)
    assert_event_is_where_the_rod_went(r, -10e-6 / 7e-4)


def test_out_of_reach(retuned):
    """The linkage's reach ends at x1 = |d5 - d6| - d7 = 0.154951 - 0.229860 = -74.9 mm
    (tests/plant/test_linkage.py), above the stroke's end -Vb/Ab = -131.4 mm."""
    r = simulate(retuned(duration=0.05, log_every=1,
                         initial={"rod_position": -0.074, "rod_velocity": -1.0}), "sf-noblf")
    ev = r.metrics["event"]
    assert ev["type"] == "out_of_reach"
    assert_series_ends_at_event(r)
    assert_event_is_where_the_rod_went(r, -0.074909128)
    # the series still converts to knee angles: the logged state is within reach
    assert np.all(np.isfinite(r.series["q"]))


@pytest.mark.parametrize("dt", [1e-5, 5e-6])
def test_barrier_violation_under_blf(retuned, dt):
    """State feedback started at z1(0) = 49.5 mm moving towards the bound at 2 m/s: the
    pressures cannot turn the rod in time and |z1| reaches kb. The run stops at the
    last valid state; no NaN from z1/(kb^2 - z1^2). The time is checked against the
    rod's motion (mean value theorem, as for the end stops), the last state against
    kb (within one step of z1 growth, |dz1/dt| <= |x2| + DX1D_MAX), and against the
    run at half the step (both report the start of the step in which z1 reaches kb).
    tests/sim/test_scipy_path.py checks the time against the adaptive solver."""
    cfg = retuned(duration=0.05, dt=dt, log_every=1,
                  initial={"rod_position": 0.012, "rod_velocity": 2.0})
    r = simulate(cfg, "sf")
    ev = r.metrics["event"]
    assert ev["type"] == "barrier_violation"
    assert_series_ends_at_event(r)
    assert r.metrics["first_violation_time"] == pytest.approx(ev["time"])
    z1, v = r.series["z1"], r.series["x2"]
    assert np.abs(z1).max() < KB
    dv = np.abs(np.diff(v)).max()
    assert KB - z1[-1] < (np.abs(v).max() + dv + DX1D_MAX) * dt
    assert np.all(np.isfinite(r.series["u"]))
    travel = r.series["x1"][-1] - r.series["x1"][0]
    assert travel / (v.max() + dv) <= ev["time"] <= travel / (v.min() - dv)
    half = simulate(retuned(duration=0.05, dt=dt / 2, log_every=1000,
                            initial={"rod_position": 0.012, "rod_velocity": 2.0}), "sf")
    assert half.metrics["event"]["type"] == "barrier_violation"
    assert abs(half.metrics["event"]["time"] - ev["time"]) <= dt + 1e-12


def test_non_finite_from_overflowing_weights(retuned):
    """A finite but absurd adaptation gain (Phi = 1e100) with wide nodes (Pi ~ 1): the
    weights overflow within the first step; the run stops, reporting the valid
    initial state, and no NaN reaches the metrics."""
    r = simulate(retuned(duration=0.01, controller={"backstepping": {
        "adaptation_gain": 1e100, "rbf_width": 1e3, "direction_aware_gain": True,
        "k3": 3000.0, "kd": 50.0}, "sample_period": 0.0}), "sf",
        validate=False)  # validation refuses dt against the adaptation rate 1e98 1/s
    ev = r.metrics["event"]
    assert ev["type"] == "non_finite" and ev["time"] == 0.0
    assert ev["state"] == {"rod_position": 0.0, "rod_velocity": 0.0,
                           "pressure_b": 3e6, "pressure_s": 7e6}
    assert np.all(np.isfinite(r.final_state))
    assert math.isfinite(r.metrics["rms_z1"])


def test_non_finite_state_mid_run(retuned):
    """The kernel integrates in chunks; a non-finite value in the state (here injected
    into the disturbance-observer state between two chunks) stops the run at that
    time with the rows logged before it intact."""
    from hydroknee.sim.packing import sampler_state

    cfg = retuned(duration=0.01, log_every=10)
    p = pack(cfg)
    X = initial_state(cfg)
    S = sampler_state(cfg)
    noise = np.zeros((1, 3))
    steps = 1000
    rand = random_samples(cfg.disturbance, steps, 1, 0)
    log = np.zeros((steps // 10 + 2, L.N_CHANNELS))
    acc = np.zeros(L.N_ACC)
    init_accumulators(acc)
    status, step, row = run_closed_loop(X, S, p, rand, noise, 0, 400, steps, 1, 10, log, 0,
                                        acc)
    assert (status, step, row) == (L.OK, 400, 40)
    X[ZHAT] = np.nan
    status, step, row = run_closed_loop(X, S, p, rand, noise, step, steps + 1, steps, 1, 10,
                                        log, row, acc)
    assert status == L.NON_FINITE
    assert acc[L.A_EVENT_T] == pytest.approx(400 * 1e-5)
    assert row == 41 and log[40, L.L_T] == pytest.approx(400 * 1e-5)
    assert np.all(np.isfinite(log[:40]))
    assert acc[L.A_N] == 400  # the invalid state is not counted


def test_diverging_step_is_integration_unstable_not_an_end_stop(retuned):
    """Under continuous control, a high-gain observer 100x faster than the step
    (eps = 1e-7 s, dt = 1e-5 s) makes RK4 diverge within a step. The stage states leave the stroke, but the rod at the
    step's start is mid-stroke and nearly at rest, so the event is the integration's,
    not a physical end stop."""
    r = simulate(retuned(duration=0.05, controller={
        "backstepping": {"observer_epsilon": 1e-7}, "sample_period": 0.0}), "of",
                 validate=False)  # validation refuses dt against the observer's 1e7 1/s
    ev = r.metrics["event"]
    assert ev["type"] == "integration_unstable"
    assert abs(ev["state"]["rod_position"]) < 1e-3
    assert r.metrics["simulated_time"] == ev["time"]
    assert_series_ends_at_event(r)


def test_overflowing_force_is_non_finite_not_an_end_stop(retuned):
    """A disturbance of 1e308 m/s^2 sends the first stage to an infinite rod position:
    that is a non-finite state, not the rod reaching its end stop."""
    r = simulate(retuned(duration=0.01, disturbance={"fd_const": 1e308}), "sf-noblf")
    assert r.metrics["event"]["type"] == "non_finite"
    assert r.metrics["event"]["time"] == 0.0
