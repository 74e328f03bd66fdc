"""The command line: bad inputs (exit 2, key and range named, nothing written), scenario
show/check, output directories, provenance and repeatability."""

from __future__ import annotations

import json
import os
import re

import pytest
from click.testing import CliRunner

from hydroknee import presets, simulate
from hydroknee.cli import EVENT_EXIT_CODES, main
from hydroknee.scenario import load
from hydroknee.sim.results import read_csv

SHORT = ["--duration", "0.02", "--quiet"]

# Each case: (id, how, payload, substrings the message must contain). ``how`` is
# "set" (payload: --set items for `simulate`), "file" (payload: a scenario file's text,
# run with `simulate --scenario`), or "args" (payload: the full argument list).
BAD_INPUTS = [
    ("mass-negative", "set", ["plant.mass=-1"], ["plant.mass = -1.0", "> 0 and <= 10000 kg"]),
    ("mass-zero", "set", ["plant.mass=0"], ["plant.mass = 0.0", "> 0 and <= 10000 kg"]),
    ("mass-inf", "set", ["plant.mass=inf"], ["plant.mass", "finite", "> 0 and <= 10000 kg"]),
    ("mass-not-a-number", "set", ["plant.mass=heavy"],
     ["plant.mass = 'heavy'", "expected a number", "> 0 and <= 10000 kg"]),
    ("damping-negative", "set", ["plant.damping=-5"],
     ["plant.damping", ">= 0 and <= 1e+09 N s/m"]),
    ("area-b-zero", "set", ["plant.area_b=0"], ["plant.area_b", "> 0 and <= 1 m^2"]),
    ("area-s-negative", "set", ["plant.area_s=-3e-4"], ["plant.area_s", "> 0 and <= 1 m^2"]),
    ("bulk-modulus-zero", "set", ["plant.bulk_modulus=0"],
     ["plant.bulk_modulus", "> 0 and <= 1e+10 Pa"]),
    # the physical upper bounds (hydroknee.params.MAX_*): Ab = 1.3e154 m^2 once overflowed
    # inside validation; a bore of 1.13 m (1 m^2) is the largest cylinder accepted
    ("area-b-absurd", "set", ["plant.area_b=1.3e154"],
     ["plant.area_b = 1.3e+154", "out of range", "> 0 and <= 1 m^2"]),
    ("bulk-modulus-beyond-any-liquid", "set", ["plant.bulk_modulus=1e11"],
     ["plant.bulk_modulus = 100000000000.0", "<= 1e+10 Pa"]),
    ("supply-beyond-1-gpa", "set", ["plant.supply_pressure=2e9"],
     ["plant.supply_pressure = 2000000000.0", "<= 1e+09 Pa"]),
    ("leakage-absurd", "set", ["plant.internal_leakage=1e-3"],
     ["plant.internal_leakage = 0.001", "<= 1e-06 m^3/(s Pa)"]),
    ("linkage-length-absurd", "set", ["kinematics.d2=100"],
     ["kinematics.d2 = 100.0", "<= 10 m"]),
    ("model-mass-absurd", "set", ["controller.mass=1e300"],
     ["controller.mass = 1e+300", "<= 10000 kg or 'plant'"]),
    # a smoothing as large as the gait's spread: its formula's RMS about the mean is
    # sqrt(sum(a_k^2 + b_k^2) / 2) = sqrt((1.7^2 + 19.9^2 + 14.7^2 + 6.0^2 + 0.3^2 + 2.5^2
    # + 0.3^2) / 2) = 18.13 deg; its 111 rounded rows (the first repeated) give 18.12
    ("smoothing-beyond-the-tables-spread", "args",
     ["simulate", *SHORT, "--scenario", "scenarios/gait/gait-retuned.toml",
      "--set", "reference.smoothing=1e308"],
     ["reference.smoothing = 1e+308", "< 18.12 deg", "would not follow the table"]),
    ("volume-b-negative", "set", ["plant.volume_b=-1e-6"], ["plant.volume_b", "> 0 and <= 1 m^3"]),
    ("volume-s-zero", "set", ["plant.volume_s=0"], ["plant.volume_s", "> 0 and <= 1 m^3"]),
    ("valve-gain-zero", "set", ["plant.valve_gain=0"],
     ["plant.valve_gain", "> 0 and <= 1 m^3/(s V)"]),
    ("internal-leakage-negative", "set", ["plant.internal_leakage=-1e-13"],
     ["plant.internal_leakage", ">= 0 and <= 1e-06 m^3/(s Pa)"]),
    ("external-leakage-negative", "set", ["plant.external_leakage=-1"],
     ["plant.external_leakage", ">= 0 and <= 1e-06 m^3/(s Pa)"]),
    ("deadband-negative", "set", ["plant.deadband_upper=-0.1"],
     ["plant.deadband_upper", ">= 0 V"]),
    ("pid-kp-negative", "set", ["controller.pid.kp=-1"], ["controller.pid.kp = -1.0", "> 0 1/s"]),
    ("pid-filter-zero", "set", ["controller.pid.derivative_filter=0"],
     ["controller.pid.derivative_filter = 0.0", "> 0 s"]),
    ("ladrc-observer-zero", "set", ["controller.ladrc.observer_bandwidth=0"],
     ["controller.ladrc.observer_bandwidth = 0.0", "> 0 rad/s"]),
    ("smc-boundary-layer-negative", "set", ["controller.smc.boundary_layer=-1"],
     ["controller.smc.boundary_layer = -1.0", "> 0 m"]),
    ("smc-switching-gain-zero", "set", ["controller.smc.switching_gain=0"],
     ["controller.smc.switching_gain = 0.0", "> 0 m/s"]),
    ("smc-continuous", "set", ["controller.kind=smc", "controller.sample_period=0"],
     ["controller.sample_period = 0.0", "sampled-data laws only"]),
    ("smc-key-unknown", "set", ["controller.smc.gain=1"],
     ["controller.smc.gain", "a key of [controller.smc]"]),
    # 1 kHz sampling: (lambda + K/phi) T = (20 + 2/1e-3) * 1e-3 = 2.02 >= 0.6 * 2, refused
    # from lambda + K/phi = 1200 1/s, K = (1200 - 20) * 1e-3 = 1.18 m/s
    ("smc-beyond-the-sampled-bound", "args",
     ["simulate", *SHORT, "--controller", "smc", "--set", "controller.sample_period=1e-3",
      "--set", "controller.smc.switching_gain=2"],
     ["controller.smc.switching_gain = 2.0", "< 1.18 m/s", "boundary layer"]),
    ("model-mass-zero", "set", ["controller.mass=0"],
     ["controller.mass = 0.0", "a number > 0 and <= 10000 kg or 'plant'"]),
    ("model-bulk-modulus-word", "set", ["controller.bulk_modulus=nominal"],
     ["controller.bulk_modulus", "a number > 0 and <= 1e+10 Pa or 'plant'"]),
    ("model-deadband-negative", "set", ["controller.deadband_upper=-0.1"],
     ["controller.deadband_upper = -0.1", "a number >= 0 V or 'plant'"]),
    ("model-deadband-lower-negative", "set", ["controller.deadband_lower=-1"],
     ["controller.deadband_lower = -1.0", "a number >= 0 V or 'plant'"]),
    ("controller-kind-unknown", "set", ["controller.kind=mpc"],
     ["controller.kind", "'backstepping', 'pid', 'ladrc'"]),
    ("deadband-band-zero", "set", ["controller.deadband_band=0"],
     ["controller.deadband_band", "> 0 V"]),
    # 1 kHz sampling: kp T = 1500 * 1e-3 = 1.5 >= 0.6 * 2, refused from kp = 1200 1/s
    ("pid-kp-beyond-the-sampled-bound", "args",
     ["simulate", *SHORT, "--controller", "pid", "--set", "controller.sample_period=1e-3",
      "--set", "controller.pid.kp=1500"],
     ["controller.pid.kp = 1500.0", "< 1200 1/s"]),
    ("pid-continuous", "args",
     ["simulate", *SHORT, "--controller", "pid", "--set", "controller.sample_period=0"],
     ["controller.sample_period = 0.0", "sampled-data laws only"]),
    # leakage rate beta_e (Cli + Cle)(1/Vb + 1/Vs) = 0.9e9 * (1e-9 + 1e-14) * (1/92e-6 + 1/7e-6)
    # = 0.9e9 * 1.00001e-9 * (10869.57 + 142857.14) = 138355 1/s; 0.5 / 138355 = 3.614e-6 s
    ("leakage-too-stiff-for-dt", "set", ["plant.internal_leakage=1e-9"],
     ["simulation.dt", "leakage", "plant.internal_leakage", "<= 3.61e-06 s"]),
    ("k1-zero", "set", ["controller.backstepping.k1=0"], ["controller.backstepping.k1", "> 0 1/s"]),
    ("k3-negative", "set", ["controller.backstepping.k3=-100"], ["controller.backstepping.k3", "> 0 1/s"]),
    ("kb-zero", "set", ["controller.kb=0"], ["controller.kb", "> 0 m"]),
    # z1(0) = 0 - x1d(0) = d7 - L(90 deg) = 0.22986010 - sqrt(0.037) = 0.22986010 - 0.19235384
    # (tests/plant/test_linkage.py works L(90 deg) out from the mount points)
    ("kb-below-initial-error", "set", ["controller.kb=0.03"],
     ["controller.kb = 0.03", "> |z1(0)| = 0.0375063 m", "barrier"]),
    ("barrier-not-a-bool", "set", ["controller.backstepping.barrier=maybe"],
     ["controller.backstepping.barrier", "true or false"]),
    ("rbf-nodes-too-many", "set", ["controller.backstepping.rbf_nodes=100"],
     ["controller.backstepping.rbf_nodes = 100", ">= 1 and <= 64"]),
    ("rbf-width-zero", "set", ["controller.backstepping.rbf_width=0"], ["controller.backstepping.rbf_width", "> 0"]),
    ("k2-unstable-strict", "args",
     ["simulate", *SHORT, "--strict", "--set", "controller.backstepping.k2=0.5"],
     ["controller.backstepping.k2 = 0.5", "> 1 1/s", "stability condition"]),
    # continuous control integrates (51) by RK4: rate 1/eps = 1e6 1/s (beta1 = 2), so
    # dt <= 0.5 / 1e6 = 5e-7 s
    ("observer-too-fast-for-dt", "args",
     ["simulate", *SHORT, "--controller", "of", "--set", "controller.backstepping.observer_epsilon=1e-6",
      "--set", "controller.sample_period=0"],
     ["simulation.dt", "controller.backstepping.observer_epsilon", "<= 5e-07 s"]),
    # paper gains: k3 = 100 1/s is the fastest loop; no delay, bound kT = 2, refused from
    # 0.6 x 2 = 1.2: T < 1.2 / 100 = 0.012 s; T = 0.03 s gives kT = 3
    ("sample-period-unstable", "args",
     ["simulate", *SHORT, "--set", "controller.sample_period=0.03", "--set", "simulation.dt=1e-5"],
     ["controller.sample_period = 0.03", "unstable", "controller.backstepping.k3 = 100 1/s", "is 3,",
      "< 0.012 s"]),
    # the retuned gains at 10 kHz with one sample of delay (the sampled-data recipe of the
    # README before it moved to 25 kHz): k3 = 6073 1/s is the fastest loop; one sample of
    # delay, bound kT = 2 sin(pi/6) = 1, refused from 0.6: T < 0.6 / 6073 = 9.880e-5 s
    ("sample-period-10khz-one-sample-late", "args",
     ["simulate", *SHORT, "--controller", "sf", "--preset", "retuned",
      "--set", "controller.sample_period=1e-4", "--set", "controller.delay_samples=1",
      "--set", "simulation.dt=auto"],
     ["controller.sample_period = 0.0001", "unstable", "controller.backstepping.k3 = 6073 1/s",
      "1 sample of delay", "< 9.88e-05 s"]),
    ("sample-period-not-a-multiple", "set", ["controller.sample_period=1.5e-5"],
     ["controller.sample_period = 1.5e-05", "whole multiple of simulation.dt = 1e-05 s"]),
    ("delay-negative", "set", ["controller.delay_samples=-1"],
     ["controller.delay_samples = -1", ">= 0"]),
    ("noise-negative", "set", ["sensor.position_noise=-1e-6"],
     ["sensor.position_noise = -1e-06", ">= 0 m"]),
    ("pressure-noise-negative", "set", ["sensor.pressure_noise=-1"],
     ["sensor.pressure_noise = -1.0", ">= 0 Pa"]),
    ("velocity-unknown", "set", ["sensor.velocity=diff"],
     ["sensor.velocity = 'diff'", "one of 'exact', 'difference', 'observer'"]),
    ("delay-under-continuous-control", "set",
     ["controller.sample_period=0", "controller.delay_samples=1"],
     ["controller.delay_samples = 1", "sampled-data control"]),
    ("dt-zero", "set", ["simulation.dt=0"], ["simulation.dt = 0.0", "> 0 s"]),
    # omega_h = sqrt(beta_e/m (Ab^2/Vb + As^2/Vs)) = sqrt(9e7 * (49e-8/92e-6 + 9e-8/7e-6))
    # = sqrt(9e7 * 1.818323e-2) = 1279.25 rad/s; 0.5 / 1279.25 = 3.9085e-4 s
    ("dt-too-large", "set", ["simulation.dt=1e-3"],
     ["simulation.dt = 0.001", "hydraulic natural frequency", "<= 0.000391 s"]),
    ("dt-longer-than-horizon", "args", ["simulate", "--quiet", "--set", "simulation.dt=3e-4",
                                        "--set", "simulation.duration=1e-4"],
     ["simulation.dt", "<= simulation.duration = 0.0001 s"]),
    ("duration-negative", "args", ["simulate", "--duration", "-1"],
     ["simulation.duration", "> 0 s"]),
    ("duration-nan", "args", ["simulate", "--set", "simulation.duration=nan"],
     ["simulation.duration", "finite"]),
    # memory of a run of D s at dt = 1e-5 s, log_every = 100: 8 bytes x (1e5 D random
    # samples + 1 + 3 copies x (1e3 D + 2) rows x (14 channels + 1)) = 8 x (145000 D + 91)
    # bytes; 2 GiB at D = (2**28 - 91) / 145000 = 1851.3 s
    ("duration-too-much-memory", "args", ["simulate", "--set", "simulation.duration=1e5"],
     ["simulation.duration", "GiB", "<= 1851 s"]),
    ("log-every-zero", "set", ["simulation.log_every=0"], ["simulation.log_every", ">= 1"]),
    ("seed-negative", "args", ["simulate", *SHORT, "--seed", "-1"], ["simulation.seed", ">= 0"]),
    ("hold-steps-zero", "set", ["disturbance.hold_steps=0"], ["disturbance.hold_steps", ">= 1"]),
    # 2.5e-5 / 1e-5 = 2.5 steps: a new draw would fall inside a step
    ("random-period-not-a-multiple", "set", ["disturbance.random_period=2.5e-5"],
     ["disturbance.random_period = 2.5e-05", "whole multiple of simulation.dt = 1e-05 s",
      "simulation.dt = 2.5 is not a whole number"]),
    # physical-2026a: dt = "auto" chooses 1e-3 / N, N a power of two up to 1024; 1e-5 s is
    # 1e-5 N / 1e-3 = N / 100 steps, a whole number for no N <= 1024
    ("random-period-auto-step", "args",
     ["simulate", "--preset", "physical-2026a", "--quiet", "--set", "disturbance.random_period=1e-5"],
     ["disturbance.random_period = 1e-05", "controller.sample_period / N = 0.001 s / N"]),
    ("pressure-negative", "set", ["initial.pressure_b=-1"],
     ["initial.pressure_b", ">= 0 and <= 1e+09 Pa"]),
    ("d1-zero", "set", ["kinematics.d1=0"], ["kinematics.d1", "> 0 and <= 10 m"]),
    # the reach starts at q1 + q3 = atan(0.2) + atan(0.75) = atan((0.2 + 0.75)/(1 - 0.15))
    # = atan(19/17) = 48.1798 deg and spans 180 deg, to 228.180 deg
    ("reference-below-reach", "set", ["reference.mean_angle=0.5"],
     ["reference.mean_angle = 0.5", "linkage's reach (48.1798, 228.18) deg"]),
    ("reference-amplitude-beyond-reach", "set", ["reference.amplitude=0.9"],
     ["reference.amplitude = 0.9", "linkage's reach"]),
    # L(117 deg) = d7 + 8 mm = 0.2378601 m (docs/reconstruction.md), so with d7 = 0.21 m
    # the rod reaches x1 = 0.0278601 m at 117 deg, beyond Vs/As = 7e-6/3e-4 = 0.0233333 m
    ("reference-beyond-stroke-s", "set", ["kinematics.d7=0.21"],
     ["reference.amplitude", "kinematics.d7 = 0.21", "x1 = 0.0278601 m", "117 deg",
      "end stop of chamber s at Vs/As = 0.0233333 m"]),
    # -Vb/Ab = -3e-5 / 7e-4 = -0.0428571 m, Vs/As = 7e-6 / 3e-4 = 0.0233333 m; the
    # reference goes down to -69.5 mm (eq. (11) over the swing)
    ("reference-beyond-stroke-b", "set", ["plant.volume_b=3e-5"],
     ["reference.amplitude", "(-0.0428571, 0.0233333) m", "end stop of chamber b"]),
    # the valid initial positions: above the linkage's reach |d5 - d6| - d7 = sqrt(0.065) -
    # 0.1 - 0.22986010 = 0.15495098 - 0.22986010 = -0.0749091 m (the chamber range starts
    # lower, at -Vb/Ab = -0.1314 m) and below Vs/As = 0.0233333 m
    ("initial-rod-beyond-chamber", "set", ["initial.rod_position=0.03"],
     ["initial.rod_position = 0.03", "(-0.0749091, 0.0233333) m", "chamber range"]),
    ("initial-rod-misspelt-reference", "set", ["initial.rod_position=referenc"],
     ["initial.rod_position = 'referenc'", "a number in m or 'reference'"]),
    ("initial-rod-beyond-reach", "set", ["initial.rod_position=-0.1"],
     ["initial.rod_position = -0.1", "(-0.0749091, 0.0233333) m", "reach"]),
    ("unknown-key", "set", ["plant.mas=10"], ["plant.mas", "did you mean plant.mass?",
                                              "a key of [plant]"]),
    ("key-in-wrong-section", "set", ["plant.kb=0.1"], ["plant.kb", "did you mean controller.kb?"]),
    ("set-without-equals", "args", ["simulate", *SHORT, "--set", "plant.mass"],
     ["plant.mass", "KEY=VALUE"]),
    ("unknown-preset", "args", ["simulate", *SHORT, "--preset", "retund"],
     ["preset = 'retund'", "did you mean 'retuned'", "paper, calibrated, retuned"]),
    ("file-unknown-section", "file", "[plnt]\nmass = 10.0\n",
     ["plnt", "did you mean plant?", "a section"]),
    ("file-unknown-preset", "file", 'preset = "papr"\n', ["preset = 'papr'", "'paper'"]),
    ("file-string-for-number", "file", '[plant]\nmass = "10"\n',
     ["plant.mass = '10'", "wrong type", "> 0 and <= 10000 kg"]),
    ("file-float-for-integer", "file", "[simulation]\nlog_every = 1.5\n",
     ["simulation.log_every = 1.5", "an integer >= 1"]),
    ("file-section-not-a-table", "file", "plant = 3\n", ["plant = 3", "a table [plant]"]),
    # the baselines' sub-tables [controller.pid] and [controller.ladrc]
    ("pid-key-misspelt", "set", ["controller.pid.kpp=30"],
     ["controller.pid.kpp", "did you mean controller.pid.kp?", "a key of [controller.pid]"]),
    ("pid-key-flat-spelling", "set", ["controller.pid_kp=30"],
     ["controller.pid_kp", "did you mean controller.pid.kp?"]),
    ("pid-table-set-as-a-value", "set", ["controller.pid=3"],
     ["controller.pid", "[controller.pid] is a table", "controller.pid.kp"]),
    ("file-pid-string-for-number", "file", '[controller.pid]\nkp = "x"\n',
     ["controller.pid.kp = 'x'", "wrong type", "> 0 1/s"]),
    ("file-pid-out-of-range", "file", "[controller.pid]\nkp = -1.0\n",
     ["controller.pid.kp = -1.0", "out of range", "> 0 1/s"]),
    ("file-pid-unknown-key", "file", "[controller.pid]\nkpp = 1.0\n",
     ["controller.pid.kpp", "did you mean controller.pid.kp?"]),
    ("file-pid-table-as-a-value", "file", "[controller]\npid = 3\n",
     ["controller.pid = 3", "a table [controller.pid]"]),
    ("file-flat-pid-key", "file", "[controller]\npid_kp = 20.0\n",
     ["controller.pid_kp", "did you mean controller.pid.kp?"]),
    ("file-syntax-error", "file", "[plant]\nmass = \n", ["not valid TOML", "line 2"]),
    ("file-output-escapes", "file", '[output]\ntimeseries = "../escape.csv"\n',
     ["output.timeseries = '../escape.csv'", "inside the output directory"]),
    ("file-output-absolute", "file", '[output]\ndirectory = "/tmp/elsewhere"\n',
     ["output.directory = '/tmp/elsewhere'", "relative path"]),
    ("file-output-reserved", "file", '[output]\nmetrics = "provenance.json"\n',
     ["output.metrics", "reserved"]),
    ("file-output-clash", "file", '[output]\nmetrics = "timeseries.csv"\n',
     ["output.metrics", "must differ from output.timeseries"]),
    ("file-strict-key", "file", "[controller]\nk3 = 0.9\n[validation]\nstrict = true\n",
     ["controller.backstepping.k3 = 0.9", "> 1 1/s", "stability condition"]),
    ("file-missing", "args", ["simulate", "--scenario", "no/such/file.toml"],
     ["no/such/file.toml", "not found", "an existing TOML file"]),
    ("scenario-and-preset", "args",
     ["simulate", "--scenario", "scenarios/paper.toml", "--preset", "paper"], ["exclusive"]),
    # batch: the same rules as simulate, plus its own options
    ("batch-bad-seeds", "args", ["batch", "--controller", "sf", "--seeds", "3-1"],
     ["--seeds '3-1'", "A <= B"]),
    ("batch-negative-seed", "args", ["batch", "--controller", "sf", "--seeds", "-1"],
     ["--seeds"]),
    ("batch-bad-vary", "args", ["batch", "--controller", "sf", "--vary", "plant.mass"],
     ["--vary 'plant.mass'", "KEY=V1,V2"]),
    ("batch-vary-out-of-range", "args",
     ["batch", "--controller", "sf", "--vary", "plant.mass=10,-1"],
     ["plant.mass = -1.0", "> 0 and <= 10000 kg", "variation plant.mass=-1"]),
    ("batch-vary-unknown-key", "args",
     ["batch", "--controller", "sf", "--vary", "plant.mas=1,2"],
     ["plant.mas", "did you mean plant.mass?", "variation plant.mas=1"]),
    ("batch-scenario-missing", "args",
     ["batch", "--controller", "sf", "--scenario", "no/such/file.toml"],
     ["no/such/file.toml", "not found"]),
    ("batch-strict", "args",
     ["batch", "--controller", "sf", "--set", "controller.backstepping.k3=0.5", "--strict"],
     ["controller.backstepping.k3 = 0.5", "stability condition", "--strict"]),
    # kb = 0.01 m < |z1(0)| = 37.5 mm: refused for a barrier law only (the test below
    # shows sf-noblf runs with it)
    ("batch-kb-below-initial-error", "args",
     ["batch", "--controller", "sf", "--set", "controller.kb=0.01"],
     ["controller.kb = 0.01", "z1(0)", "barrier law of sf"]),
    # the fidelity ladder's keys (docs/fidelity.md)
    ("valve-model-unknown", "set", ["plant.valve_model=spool"],
     ["plant.valve_model = 'spool'", "one of 'paper', 'orifice'"]),
    ("command-limit-negative", "set", ["plant.command_limit=-10"],
     ["plant.command_limit = -10.0", ">= 0 V"]),
    ("orifice-without-rated-flow", "set",
     ["plant.valve_model=orifice", "plant.supply_pressure=14e6", "plant.command_limit=10"],
     ["plant.rated_flow = 0.0", "> 0 m^3/s", "passes nothing"]),
    ("orifice-supply-below-tank", "set",
     ["plant.valve_model=orifice", "plant.supply_pressure=1e5", "plant.tank_pressure=2e5",
      "plant.rated_flow=3e-4", "plant.command_limit=10"],
     ["plant.supply_pressure = 100000.0", "> plant.tank_pressure = 200000.0 Pa"]),
    ("orifice-without-command-limit", "set",
     ["plant.valve_model=orifice", "plant.supply_pressure=14e6", "plant.rated_flow=3e-4"],
     ["plant.command_limit = 0.0",
      "> max(plant.deadband_upper, plant.deadband_lower) = 1.5 V", "full opening"]),
    ("rated-pressure-drop-zero", "set", ["plant.rated_pressure_drop=0"],
     ["plant.rated_pressure_drop = 0.0", "> 0 and <= 1e+09 Pa"]),
    ("spool-bandwidth-negative", "set", ["plant.spool_bandwidth=-100"],
     ["plant.spool_bandwidth = -100.0", ">= 0 and <= 10000 Hz"]),
    ("spool-damping-zero", "set", ["plant.spool_damping=0"],
     ["plant.spool_damping = 0.0", "> 0"]),
    ("clamp-without-relief", "set", ["plant.pressure_clamp=true"],
     ["plant.max_pressure = 0.0", "> plant.min_pressure = 0.0 Pa",
      "1.1 x plant.supply_pressure"]),
    ("initial-pressure-above-relief", "set",
     ["plant.pressure_clamp=true", "plant.max_pressure=5e6"],
     ["initial.pressure_s = 7000000.0", "[0.0, 5000000.0] Pa"]),
    ("relief-below-supply", "set",
     ["plant.valve_model=orifice", "plant.supply_pressure=14e6", "plant.rated_flow=3e-4",
      "plant.command_limit=10", "plant.pressure_clamp=true", "plant.max_pressure=10e6"],
     ["plant.max_pressure = 10000000.0", ">= plant.supply_pressure = 14000000.0 Pa"]),
    ("friction-negative", "set", ["plant.coulomb_friction=-1"],
     ["plant.coulomb_friction = -1.0", ">= 0 and <= 1e+09 N"]),
    ("stribeck-velocity-zero", "set", ["plant.stribeck_velocity=0"],
     ["plant.stribeck_velocity = 0.0", "> 0 m/s"]),
    ("input-kind-unknown", "set", ["input.kind=square"],
     ["input.kind = 'square'", "one of 'constant', 'step', 'sine', 'chirp'"]),
    ("input-frequency-zero", "set", ["input.frequency=0"], ["input.frequency = 0.0", "> 0 Hz"]),
    ("open-loop-continuous", "args",
     ["simulate", *SHORT, "--controller", "open-loop", "--set", "controller.sample_period=0"],
     ["controller.sample_period = 0.0", "> 0 s", "sampler"]),
    ("chirp-starts-after-the-end", "args",
     ["simulate", *SHORT, "--controller", "open-loop", "--set", "input.kind=chirp",
      "--set", "input.start_time=1"],
     ["input.start_time = 1.0", "< simulation.duration = 0.02 s"]),
    ("ladder-bad-set", "args", ["ladder", "--quiet", "--set", "plant.mass=-1"],
     ["plant.mass = -1.0", "> 0 and <= 10000 kg"]),
    ("ladder-unknown-key", "args", ["ladder", "--quiet", "--set", "plant.valve=orifice"],
     ["plant.valve", "did you mean plant.valve_gain or plant.valve_model?"]),
    ("bode-f1-below-f0", "args", ["bode", "--quiet", "--f0", "50", "--f1", "20"],
     ["--f1 20.0", "must exceed --f0 = 50.0 Hz"]),
    ("bode-bad-set", "args", ["bode", "--quiet", "--set", "plant.rated_flow=-1"],
     ["plant.rated_flow = -1.0", ">= 0 and <= 1 m^3/s"]),
    # the keys of the reviewer's metrics, the entrained air, the user's law and the layout
    # version: each refused naming itself and its range
    ("chatter-frequency-zero", "set", ["simulation.chatter_frequency=0"],
     ["simulation.chatter_frequency = 0.0", "> 0 Hz"]),
    # the Nyquist frequency of the plant step: 1 / (2 x 1e-5 s) = 50 000 Hz
    ("chatter-frequency-above-nyquist", "set", ["simulation.chatter_frequency=1e6"],
     ["simulation.chatter_frequency = 1000000.0", "< 50000 Hz"]),
    ("air-fraction-negative", "set", ["plant.air_fraction=-0.1"],
     ["plant.air_fraction = -0.1", ">= 0 and <= 0.2"]),
    ("air-fraction-foam", "set", ["plant.air_fraction=0.5"],
     ["plant.air_fraction = 0.5", ">= 0 and <= 0.2"]),
    ("polytropic-exponent-low", "set", ["plant.polytropic_exponent=0.5"],
     ["plant.polytropic_exponent = 0.5", ">= 1 and <= 1.4"]),
    ("air-with-floor-at-zero", "args", ["simulate", "--quiet", "--preset", "physical-2026a",
                                        "--duration", "0.01", "--set", "plant.air_fraction=0.01"],
     ["plant.min_pressure = 0.0", ">= 1000 Pa", "plant.air_fraction = 0.01"]),
    ("user-law-path-malformed", "set", ["controller.kind=python", "controller.python.path=nope"],
     ["controller.python.path = 'nope'", "package.module:Class"]),
    ("user-law-continuous", "args", ["simulate", "--quiet", "--duration", "0.01",
                                     "--controller", "examples.p_feedforward:PFeedForward",
                                     "--set", "controller.sample_period=0"],
     ["controller.sample_period = 0.0", "> 0 s"]),
    ("schema-version-newer", "file", "schema_version = 9\n",
     ["schema_version = 9", "an integer from 1 to 3"]),
    # the leg, the wearer, the sized valve and the recorded input: each refused naming
    # itself and its range, or the key it needs
    ("load-unknown", "set", ["plant.load=knee"],
     ["plant.load = 'knee'", "one of 'paper', 'leg'"]),
    ("leg-mass-negative", "set", ["leg.mass=-1"], ["leg.mass = -1.0", ">= 0 and <= 10000 kg"]),
    ("leg-com-negative", "set", ["leg.com_distance=-0.1"],
     ["leg.com_distance = -0.1", ">= 0 and <= 10 m"]),
    ("thigh-pitch-beyond-pi", "set", ["leg.thigh_pitch=9"],
     ["leg.thigh_pitch = 9.0", ">= -3.14159 and <= 3.14159 rad"]),
    ("passive-damping-negative", "set", ["leg.passive_damping=-1"],
     ["leg.passive_damping = -1.0", ">= 0"]),
    ("human-kind-unknown", "set", ["human.kind=music"],
     ["human.kind = 'music'", "one of 'none', 'table'"]),
    ("human-without-leg", "set", ["human.kind=table"],
     ["human.kind = 'table'", 'plant.load = "leg"']),
    ("human-periodic-not-bool", "set", ["human.periodic=maybe"],
     ["human.periodic = 'maybe'", "true or false"]),
    ("model-mass-leg-without-leg", "set", ["controller.mass=leg"],
     ["controller.mass = 'leg'", 'plant.load = "leg"']),
    ("null-leakage-negative", "set", ["plant.null_leakage=-1"],
     ["plant.null_leakage = -1.0", ">= 0"]),
    ("null-leakage-on-the-papers-valve", "set", ["plant.null_leakage=1e-6"],
     ["plant.null_leakage = 1e-06", 'plant.valve_model = "orifice"']),
    ("slew-rate-negative", "set", ["plant.spool_slew_rate=-5"],
     ["plant.spool_slew_rate = -5.0", ">= 0"]),
    ("slew-rate-without-spool", "set", ["plant.spool_slew_rate=100"],
     ["plant.spool_slew_rate = 100.0", "plant.spool_bandwidth"]),
    ("input-table-without-file", "args",
     ["simulate", *SHORT, "--controller", "open-loop", "--set", "input.kind=table"],
     ["input.file = ''", "a CSV file with a header row"]),
    ("input-table-start-negative", "set", ["input.table_start=-1"],
     ["input.table_start = -1.0", ">= 0 s"]),
    ("spool-start-beyond-the-limit", "args",
     ["simulate", "--preset", "physical-2026a", "--duration", "0.01", "--set",
      "initial.spool_position=12", "--quiet"],
     ["initial.spool_position = 12.0", "[-10.0, 10.0] V (+-plant.command_limit)"]),
    ("margins-no-points", "args", ["margins", "--quiet", "--points", "0"],
     ["--points", "an integer >= 1 and <= 64"]),
    ("margins-unknown-controller", "args", ["margins", "--quiet", "--controllers", "mpc"],
     ["--controllers 'mpc'", "unknown controller"]),
    ("margins-bad-set", "args", ["margins", "--quiet", "--set", "plant.mass=-1"],
     ["plant.mass = -1.0", "> 0 and <= 10000 kg"]),
    ("margins-user-law", "args", ["margins", "--quiet", "--controllers",
                                  "examples.p_feedforward:PFeedForward"],
     ["--controllers 'examples.p_feedforward:PFeedForward'", "built-in feedback laws",
      "no compiled one-sample map"]),
]


def _run(args, **kw):
    return CliRunner().invoke(main, args, catch_exceptions=False, **kw)


@pytest.fixture
def repo_cwd(monkeypatch):
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    monkeypatch.chdir(root)
    return root


@pytest.mark.parametrize("command", [["simulate", *SHORT], ["batch", "--seeds", "0"]])
def test_unknown_controller_name_is_a_usage_error_listing_the_names(command, tmp_path):
    res = _run([*command, "--controller", "lqr", "--out", str(tmp_path / "out")])
    assert res.exit_code == 2 and "Traceback" not in res.output
    for text in ("--controller", "'lqr'", "'pid'", "'ladrc'", "'sf-dbi'"):
        assert text in res.stderr, res.stderr
    assert not (tmp_path / "out").exists()


def test_table_has_enough_distinct_cases():
    ids = [case[0] for case in BAD_INPUTS]
    assert len(set(ids)) == len(ids) >= 25


@pytest.mark.parametrize("how, payload, expected", [c[1:] for c in BAD_INPUTS],
                         ids=[c[0] for c in BAD_INPUTS])
def test_bad_input_exits_2_naming_key_and_range(how, payload, expected, tmp_path, repo_cwd):
    out = tmp_path / "out"
    if how == "set":
        args = ["simulate", *SHORT, "--out", str(out)]
        for item in payload:
            args += ["--set", item]
    elif how == "file":
        path = tmp_path / "bad.toml"
        path.write_text(payload)
        args = ["simulate", *SHORT, "--scenario", str(path), "--out", str(out)]
    else:
        args = list(payload) + ["--out", str(out)]
    res = _run(args)
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    assert res.stderr.startswith("error: ") or "\nerror: " in res.stderr, res.stderr
    for text in expected:
        assert text in res.stderr, f"{text!r} not in:\n{res.stderr}"
    assert not out.exists(), "nothing may be written for a bad input"
    assert res.stdout == ""


def test_memory_limit_is_the_boundary_the_check_enforces():
    """The duration the memory message allows ("<= N s") is where the check switches,
    to the printed precision (4 digits), and it cannot exceed what the bare arrays
    allow: one random sample a step (8 bytes) and one copy of the log (8 bytes per
    channel every log_every = 100 steps) at 1e5 steps a second need at least
    8 (1e5 + 1e3 N_CHANNELS) bytes per simulated second."""
    import re

    from hydroknee import layout as L
    from hydroknee.validation import check

    def memory_problems(duration):
        return [p for p in check(load(overrides={"simulation.duration": duration}))
                if p.key == "simulation.duration"]

    (problem,) = memory_problems(1e5)
    limit = float(re.match(r"<= ([0-9.e+]+) s", problem.allowed).group(1))
    assert memory_problems(limit * (1 - 1e-3)) == []
    assert len(memory_problems(limit * (1 + 1e-3))) == 1
    assert limit < 2 ** 31 / (8 * (1e5 + 1e3 * L.N_CHANNELS))


def test_several_errors_are_reported_together(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[plant]\nmass = -1.0\nvolume_s = 0.0\nmas = 3\n"
                    "[simulation]\nlog_every = 0\n")
    res = _run(["scenario", "check", str(path), "--set", "controller.kb=-1"])
    assert res.exit_code == 2
    assert "5 problems" in res.stderr
    for key in ("plant.mass", "plant.volume_s", "plant.mas", "simulation.log_every",
                "controller.kb"):
        assert key in res.stderr


def test_cross_checks_skip_keys_already_invalid(repo_cwd):
    # an invalid volume is reported once, not again through the checks that read it
    res = _run(["scenario", "check", "scenarios/paper.toml", "--set", "plant.volume_b=-1"])
    assert res.exit_code == 2
    assert res.stderr.count("plant.volume_b") == 1


def test_warning_without_strict_runs(tmp_path):
    res = _run(["simulate", *SHORT, "--set", "controller.backstepping.k2=0.5"])
    assert res.exit_code == 0, res.output
    assert "warning: controller.backstepping.k2 = 0.5" in res.stderr
    assert json.loads(res.stdout)["stopped_early"] is False


@pytest.mark.parametrize("name", presets.PRESETS)
def test_show_prints_a_complete_scenario_that_loads_back(name, tmp_path):
    res = _run(["scenario", "show", "--preset", name])
    assert res.exit_code == 0, res.output
    path = tmp_path / f"{name}.toml"
    path.write_text(res.stdout)
    loaded = load(path)
    assert loaded.same_configuration(presets.get(name))
    assert loaded.preset == name
    for key in ("[plant]", "[kinematics]", "[reference]", "[disturbance]", "[controller]",
                "[initial]", "[simulation]", "[output]", "[validation]", "[kg]", "[m^3]"):
        assert key in res.stdout
    check = _run(["scenario", "check", str(path), "--study"])
    assert check.exit_code == 0, check.output
    assert loaded.sha256() in check.stdout


def test_show_canonical_form_is_what_is_hashed():
    import hashlib

    res = _run(["scenario", "show", "--preset", "retuned", "--no-comments"])
    assert "#" not in res.stdout
    digest = hashlib.sha256(res.stdout.encode()).hexdigest()
    assert digest == load(preset="retuned").sha256()


def test_check_depends_on_the_controllers(tmp_path):
    path = tmp_path / "noblf.toml"
    path.write_text("[controller]\nbarrier = false\nkb = 0.01\n")
    ok = _run(["scenario", "check", str(path)])
    assert ok.exit_code == 0, ok.output
    assert "sf-noblf" in ok.stdout
    study = _run(["scenario", "check", str(path), "--study"])
    assert study.exit_code == 2
    assert "controller.kb" in study.stderr and "sf, of, sf-nodob, of-nodob" in study.stderr


def test_simulate_writes_a_repeatable_result_directory(tmp_path):
    out = tmp_path / "run"
    res = _run(["simulate", "--controller", "of", *SHORT, "--seed", "3", "--out", str(out)])
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in out.iterdir())
    assert names == ["metrics.json", "provenance.json", "scenario.toml", "timeseries.csv"]
    prov = json.loads((out / "provenance.json").read_text())
    scenario = load(out / "scenario.toml")
    assert prov["scenario_sha256"] == scenario.sha256()
    assert prov["seed"] == 3 == scenario.simulation.seed
    assert prov["controllers"] == ["of"] and scenario.controller_name == "of"
    assert prov["hydroknee_version"]
    assert json.loads((out / "metrics.json").read_text()) == json.loads(res.stdout)
    series = read_csv(out / "timeseries.csv")
    assert series["t"][-1] == pytest.approx(0.02)
    again = tmp_path / "again"
    res2 = _run(["simulate", "--scenario", str(out / "scenario.toml"), "--quiet",
                 "--out", str(again)])
    assert res2.exit_code == 0, res2.output
    assert (again / "timeseries.csv").read_bytes() == (out / "timeseries.csv").read_bytes()
    assert json.loads((again / "provenance.json").read_text())["scenario_sha256"] == \
        prov["scenario_sha256"]


def test_existing_output_needs_force(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    res = _run(["simulate", *SHORT, "--out", str(out)])
    assert res.exit_code == 2
    assert "exists" in res.stderr and "--force" in res.stderr
    assert (out / "keep.txt").read_text() == "precious"
    res = _run(["simulate", *SHORT, "--out", str(out), "--force"])
    assert res.exit_code == 0, res.output
    assert not (out / "keep.txt").exists() and (out / "timeseries.csv").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no staging left behind


def test_output_section_names_files_inside_out(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[output]\ndirectory = "batch/one"\ntimeseries = "data/series.csv"\n'
                    'metrics = "m.json"\n[simulation]\nduration = 0.02\n')
    res = _run(["simulate", "--scenario", str(path), "--quiet", "--out", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    final = tmp_path / "o" / "batch" / "one"
    assert (final / "data" / "series.csv").is_file() and (final / "m.json").is_file()


def test_output_directory_cannot_escape_through_a_symlink(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    root = tmp_path / "o"
    root.mkdir()
    (root / "link").symlink_to(outside)
    path = tmp_path / "s.toml"
    path.write_text('[output]\ndirectory = "link/run"\n')
    res = _run(["simulate", "--scenario", str(path), *SHORT, "--out", str(root)])
    assert res.exit_code == 2
    assert "output.directory" in res.stderr and "outside the output directory" in res.stderr
    assert list(outside.iterdir()) == []


def test_former_section_names_in_set_give_the_same_scenario_with_a_warning():
    new = _run(["scenario", "show", "--set", "simulation.duration=0.5", "--set",
                "kinematics.d1=0.06", "--no-comments"])
    assert new.exit_code == 0, new.output
    assert "duration = 0.5" in new.stdout and "d1 = 0.06" in new.stdout
    old = _run(["scenario", "show", "--set", "sim.duration=0.5", "--set", "linkage.d1=0.06",
                "--no-comments"])
    assert old.exit_code == 0, old.output
    assert old.stdout == new.stdout
    # on the command line a warning is a line of its own, without a source line
    texts = [t for t in old.stderr.splitlines() if t.startswith("warning: ")]
    assert "Warning" not in old.stderr and "common.py" not in old.stderr
    assert any("sim.duration is deprecated" in t and "write simulation.duration" in t
               for t in texts), texts
    assert any("linkage.d1 is deprecated" in t and "write kinematics.d1" in t
               for t in texts), texts


def test_set_reaches_a_baselines_sub_table(tmp_path):
    """--set controller.pid.kp=30 sets config.controller.pid.kp, and the scenario shows it
    in its [controller.pid] table; the rest of that table is the preset's."""
    other = _run(["scenario", "show", "--preset", "retuned-pid", "--set",
                  "controller.ladrc.observer_bandwidth=400"])  # not the law that runs
    assert other.exit_code == 2 and "controller.ladrc.observer_bandwidth" in other.stderr
    res = _run(["scenario", "show", "--preset", "retuned-pid", "--set", "controller.pid.kp=30",
                "--no-comments"])
    assert res.exit_code == 0, res.output
    path = tmp_path / "pid.toml"
    path.write_text(res.stdout)
    cfg = load(path)
    assert cfg.controller.pid.kp == 30.0
    assert cfg.controller.pid.ki == presets.get("retuned-pid").controller.pid.ki
    pid = res.stdout.index("[controller.pid]\n")
    assert res.stdout.index("[controller]\n") < pid < res.stdout.index("[sensor]\n")
    assert "[controller.ladrc]" not in res.stdout
    assert "kp = 30.0\n" in res.stdout[pid:]
    run = _run(["simulate", *SHORT, "--preset", "retuned-pid", "--set", "controller.pid.kp=30",
                "--out", str(tmp_path / "run")])
    assert run.exit_code == 0, run.output
    assert load(tmp_path / "run" / "scenario.toml").controller.pid.kp == 30.0


def test_event_exit_codes_are_distinct():
    codes = list(EVENT_EXIT_CODES.values())
    assert len(set(codes)) == len(codes)
    assert not {0, 1, 2} & set(codes)
    assert EVENT_EXIT_CODES["end_stop_b"] == 3 and EVENT_EXIT_CODES["non_finite"] == 7


def test_batch_is_registered_and_validates():
    assert _run(["batch", "--help"]).exit_code == 0
    res = _run(["batch", "--controller", "sf", "--set", "plant.mass=-1"])
    assert res.exit_code == 2 and "plant.mass" in res.stderr


def test_batch_validates_for_the_controller_it_runs(tmp_path):
    """kb = 0.01 m is below the initial error |z1(0)| = |0 - (-37.5 mm)|, which only the
    barrier laws cannot start from: sf-noblf runs, sf is refused (table above)."""
    res = _run(["batch", "--controller", "sf-noblf", "--set", "controller.kb=0.01",
                *SHORT, "--out", str(tmp_path / "t.csv")])
    assert res.exit_code == 0, res.stderr
    assert (tmp_path / "t.csv").exists()


def test_batch_takes_a_scenario_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('preset = "retuned"\n[plant]\nmass = 12.0\n')
    res = _run(["batch", "--controller", "sf", "--scenario", str(path), *SHORT,
                "--out", str(tmp_path / "t.csv")])
    assert res.exit_code == 0, res.stderr
    written = load(tmp_path / "t.scenario.toml")
    assert written.plant.mass == 12.0 and written.preset == "retuned"
    assert written.plant.valve_gain == presets.get("retuned").plant.valve_gain


def test_batch_takes_scenario_section_names_and_only_physics_keys(tmp_path):
    res = _run(["batch", "--controller", "sf", "--duration", "0.01", "--quiet",
                "--vary", "simulation.log_every=50,100", "--out", str(tmp_path / "t.csv")])
    assert res.exit_code == 0, res.output
    assert len((tmp_path / "t.csv").read_text().splitlines()) == 3
    res = _run(["batch", "--controller", "sf", "--vary", "output.timeseries=a.csv,b.csv"])
    assert res.exit_code == 2 and "output.timeseries" in res.stderr


def test_output_that_is_a_file_or_unwritable_is_refused_before_running(tmp_path):
    target = tmp_path / "old"
    target.write_text("t\n0\n")
    for extra in ([], ["--force"]):
        res = _run(["simulate", *SHORT, "--out", str(target), *extra])
        assert res.exit_code == 2 and "is not a directory" in res.stderr
        assert target.read_text() == "t\n0\n"
    from hydroknee import runner

    with pytest.raises(runner.OutputExistsError, match="not a directory"):
        runner.simulate(load(overrides={"simulation.duration": 0.01}), out=target, force=True)
    assert target.read_text() == "t\n0\n"
    res = _run(["simulate", *SHORT, "--out", str(target / "sub")])
    assert res.exit_code == 2 and "not a directory" in res.stderr
    if os.geteuid() != 0:  # root may write anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        res = _run(["simulate", *SHORT, "--out", str(locked / "run")])
        assert res.exit_code == 2 and "no permission" in res.stderr


def test_out_ending_in_csv_writes_the_series_file_and_its_sidecars(tmp_path):
    target = tmp_path / "runs" / "sf.csv"
    target.parent.mkdir()  # only the output itself is created
    res = _run(["simulate", *SHORT, "--out", str(target)])
    assert res.exit_code == 0, res.stderr
    names = sorted(p.name for p in target.parent.iterdir())
    assert names == ["sf.csv", "sf.metrics.json", "sf.provenance.json", "sf.scenario.toml"]
    series = read_csv(target)
    metrics = json.loads((target.parent / "sf.metrics.json").read_text())
    assert metrics == json.loads(res.stdout)
    assert series["t"][-1] == pytest.approx(metrics["simulated_time"])
    before = target.read_bytes()
    res = _run(["simulate", *SHORT, "--out", str(target)])  # exists: refused, kept
    assert res.exit_code == 2 and "--force" in res.stderr
    assert target.read_bytes() == before
    res = _run(["simulate", *SHORT, "--out", str(target), "--force"])
    assert res.exit_code == 0 and target.read_bytes() == before  # same run, same bytes
    again = tmp_path / "again.csv"  # repeated from its own scenario sidecar
    res = _run(["simulate", "--scenario", str(target.parent / "sf.scenario.toml"),
                "--out", str(again)])
    assert res.exit_code == 0 and again.read_bytes() == before


def test_batch_table_carries_its_scenario_and_provenance(tmp_path):
    """The batch can be repeated exactly from the files beside its table."""
    table = tmp_path / "b.csv"
    res = _run(["batch", "--controller", "of", "--preset", "retuned", "--seeds", "0-1",
                "--vary", "plant.valve_gain=2e-6,3e-6", "--duration", "0.02", "--quiet",
                "--out", str(table)])
    assert res.exit_code == 0, res.stderr
    record = json.loads((tmp_path / "b.provenance.json").read_text())
    assert record["command"] == "batch" and record["seeds"] == [0, 1]
    assert record["scenario"] == "b.scenario.toml"
    from hydroknee.sim.batch import run_batch

    again = run_batch(load(tmp_path / "b.scenario.toml"), "of",
                      seeds=record["seeds"], variations=record["variations"])
    rows = table.read_text().splitlines()[1:]
    header = table.read_text().splitlines()[0].split(",")
    col = header.index("rms_z1")
    assert [float(r.split(",")[col]) for r in rows] == [r.metrics["rms_z1"] for r in again]


# ---- ladder and bode ---------------------------------------------------------------------

def test_ladder_writes_its_table_figure_and_report(tmp_path):
    out = tmp_path / "ladder"
    res = _run(["ladder", "--quiet", "--preset", "physical-2026a", "--duration", "0.05",
                "--out", str(out)])
    assert res.exit_code == 0, res.output
    for name in ("report.md", "metrics.json", "table.csv", "ladder.png", "ladder.pdf",
                 "scenario.toml", "provenance.json", "rungs/1-paper.toml",
                 "rungs/7-sampled.toml"):
        assert (out / name).exists(), name
    metrics = json.loads((out / "metrics.json").read_text())
    assert len(metrics["rows"]) == 7 * 6
    assert json.loads((out / "provenance.json").read_text())["command"] == "ladder"
    # a rung's scenario repeats its runs: the top rung is the physical-2026a preset itself
    assert load(out / "rungs" / "7-sampled.toml").same_configuration(
        presets.get("physical-2026a").model_copy(update={"simulation": presets.get("physical-2026a")
                                                   .simulation.model_copy(
                                                       update={"duration": 0.05})}))
    for line in ("sf:", "of-noblf:"):
        assert line in res.stdout


def test_the_exo_ladder_climbs_to_the_exo_plant(tmp_path):
    """The default preset (physical), and a scenario whose preset is physical, climb the physical preset's eleven
    rungs; the top rung's scenario is the physical preset itself."""
    short = presets.get("physical")
    short = short.model_copy(update={"simulation": short.simulation.model_copy(
        update={"duration": 0.02})})
    out = tmp_path / "physical"
    # no --preset: the default is the physical preset, the hardware plant
    res = _run(["ladder", "--quiet", "--duration", "0.02", "--controllers", "sf",
                "--out", str(out)])
    assert res.exit_code == 0, res.output
    names = ["paper", "leg", "saturation", "orifice", "lap", "spool", "slew", "cavitation",
             "air", "friction", "sampled"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert [r["name"] for r in metrics["rungs"]] == names and len(metrics["rows"]) == 11
    assert load(out / "rungs" / "11-sampled.toml").same_configuration(short)
    assert "from the `physical` preset" in (out / "report.md").read_text()
    scenario = tmp_path / "mine.toml"
    scenario.write_text('preset = "physical"\n[simulation]\nduration = 0.02\n')
    res = _run(["ladder", "--quiet", "--scenario", str(scenario), "--controllers", "sf",
                "--out", str(tmp_path / "mine")])
    assert res.exit_code == 0, res.output
    mine = json.loads((tmp_path / "mine" / "metrics.json").read_text())
    assert [r["name"] for r in mine["rungs"]] == names


def test_bode_writes_the_response(tmp_path):
    out = tmp_path / "bode"
    res = _run(["bode", "--quiet", "--preset", "physical-2026a", "--duration", "0.3", "--f0", "10",
                "--f1", "100", "--out", str(out)])
    assert res.exit_code == 0, res.output
    for name in ("bode.png", "bode.pdf", "response.csv", "timeseries.csv", "scenario.toml",
                 "provenance.json"):
        assert (out / name).exists(), name
    # the scenario it wrote is the chirp experiment: simulate repeats the run bit for bit
    again = tmp_path / "again"
    res2 = _run(["simulate", "--quiet", "--scenario", str(out / "scenario.toml"), "--out",
                 str(again)])
    assert res2.exit_code == 0, res2.output
    assert (again / "timeseries.csv").read_bytes() == (out / "timeseries.csv").read_bytes()


# ---- compare ------------------------------------------------------------------------------

def test_compare_writes_its_table_figures_and_report(tmp_path):
    out = tmp_path / "compare"
    res = _run(["compare", "--quiet", "--preset", "retuned", "--controllers", "sf,pid,ladrc",
                "--seeds", "3-4", "--duration", "0.05", "--set", "controller.sample_period=1e-4",
                "--set", "simulation.settle_time=0.02",
                "--out", str(out)])
    assert res.exit_code == 0, res.output
    for name in ("report.md", "metrics.json", "table.csv", "tracking.png", "tracking.pdf",
                 "sample_rate.png", "sample_rate.pdf", "scenario.toml", "provenance.json",
                 "scenarios/sf.toml", "scenarios/pid.toml", "scenarios/ladrc.toml"):
        assert (out / name).exists(), name
    metrics = json.loads((out / "metrics.json").read_text())
    assert [r["controller"] for r in metrics["table"]] == ["sf", "pid", "ladrc"]
    assert all(r["runs"] == 2 for r in metrics["table"])
    assert metrics["table"][0]["ratio_to_first"] == pytest.approx(1.0)
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["command"] == "compare" and prov["seeds"] == [3, 4]
    # a controller's scenario repeats its first-seed run
    sc = load(out / "scenarios" / "pid.toml")
    assert sc.controller_name == "pid"
    again = simulate(sc, seed=3)
    assert again.metrics["rms_z1"] == metrics["runs"]["pid"][0]["rms_z1"]


def test_compare_runs_every_entry_on_a_table_scenario(tmp_path):
    """compare --scenario: the shipped gait's reference reaches every entry, whichever
    preset its gains come from, and each entry's scenario repeats its run."""
    gait = os.path.join(os.path.dirname(__file__), os.pardir, "scenarios", "gait",
                        "gait-retuned.toml")
    out = tmp_path / "compare"
    res = _run(["compare", "--quiet", "--scenario", gait, "--controllers", "sf,pid",
                "--seeds", "3", "--duration", "0.05", "--set", "simulation.settle_time=0.02",
                "--out", str(out)])
    assert res.exit_code == 0, res.output
    metrics = json.loads((out / "metrics.json").read_text())
    for name in ("sf", "pid"):
        sc = load(out / "scenarios" / f"{name}.toml")
        assert sc.reference.kind == "table" and sc.reference.file.endswith("synthetic_gait.csv")
        again = simulate(sc, seed=3)
        assert again.metrics["rms_z1"] == metrics["runs"][name][0]["rms_z1"]
    both = _run(["compare", "--quiet", "--scenario", gait, "--preset", "retuned",
                 "--out", str(tmp_path / "c2")])
    assert both.exit_code == 2 and "exclusive" in both.stderr


def test_compare_applies_a_scenario_files_sub_tables(tmp_path):
    """A scenario file's [controller.pid] reaches compare's entries key by key, as
    --set controller.pid.kp does (it was once passed on as one value and refused)."""
    scen = tmp_path / "pid.toml"
    scen.write_text('preset = "retuned"\n\n[controller.pid]\nkp = 25.0\n')
    out = tmp_path / "compare"
    res = _run(["compare", "--quiet", "--scenario", str(scen), "--controllers", "pid",
                "--seeds", "3", "--duration", "0.05", "--set",
                "simulation.settle_time=0.02", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert load(out / "scenarios" / "pid.toml").controller.pid.kp == 25.0
    assert presets.get("retuned-pid").controller.pid.kp != 25.0
    # the table says that the gain it ran is not the tuned preset's
    row = json.loads((out / "metrics.json").read_text())["table"][0]
    assert row["preset"] == "retuned-pid, with controller.pid.kp from --set or the scenario"
    assert row["preset"] in (out / "report.md").read_text()
    # the same value as the preset's is not a change: the label is the preset alone
    same = presets.get("retuned-pid").controller.pid.kp
    scen.write_text(f'preset = "retuned"\n\n[controller.pid]\nkp = {same!r}\n')
    res = _run(["compare", "--quiet", "--scenario", str(scen), "--controllers", "pid",
                "--seeds", "3", "--duration", "0.05", "--set",
                "simulation.settle_time=0.02", "--out", str(out), "--force"])
    assert res.exit_code == 0, res.output
    assert json.loads((out / "metrics.json").read_text())["table"][0]["preset"] == "retuned-pid"


@pytest.mark.parametrize("args, expected", [
    (["--controllers", "sf,lqr"], ["'lqr'", "unknown controller", "pid", "ladrc", "sf-dbi"]),
    (["--controllers", "sf,sf"], ["repeated"]),
    (["--set", "controller.pid.ki=-3"], ["controller.pid.ki = -3.0", ">= 0 1/s^2"]),
    (["--seeds", "x"], ["--seeds"]),
    (["--preset", "nope"], ["--preset 'nope'", "retuned", "physical-2026a"]),
    (["--scenario", "/nonexistent/gait.toml"], ["/nonexistent/gait.toml", "not found"]),
    (["--scenario", "/nonexistent/gait.toml", "--preset", "retuned"], ["exclusive"]),
])
def test_compare_bad_input_exits_2(args, expected, tmp_path):
    out = tmp_path / "compare"
    res = _run(["compare", "--quiet", "--duration", "0.01", *args, "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    for text in expected:
        assert text in res.stderr, res.stderr
    assert not out.exists()


def test_ladder_runs_the_baselines_too(tmp_path):
    out = tmp_path / "ladder"
    res = _run(["ladder", "--quiet", "--duration", "0.02", "--controllers", "sf,pid,ladrc",
                "--out", str(out)])
    assert res.exit_code == 0, res.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert {r["controller"] for r in metrics["rows"]} == {"sf", "pid", "ladrc"}
    assert len(metrics["rows"]) == 11 * 3  # the default: the physical preset's eleven rungs
    bad = _run(["ladder", "--quiet", "--controllers", "pid,mpc", "--out", str(tmp_path / "x")])
    assert bad.exit_code == 2 and "'mpc'" in bad.stderr


# ---- the README's recipes -------------------------------------------------------------------

def _readme_command(comment: str) -> list[str]:
    """The README command that follows the comment line starting with ``comment``, its
    continuation lines joined, as an argument list (without the program name)."""
    import shlex

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with open(os.path.join(root, "README.md")) as fh:
        lines = fh.read().splitlines()
    i = next(n for n, line in enumerate(lines) if line.startswith(comment))
    while lines[i].startswith("#"):
        i += 1
    text = ""
    while True:
        text += lines[i].rstrip().removesuffix("\\") + " "
        if not lines[i].rstrip().endswith("\\"):
            break
        i += 1
    argv = shlex.split(text)
    assert argv[0] == "hydroknee"
    return argv[1:]


def test_readme_sampled_data_recipe_runs_and_tracks_as_the_default():
    """The README's sampled-data recipe runs as written (exit 0, no warning) and shows
    what its comment says: the law at 25 kHz, one sample late, on a 1 um encoder tracks
    as the default law sampled at 100 kHz does. Oracle: the limit of a fast sampler, the
    default run of the same controller, gains and horizon; the comment's 0.072 mm is
    that run's settled RMS error to its two digits."""
    args = _readme_command("# sampled-data control")
    assert "controller.sample_period=4e-5" in args and "controller.delay_samples=1" in args
    res = _run([*args, "--quiet"])
    assert res.exit_code == 0, res.output
    assert "warning" not in res.stderr, res.stderr
    metrics = json.loads(res.stdout)
    assert metrics["dt_check"]["error_estimate"] <= 1e-6
    default = simulate(presets.get("retuned").model_copy(update={
        "simulation": presets.get("retuned").simulation.model_copy(update={"duration": 2.0})}), "sf")
    assert default.metrics["rms_z1_settled"] == pytest.approx(7.2e-5, abs=0.05e-5)
    assert metrics["rms_z1_settled"] == pytest.approx(default.metrics["rms_z1_settled"],
                                                      rel=0.01)


def test_fidelity_recipe_repeats_a_rung_of_the_ladder(tmp_path):
    """docs/fidelity.md: "repeat any rung with hydroknee simulate --scenario
    rungs/3-orifice.toml --controller sf". The rung's scenario, as the ladder writes it
    (10 s, the physical-2026a preset's plant step chosen automatically at T = 1e-5 s), runs
    (exit 0); the memory check once assumed the smallest automatic step and refused it
    for 11 GiB."""
    from hydroknee import provenance as prov
    from hydroknee.experiments.ladder import rung_configs
    from hydroknee.scenario import Scenario

    doc = open(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                            "docs", "fidelity.md")).read()
    assert "hydroknee simulate --scenario rungs/3-orifice.toml --controller sf" in doc
    top = presets.get("physical-2026a")
    top = top.model_copy(update={"simulation": top.simulation.model_copy(update={"duration": 10.0})})
    rung = tmp_path / "rungs" / "3-orifice.toml"
    rung.parent.mkdir()
    rung.write_text(prov.scenario_text(Scenario(**dict(rung_configs(top)[2]),
                                                preset="physical-2026a"), "rung 3"))
    res = _run(["simulate", "--scenario", str(rung), "--controller", "sf", "--quiet"])
    assert res.exit_code == 0, res.output
    assert "GiB" not in res.stderr
    metrics = json.loads(res.stdout)
    assert metrics["simulated_time"] == pytest.approx(10.0)
    assert metrics["dt"] == 1e-5


def test_reference_show_shows_the_valve_that_simulate_refuses_as_too_small(tmp_path,
                                                                           repo_cwd):
    """The orifice valve too small for the gait: simulate refuses it and points to
    `hydroknee reference show`, which must then show it (that is when it is needed).
    Oracle: the orifice flow QN x sqrt(dp/dpN) is proportional to the rated flow QN and
    the steady pressures of the margin do not depend on QN (the drops' ratio is tau^2),
    so the margin at QN = 2e-4 m^3/s is the shipped valve's (20 L/min) times
    2e-4 / (20/60000) = 0.6."""
    gait = "scenarios/gait/gait-physical-2026a.toml"
    small = ["--set", "plant.rated_flow=2e-4"]
    refused = _run(["simulate", *SHORT, "--scenario", gait, *small])
    assert refused.exit_code == 2
    assert "plant.supply_pressure" in refused.stderr and "margin >= 1" in refused.stderr
    assert "hydroknee reference show" in refused.stderr
    shown = {}
    for name, extra in (("shipped", []), ("small", small)):
        out = tmp_path / name
        res = _run(["reference", "show", "--scenario", gait, *extra, "--out", str(out)])
        assert res.exit_code == 0, res.output
        shown[name] = json.loads((out / "margins.json").read_text())["flow"]
        shown[name + "-text"] = res.stdout
    for label in ("extend", "retract"):
        assert shown["small"][label]["min_margin"] == pytest.approx(
            shown["shipped"][label]["min_margin"] * 2e-4 / (20 / 60000), rel=1e-9)
    assert shown["small"]["retract"]["min_margin"] < 1.0 < shown["shipped"]["retract"][
        "min_margin"]
    assert "retract: " in shown["small-text"] and "below 1" in shown["small-text"]
    assert "below 1" not in shown["shipped-text"]
    # what it evaluates is still checked: a reference beyond the stroke exits 2
    beyond = _run(["reference", "show", "--scenario", gait, "--set", "reference.offset=120",
                   "--out", str(tmp_path / "beyond")])
    assert beyond.exit_code == 2 and "end stop of chamber s" in beyond.stderr
    assert not (tmp_path / "beyond").exists()


def test_a_radian_table_labelled_degrees_is_warned_about_naming_the_unit(tmp_path,
                                                                         repo_cwd):
    """The shipped gait's flexion in radians (deg x pi/180: 0.07 to 1.05) labelled
    "deg", with an offset of 90 deg that brings it into the linkage's reach: read as
    degrees the knee would move 56 x pi/180 = 0.98 deg. Validation warns naming
    reference.angle_unit (exit 0 for scenario check, 2 under --strict); the same
    column in degrees (span 56 deg) gets no such warning."""
    import math

    rows = [line for line in open("scenarios/gait/synthetic_gait.csv").read().splitlines()
            if line and not line.startswith("#")]
    table = tmp_path / "radians.csv"
    table.write_text("time,knee_flexion\n" + "".join(
        f"{t},{math.radians(float(q))!r}\n" for t, q in (r.split(",") for r in rows[1:])))
    scenario = tmp_path / "radians.toml"
    scenario.write_text('preset = "retuned"\n[reference]\nkind = "table"\n'
                        'file = "radians.csv"\ntime_column = "time"\n'
                        'angle_column = "knee_flexion"\nangle_unit = "deg"\noffset = 90.0\n'
                        'smoothing = 0.0\n[initial]\nrod_position = -0.037\n')
    res = _run(["scenario", "check", str(scenario)])
    assert res.exit_code == 0, res.output
    assert "warning: reference.angle_unit = 'deg'" in res.stderr, res.stderr
    degrees = [float(r.split(",")[1]) for r in rows[1:]]
    span = math.radians(max(degrees) - min(degrees))  # 56.03 deg = 0.978 rad
    assert 0.97 < span < 0.99
    for text in ("look like radians", f"spans {span:.4g}", f"moves {span:.4g} deg",
                 "reference.offset = 90.0 deg"):
        assert text in res.stderr, res.stderr
    strict = _run(["scenario", "check", str(scenario), "--strict"])
    assert strict.exit_code == 2 and "reference.angle_unit" in strict.stderr
    shipped = _run(["scenario", "check", "scenarios/gait/gait-retuned.toml"])
    assert shipped.exit_code == 0 and "angle_unit" not in shipped.stderr


def test_a_laws_warning_appears_where_the_law_runs_and_not_where_it_does_not(tmp_path):
    """The physical-2026a preset's 1 kHz law is close to the sampled loop's bound (k3 T =
    1180 x 1e-3 = 1.18, 0.59 of 2, warned from 0.3): simulate with that law warns;
    the open-loop bode (a chirp, no feedback) and kinematics (nothing runs) do not."""
    warning = "warning: controller.sample_period = 0.001"
    closed = _run(["simulate", *SHORT, "--preset", "physical-2026a", "--controller", "sf"])
    assert closed.exit_code == 0, closed.output
    assert warning in closed.stderr and "0.59 of the bound" in closed.stderr
    bode = _run(["bode", "--quiet", "--preset", "physical-2026a", "--duration", "0.3", "--f0", "10",
                 "--f1", "100", "--out", str(tmp_path / "bode")])
    assert bode.exit_code == 0, bode.output
    # (the plant's own sizing warnings, docs/exoskeleton.md, concern every command)
    assert "warning: controller." not in bode.stderr, bode.stderr
    kin = _run(["kinematics", "--preset", "physical-2026a"])
    assert kin.exit_code == 0, kin.output
    assert "warning: controller." not in kin.stderr, kin.stderr
    # the bode's own experiment is still validated: a chirp above half its sampling rate
    # (applied every plant step, at least T/1024 = 9.8e-7 s: at most 512 kHz) is warned
    fast = _run(["bode", "--quiet", "--preset", "physical-2026a", "--duration", "0.05", "--f0",
                 "10", "--f1", "1e6", "--out", str(tmp_path / "fast")])
    assert "input.frequency_end" in fast.stderr, fast.output


# ---------------------------------------------------------------------------------
# One error style: click's usage errors read like the scenario's, exit 2
# ---------------------------------------------------------------------------------

#: ``error: invalid WHAT:`` then one ``NAME[ = VALUE]: REASON; allowed: ALLOWED`` line.
_STYLE = (r"error: invalid (?P<what>command line|scenario):\n"
          r"  (?P<name>\S+)(?: = (?P<value>.+?))?: (?P<reason>[^;\n]+)(?:; [^\n]*?)?"
          r"; allowed: (?P<allowed>[^\n]+)\n")


@pytest.mark.parametrize("args, what, name, value, reason, allowed", [
    # the option's declared type, read off its click.option(...) in hydroknee.cli
    (["simulate", "--duration", "abc"], "command line", "--duration", "'abc'",
     "not a number", "a number, in s"),
    (["compare", "--duration", "-1", "--out", "x"], "command line", "--duration", "'-1'",
     "out of range", "a number > 0 s"),
    (["batch", "--controller", "sf", "--threads", "0"], "command line", "--threads", "'0'",
     "out of range", "an integer >= 1"),
    (["simulate", "--controller", "lqr"], "command line", "--controller", "'lqr'",
     "unknown value", "one of 'sf', 'of', 'sf-nodob', 'of-nodob', 'sf-noblf', 'of-noblf', "
     "'sf-dbi', 'pid', 'ladrc', 'smc', 'open-loop', or an import path "
     "package.module:Class"),  # law by law, as the registry lists
    (["ladder", "--preset", "paper", "--out", "x"], "command line", "--preset", "'paper'",
     "unknown value", "one of 'retuned', 'physical-2026a', 'physical'"),
    (["ladder"], "command line", "--out", None, "required option of hydroknee ladder, "
     "not given", "a directory"),
    # a scenario key: the records' range (m > 0 kg)
    (["simulate", "--set", "plant.mass=-1"], "scenario", "plant.mass", "-1.0",
     "out of range (m: mass acting on the rod)", "a number > 0 and <= 10000 kg"),
])
def test_option_and_scenario_errors_share_one_style_and_exit_2(args, what, name, value,
                                                               reason, allowed, tmp_path):
    res = CliRunner().invoke(main, args, prog_name="hydroknee")
    assert res.exit_code == 2, res.output
    m = re.fullmatch(_STYLE, res.stderr)
    assert m, res.stderr
    assert (m["what"], m["name"], m["value"], m["reason"], m["allowed"]) == \
        (what, name, value, reason, allowed)
    assert "Usage:" not in res.output and "Traceback" not in res.output


def _commands(group=None, path=()):
    import click

    group = main if group is None else group
    yield path, group
    for name, cmd in group.commands.items():
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, path + (name,))
        else:
            yield path + (name,), cmd


@pytest.mark.parametrize("path", [" ".join(p) for p, _ in _commands()])
def test_every_command_reports_usage_errors_in_the_project_style(path):
    """Each command and group is of the classes that translate click's usage errors (a new
    command declared with plain click.command would fail here)."""
    from hydroknee.cli.common import Command, Group

    cmd = dict((" ".join(p), c) for p, c in _commands())[path]
    assert isinstance(cmd, Group if hasattr(cmd, "commands") else Command)
    # an option no command's resembles (click would suggest --shooting for --no-such-option)
    res = CliRunner().invoke(main, [*path.split(), "--xyzzy"], prog_name="hydroknee")
    assert res.exit_code == 2, res.output
    assert res.stderr == ("error: invalid command line:\n  --xyzzy: no such option "
                          f"of hydroknee{' ' + path if path else ''}; allowed: the options "
                          f"of `hydroknee{' ' + path if path else ''} --help`\n")


# ---------------------------------------------------------------------------------
# compare and ladder run a scenario's own horizon and seed unless an option is given
# ---------------------------------------------------------------------------------

def _short_scenario(tmp_path, duration, seed):
    path = tmp_path / "short.toml"
    path.write_text(f'preset = "retuned"\n\n[simulation]\nduration = {duration!r}\n'
                    f'seed = {seed}\nsettle_time = 0.02\n')
    return path


@pytest.mark.parametrize("options, duration, seeds", [
    ([], 0.04, [5]),                                          # the file's own values
    (["--duration", "0.03", "--seeds", "1,2"], 0.03, [1, 2]),  # the options replace them
])
def test_compare_runs_the_scenarios_horizon_and_seed_unless_given(options, duration, seeds,
                                                                  tmp_path):
    scen = _short_scenario(tmp_path, 0.04, 5)
    out = tmp_path / "compare"
    res = _run(["compare", "--quiet", "--scenario", str(scen), "--controllers", "sf,pid",
                *options, "--out", str(out)])
    assert res.exit_code == 0, res.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["seeds"] == seeds and metrics["duration"] == duration
    for name in ("sf", "pid"):
        assert [m["simulated_time"] for m in metrics["runs"][name]] == \
            pytest.approx([duration] * len(seeds))
    stated = re.search(r"horizon ([0-9.]+) s, .*; seeds ([0-9, ]+)\n",
                       (out / "report.md").read_text())
    assert float(stated[1]) == duration and stated[2] == ", ".join(map(str, seeds))
    assert f"horizon {duration:g} s, seeds {', '.join(map(str, seeds))}" in res.stdout
    prov = json.loads((out / "provenance.json").read_text())
    assert f"--duration {duration!r}" in prov["repeat"]


@pytest.mark.parametrize("options, duration, seed", [
    ([], 0.03, 4),
    (["--duration", "0.02", "--seed", "1"], 0.02, 1),
])
def test_ladder_runs_the_scenarios_horizon_and_seed_unless_given(options, duration, seed,
                                                                 tmp_path):
    scen = _short_scenario(tmp_path, 0.03, 4)
    out = tmp_path / "ladder"
    res = _run(["ladder", "--quiet", "--scenario", str(scen), "--controllers", "sf",
                *options, "--out", str(out)])
    assert res.exit_code == 0, res.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert (metrics["duration"], metrics["seed"]) == (duration, seed)
    for i in range(1, 8):
        rung = load(next((out / "rungs").glob(f"{i}-*.toml")))
        assert (rung.simulation.duration, rung.simulation.seed) == (duration, seed)
    stated = re.search(r"every run ([0-9.]+) s, seed (\d+);", (out / "report.md").read_text())
    assert (float(stated[1]), int(stated[2])) == (duration, seed)
    assert f"horizon {duration:g} s, seed {seed}" in res.stdout


# ---------------------------------------------------------------------------------
# batch: how many runs stopped, and simulate's exit code when every run stopped
# ---------------------------------------------------------------------------------

def test_batch_where_every_run_stops_exits_with_simulates_code(tmp_path):
    """The paper preset's published gains drive the rod out of the linkage's reach at
    0.55 s (README, docs/reproduction.md), whatever the seed: every run of a 0.7 s batch
    stops there, and the batch exits 5 as simulate does, with the table written."""
    out = tmp_path / "b.csv"
    res = _run(["batch", "--controller", "sf", "--quiet", "--duration", "0.7", "--seeds",
                "0-1", "--out", str(out)])
    assert res.exit_code == EVENT_EXIT_CODES["out_of_reach"] == 5, res.output
    summary = json.loads(res.stdout)
    assert (summary["runs"], summary["completed"], summary["stopped"]) == (2, 0, 2)
    assert "2 of 2 runs stopped early (out_of_reach 2); every run stopped" in res.stderr
    assert out.is_file()
    single = _run(["simulate", "--controller", "sf", "--quiet", "--duration", "0.7"])
    assert single.exit_code == res.exit_code


def test_batch_where_some_runs_stop_says_how_many_and_exits_0(tmp_path):
    """The retuned gains with the paper's k3 = 100 and the direction-blind gain g (the earlier
    reconstruction's second finding, docs/reproduction.md: that law diverges) reach kb at 0.27 s; with the direction-aware
    gain the same k3 completes 0.7 s. One of two runs stops: exit 0, counted."""
    res = _run(["batch", "--controller", "sf", "--preset", "retuned", "--quiet", "--duration",
                "0.7", "--vary", "controller.backstepping.k3=100", "--vary",
                "controller.backstepping.direction_aware_gain=true,false"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert (summary["completed"], summary["stopped"]) == (1, 1)
    assert "1 of 2 runs stopped early (barrier_violation 1)" in res.stderr
    assert "every run stopped" not in res.stderr


@pytest.mark.parametrize("events, completed, code", [
    ({}, 3, 0),
    ({"out_of_reach": 1}, 2, 0),                       # some completed: 0
    ({"end_stop_s": 3}, 0, 4),                         # one event: its code
    ({"barrier_violation": 2, "out_of_reach": 1}, 0, 6),  # the event of most runs
    ({"barrier_violation": 1, "out_of_reach": 1}, 0, 5),  # a tie: the lowest code
])
def test_batch_exit_code_rule(events, completed, code):
    from hydroknee.cli.batch import batch_exit_code

    runs = completed + sum(events.values())
    assert batch_exit_code({"runs": runs, "completed": completed, "events": events}) == code



def test_a_start_on_the_reference_follows_a_new_mounting(tmp_path):
    """Moving the physical-2026a preset's cylinder mount by 60 mm (kinematics.d7 + 0.06 m)
    moves x1d(0) by -0.06 m, to -0.0975063 m. The preset starts on the reference and
    runs (z1(0) = 0: the first logged z1 is 0 exactly); the number it once carried,
    copied from reference show, is now 0.06 m off, beyond kb = 0.05 m, and is refused."""
    moved = ["--set", "kinematics.d7=0.28986010399389514"]
    on = _run(["simulate", "--quiet", "--preset", "physical-2026a", "--duration", "0.02", *moved,
               "--out", str(tmp_path / "on")])
    assert on.exit_code == 0, on.output
    series = read_csv(tmp_path / "on" / "timeseries.csv")
    assert series["z1"][0] == 0.0
    assert series["x1"][0] == pytest.approx(-0.03750626337718169 - 0.06, abs=1e-12)
    copied = _run(["simulate", *SHORT, "--preset", "physical-2026a", *moved,
                   "--set", "initial.rod_position=-0.03750626337718169"])
    assert copied.exit_code == 2
    assert "controller.kb = 0.05" in copied.stderr and "0.06 m" in copied.stderr


# ---------------------------------------------------------------------------------
# simulate --plot
# ---------------------------------------------------------------------------------

def test_simulate_plot_writes_the_figure_with_the_results(tmp_path):
    from PIL import Image

    out = tmp_path / "run"
    res = _run(["simulate", "--controller", "sf", *SHORT, "--plot", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "provenance.json",
                                                     "run.png", "scenario.toml",
                                                     "timeseries.csv"]
    with Image.open(out / "run.png") as im:
        assert im.size == (1125, 1425)  # 7.5 x 9.5 in at 150 dpi
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["files"]["figure.png"] == "run.png"
    csv = tmp_path / "sf.csv"
    res = _run(["simulate", "--controller", "sf", *SHORT, "--plot", "--pdf", "--out",
                str(csv)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "sf.png").is_file() and (tmp_path / "sf.pdf").is_file()
    assert (tmp_path / "sf.pdf").read_bytes().startswith(b"%PDF")


@pytest.mark.parametrize("args, expected", [
    (["--plot"], "--plot: the figure is written with the results; give --out"),
    (["--pdf", "--out", "{o}"], "--pdf: the figure's format; give it with --plot"),
])
def test_simulate_plot_needs_an_output(args, expected, tmp_path):
    res = _run(["simulate", *SHORT, *[a.format(o=tmp_path / "x") for a in args]])
    assert res.exit_code == 2 and f"error: {expected}" in res.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_run_figure_draws_kb_the_event_and_the_four_panels():
    """The paper preset's sf leaves the linkage's reach at 0.55 s: the figure's four
    panels (position, error, command, pressures) each mark the event's time, and the
    error panel has +-kb = +-50 mm (Table 1: kb = 0.05)."""
    from matplotlib import pyplot as plt

    from hydroknee.experiments.plotting import run_figure
    from hydroknee.scenario import apply_overrides

    r = simulate(apply_overrides(presets.get("paper"), {"simulation.duration": 0.7}), "sf")
    fig = run_figure(r)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "rod position [mm]", "tracking error $z_1$ [mm]", "valve command [V]",
        "chamber pressure [MPa]"]
    t_event = r.metrics["event"]["time"]
    for ax in fig.axes:
        marks = [ln for ln in ax.lines if ln.get_label().startswith("stopped:")]
        assert len(marks) == 1 and marks[0].get_xdata()[0] == t_event
    levels = sorted(ln.get_ydata()[0] for ln in fig.axes[1].lines if ln.get_linestyle() == "--")
    assert levels == [-50.0, 50.0]
    plt.close(fig)


# ---- a law written in Python (docs/your-controller.md) ---------------------------------------

_USER_LAW = '''
import hashlib
class Hold:
    def __init__(self, params, sample_period):
        self.u = float(params.get("u", 0.0))
    def reset(self, seed):
        pass
    def step(self, t, y):
        if t >= 0.02 and self.u < 0:
            raise RuntimeError("negative hold refused")
        return self.u
'''


def test_simulate_and_batch_take_a_python_law_by_its_import_path(tmp_path, monkeypatch):
    import hashlib

    (tmp_path / "cli_user_law.py").write_text(_USER_LAW)
    monkeypatch.chdir(tmp_path)
    base = ["--preset", "physical-2026a", "--duration", "0.05"]
    res = _run(["simulate", *base, "--controller", "cli_user_law:Hold", "--set",
                "controller.python.params={u = 2.0}", "--out", "run", "--quiet"])
    assert res.exit_code == 0, res.output
    prov = json.loads((tmp_path / "run" / "provenance.json").read_text())
    assert prov["controllers"] == ["cli_user_law:Hold"]
    user = prov["user_controller"]
    assert user["path"] == "cli_user_law:Hold"
    assert user["sha256"] == hashlib.sha256(_USER_LAW.encode()).hexdigest()
    again = load(tmp_path / "run" / "scenario.toml")
    assert again.controller.kind == "python" and again.controller.python.params == {"u": 2.0}
    # the law's failure: the event controller_error, its exit code, the data up to it
    res = _run(["simulate", *base, "--controller", "cli_user_law:Hold", "--set",
                "controller.python.params={u = -1.0}", "--out", "bad.csv", "--quiet"])
    assert res.exit_code == EVENT_EXIT_CODES["controller_error"] == 10
    assert "negative hold refused" in res.output and "t = 0.02" in res.output
    assert read_csv(tmp_path / "bad.csv")["t"][-1] == pytest.approx(0.02)
    res = _run(["batch", *base, "--controller", "cli_user_law:Hold", "--seeds", "0,1",
                "--out", "b.csv", "--quiet"])
    assert res.exit_code == 0, res.output
    rows = (tmp_path / "b.csv").read_text().splitlines()
    assert len(rows) == 3 and "seed" in rows[0]  # a header and one row per seed


def test_one_entry_of_a_python_laws_params_is_set_by_its_dotted_key(tmp_path, monkeypatch):
    """``--set controller.python.params.u=2.0`` sets the entry u of the free table, as
    the inline table {u = 2.0} does; the other entries stay; the value is read as TOML
    (a number here, a string where it is not TOML)."""
    (tmp_path / "cli_user_law.py").write_text(_USER_LAW)
    monkeypatch.chdir(tmp_path)
    base = ["simulate", "--preset", "physical-2026a", "--duration", "0.05", "--controller",
            "cli_user_law:Hold", "--quiet"]
    res = _run([*base, "--set", "controller.python.params={u = 1.0, note = 'x'}", "--set",
                "controller.python.params.u=2.0", "--set", "controller.python.params.tag=fast",
                "--out", "dotted"])
    assert res.exit_code == 0, res.output
    assert load(tmp_path / "dotted" / "scenario.toml").controller.python.params == {
        "note": "x", "tag": "fast", "u": 2.0}
    res = _run([*base, "--set", "controller.python.params={u = 2.0}", "--out", "inline"])
    assert res.exit_code == 0, res.output
    dotted = json.loads((tmp_path / "dotted" / "metrics.json").read_text())
    inline = json.loads((tmp_path / "inline" / "metrics.json").read_text())
    assert dotted["rms_u"] == inline["rms_u"] == pytest.approx(2.0)  # the law holds u
    # a key into a table that is not free stays refused by name
    bad = _run([*base, "--set", "controller.pid.kp.x=1", "--out", "no"])
    assert bad.exit_code == 2 and "controller.pid.kp.x" in bad.stderr


def test_ladder_runs_a_users_law_beside_the_built_ins(tmp_path, monkeypatch):
    """A user's law by its import path climbs the ladder with sf; its row on each rung
    is hydroknee.simulate of that rung's configuration (the rung files the ladder
    writes), and the provenance names its module and hash."""
    from hydroknee.scenario import load as load_scenario_file

    (tmp_path / "cli_user_law.py").write_text(_USER_LAW)
    monkeypatch.chdir(tmp_path)
    res = _run(["ladder", "--quiet", "--duration", "0.03", "--controllers",
                "sf,cli_user_law:Hold", "--set", "controller.python.params.u=0.5",
                "--out", "lad"])
    assert res.exit_code == 0, res.output
    metrics = json.loads((tmp_path / "lad" / "metrics.json").read_text())
    rows = [r for r in metrics["rows"] if r["controller"] == "cli_user_law:Hold"]
    assert len(rows) == 11 and (tmp_path / "lad" / "ladder.png").stat().st_size > 0
    last = max((tmp_path / "lad" / "rungs").glob("*.toml"),
               key=lambda p: int(p.name.split("-", 1)[0]))  # the top rung
    # the rung's file holds the base's law's table; the user's law's params are the --set
    cfg = load_scenario_file(last, overrides={"controller.kind": "python",
                                              "controller.python.path": "cli_user_law:Hold",
                                              "controller.python.params.u": "0.5"}
                             ).with_controller("cli_user_law:Hold")
    direct = simulate(cfg.model_copy(update={"simulation": cfg.simulation.model_copy(
        update={"duration": 0.03})}))
    assert rows[-1]["rms_u"] == direct.metrics["rms_u"] == pytest.approx(0.5)
    prov = json.loads((tmp_path / "lad" / "provenance.json").read_text())
    assert [u["path"] for u in prov["user_controllers"]] == ["cli_user_law:Hold"]


@pytest.mark.parametrize("args, what", [
    (["--controller", "not-a-path"], "unknown value"),
    (["--controller", "a b:C"], "not an import path package.module:Class"),
    (["--controller", "m:C", "--set", "controller.sample_period=0", "--set",
      "simulation.dt=1e-5"], "controller.sample_period"),
    (["--controller", "m:C", "--set", "controller.python.params=3"], "TOML inline table"),
])
def test_a_python_law_given_badly_exits_2(args, what):
    res = _run(["simulate", "--preset", "physical-2026a", "--duration", "0.01", *args])
    assert res.exit_code == 2 and what in res.output, res.output
