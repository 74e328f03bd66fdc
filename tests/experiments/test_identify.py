"""``hydroknee identify``: recovery of a hidden truth, the calibration of its intervals,
their shrinking with the record's length, a structural mismatch, the linear regime
against ``hydroknee bode``, and the command's refusals.

Oracles: the truth the synthetic records were simulated with (known non-default
values, seeded Gaussian and quantisation noise); the coverage of a 95 % interval
(binomial: at least 16 of 20); the 1/sqrt(N) law of the error of a least-squares
estimate from N independent samples; the hydraulic resonance that ``hydroknee bode``'s
frequency-domain estimate measures on the truth, a second method.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from hydroknee.cli import main
from hydroknee.experiments.excitation import design
from hydroknee.experiments.identify import identify
from hydroknee.experiments.identify_data import read_record, synthetic_record
from hydroknee.experiments.identify_fit import parse_fit
from hydroknee.presets import get
from hydroknee.scenario import Scenario, apply_overrides
from hydroknee.sim.simulate import simulate

RATED = 0.0003333333333333333  # the physical-2026a preset's rated flow [m^3/s]


def experiment(tmp_path, name="input.csv", base=None, kind="multisine", amplitude=3.0,
               band=(1.0, 40.0), duration=1.0, seed=0, offset=None):
    """A designed experiment on the physical-2026a plant (or ``base``) as a scenario."""
    base = base if base is not None else get("physical-2026a")
    d = design(base, kind, amplitude, band, duration, 1000.0, tmp_path / name, seed=seed,
               offset=offset)
    return Scenario(**{**dict(d.config), "preset": "physical-2026a"})


def record(tmp_path, scenario, truth, name="rig.csv", seed=0, resolution=0.0,
           position_noise=1e-6, pressure_noise=1e4):
    """The experiment run on the truth, recorded with noise; read back."""
    run = simulate(apply_overrides(scenario, truth))
    assert not run.stopped_early
    path = tmp_path / name
    synthetic_record(run.series, path, position_resolution=resolution,
                     position_noise=position_noise, pressure_noise=pressure_noise, seed=seed)
    return read_record(str(path))


def sensed(scenario, position_noise=1e-6, pressure_noise=1e4, resolution=0.0):
    return apply_overrides(scenario, {"sensor.position_noise": position_noise,
                                      "sensor.pressure_noise": pressure_noise,
                                      "sensor.position_resolution": resolution})


def test_recovery_of_four_non_default_values_under_noise_and_quantisation(tmp_path):
    """Bulk modulus, rated flow, internal leakage and Coulomb friction, each away from
    the preset's value, recovered within 1 % from the preset's values on a 1 s
    multisine record with a 1 um encoder and 0.5 um / 10 kPa noise."""
    sc = sensed(experiment(tmp_path), 0.5e-6, 1e4, 1e-6)
    truth = {"plant.bulk_modulus": 1.25e9, "plant.rated_flow": 1.15 * RATED,
             "plant.internal_leakage": 3e-13, "plant.coulomb_friction": 55.0}
    rec = record(tmp_path, sc, truth, resolution=1e-6, position_noise=0.5e-6)
    boxes = parse_fit([",".join(truth)], sc)
    ident = identify(sc, rec, boxes)
    r = ident.result
    for b, v in zip(r.boxes, r.values):
        assert v == pytest.approx(truth[b.key], rel=0.01), b.key
    assert 0.7 < r.scale < 1.5  # the residuals are the noise
    assert all(p > 99.0 for p in ident.fit_percent.values())


def test_multiple_shooting_recovers_the_truth_from_segments(tmp_path):
    """Four segments of 0.25 s, each started from the measured state (fitted alongside,
    after a lead-in for the spool): the same truth within 1 %, the residuals at the
    noise, and several starts tried."""
    sc = sensed(experiment(tmp_path))
    truth = {"plant.bulk_modulus": 1.25e9, "plant.rated_flow": 1.15 * RATED}
    rec = record(tmp_path, sc, truth)
    ident = identify(sc, rec, parse_fit([",".join(truth)], sc), shooting="multiple:0.25",
                     starts=2)
    r = ident.result
    for b, v in zip(r.boxes, r.values):
        assert v == pytest.approx(truth[b.key], rel=0.01), b.key
    assert 0.7 < r.scale < 1.5 and len(r.starts) == 2
    assert {s["segment"] for s in r.states} == {0, 1, 2, 3}


def test_the_intervals_cover_the_truth_in_at_least_16_of_20_noise_draws(tmp_path):
    """A 95 % interval holds the truth in 19 of 20 draws on average; at least 16 of 20
    (P(X <= 15) = 0.3 % for X ~ B(20, 0.95)). Two parameters, a 0.4 s record, the
    scenario at the truth (the fit starts there and moves to each draw's optimum);
    benchmarks/identify.py --coverage runs a longer version."""
    sc = sensed(experiment(tmp_path, duration=0.4, band=(2.5, 40.0)))
    truth = {"plant.bulk_modulus": 1.25e9, "plant.rated_flow": 1.15 * RATED}
    sc = apply_overrides(sc, truth)
    boxes = parse_fit([",".join(truth)], sc)
    hits = np.zeros(2, dtype=int)
    for seed in range(20):
        rec = record(tmp_path, sc, {}, name=f"rig{seed}.csv", seed=seed)
        r = identify(sc, rec, boxes, max_nfev=10).result
        hits += [lo <= truth[b.key] <= hi for b, (lo, hi) in zip(r.boxes, r.intervals)]
    assert np.all(hits >= 16), hits


def test_the_error_shrinks_like_one_over_the_root_of_the_record_length(tmp_path):
    """The RMS error of the fitted bulk modulus over 10 noise draws on a 0.25 s
    multisine record and on the same period repeated four times (1 s): for N
    independent samples of a periodic excitation the ratio is sqrt(4) = 2; accepted
    1.4 to 2.9 (10 draws give each RMS to about +-22 %)."""
    from hydroknee.experiments.excitation import write_input

    truth = {"plant.bulk_modulus": 1.25e9}
    short = sensed(apply_overrides(experiment(tmp_path, duration=0.25, band=(4.0, 40.0)),
                                   truth))
    rows = np.loadtxt(short.input.file, delimiter=",", skiprows=1)
    write_input(tmp_path / "tiled.csv", np.arange(4 * len(rows)) * 1e-3,
                np.tile(rows[:, 1], 4))
    long = apply_overrides(short, {"input.file": str(tmp_path / "tiled.csv"),
                                   "simulation.duration": 1.0})
    errors = {}
    for label, sc in (("short", short), ("long", long)):
        boxes = parse_fit(["plant.bulk_modulus"], sc)
        e = []
        for seed in range(10):
            rec = record(tmp_path, sc, {}, name=f"r-{label}-{seed}.csv", seed=100 + seed)
            e.append(identify(sc, rec, boxes, max_nfev=6).result.values[0] / 1.25e9 - 1)
        errors[label] = math.sqrt(np.mean(np.square(e)))
    ratio = errors["short"] / errors["long"]
    assert 1.4 < ratio < 2.9, errors


def test_a_lower_rung_fitted_to_the_top_rung_shows_in_residuals_and_validation(tmp_path):
    """The physical-2026a plant's record (spool lag, friction) fitted with the plant without
    spool dynamics and friction: its residuals are far above the noise and its fit on
    a second record drops below that of the right structure."""
    sc = sensed(experiment(tmp_path))
    other = sensed(experiment(tmp_path, name="other.csv", kind="chirp", band=(1.0, 30.0),
                              duration=1.0))
    rec = record(tmp_path, sc, {})
    val = record(tmp_path, other, {}, name="val.csv", seed=5)
    keys = ["plant.bulk_modulus,plant.rated_flow"]
    right = identify(sc, rec, parse_fit(keys, sc), validate=val)
    lower = apply_overrides(sc, {"plant.spool_bandwidth": 0.0, "plant.coulomb_friction": 0.0,
                                 "plant.stribeck_friction": 0.0})
    wrong = identify(lower, rec, parse_fit(keys, lower), validate=val)
    assert right.result.scale < 1.5 < 5 * right.result.scale < wrong.result.scale
    assert right.validation.fit["x1"] > 99.0
    assert wrong.validation.fit["x1"] < right.validation.fit["x1"] - 2.0


def test_the_fitted_linear_plant_has_the_resonance_bode_measures_on_the_truth(tmp_path):
    """The paper's valve without deadband, a small chirp about mid-stroke: the fitted
    kv and bulk modulus put the peak of hydroknee bode's estimate (frequency domain, on
    the fitted scenario) within 2 % of its peak on the truth."""
    from hydroknee.experiments.bode import run_bode

    base = apply_overrides(get("paper"), {"plant.deadband_upper": 0.0,
                                          "plant.deadband_lower": 0.0,
                                          "plant.internal_leakage": 0.0,
                                          "plant.external_leakage": 0.0})
    truth = {"plant.bulk_modulus": 1.3e9, "plant.valve_gain": 3.6e-5}
    sc = sensed(experiment(tmp_path, base=base, kind="chirp", amplitude=0.05,
                           band=(20.0, 400.0), duration=1.0, offset=0.0), 1e-7, 1e3)
    rec = record(tmp_path, sc, truth, position_noise=1e-7, pressure_noise=1e3)
    ident = identify(sc, rec, parse_fit([",".join(truth)], sc))

    def peak(cfg):
        b = run_bode(cfg, f0=50.0, f1=500.0, amplitude=0.05, offset=0.0, duration=2.0)
        return b.f[int(np.argmax(np.abs(b.H)))]

    true_peak = peak(apply_overrides(base, truth))
    fitted = {b.key: float(v) for b, v in zip(ident.result.boxes, ident.result.values)}
    assert peak(apply_overrides(base, fitted)) == pytest.approx(true_peak, rel=0.02)
    assert peak(base) != pytest.approx(true_peak, rel=0.05)  # the nominal plant does not


# ---- the command -------------------------------------------------------------------------

def _files(tmp_path, duration=0.5):
    """An experiment's scenario file and a record of it, as the docs make them."""
    runner = CliRunner()
    res = runner.invoke(main, ["experiment", "--preset", "physical-2026a", "--duration",
                               str(duration), "--band", "4:40", "--out",
                               str(tmp_path / "exp")])
    assert res.exit_code == 0, res.output
    sc = Scenario(**{**dict(experiment(tmp_path, duration=duration, band=(4.0, 40.0))),
                     "preset": "physical-2026a"})
    rec = tmp_path / "rig.csv"
    run = simulate(apply_overrides(sc, {"plant.bulk_modulus": 1.2e9}))
    synthetic_record(run.series, rec, position_resolution=1e-6, pressure_noise=1e4)
    return str(tmp_path / "exp" / "experiment.toml"), str(rec)


def test_identify_writes_its_result_directory(tmp_path):
    toml, rec = _files(tmp_path)
    out = tmp_path / "fit"
    res = CliRunner().invoke(main, ["identify", "--data", rec, "--scenario", toml, "--fit",
                                    "plant.bulk_modulus", "--validate", rec, "--out", str(out),
                                    "--quiet"])
    assert res.exit_code == 0, res.output
    assert {p.name for p in out.iterdir()} == {
        "fit.json", "report.md", "fitted.toml", "residuals.png", "validation.png",
        "scenario.toml", "provenance.json"}
    fit = json.loads((out / "fit.json").read_text())
    (p,) = fit["parameters"]
    assert p["key"] == "plant.bulk_modulus" and p["interval_95"][0] < 1.2e9 < p["interval_95"][1]
    from hydroknee.scenario import load

    assert load(str(out / "fitted.toml")).plant.bulk_modulus == pytest.approx(p["value"])
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["command"] == "identify" and prov["data"]["file"] == rec
    # an existing output is refused, untouched
    before = {q.name: q.read_bytes() for q in out.iterdir()}
    again = CliRunner().invoke(main, ["identify", "--data", rec, "--scenario", toml, "--fit",
                                      "plant.bulk_modulus", "--out", str(out), "--quiet"])
    assert again.exit_code == 2 and "exists" in again.output and "--force" in again.output
    assert {q.name: q.read_bytes() for q in out.iterdir()} == before


def test_a_parameter_the_record_does_not_move_exits_3_named(tmp_path):
    """plant.valve_gain does not enter the orifice valve's flow: its column is zero."""
    toml, rec = _files(tmp_path)
    out = tmp_path / "fit"
    res = CliRunner().invoke(main, ["identify", "--data", rec, "--scenario", toml, "--fit",
                                    "plant.bulk_modulus,plant.valve_gain", "--out", str(out),
                                    "--quiet"])
    assert res.exit_code == 3, res.output
    assert "not identifiable from this record: plant.valve_gain: does not move" in res.output
    assert "plant.bulk_modulus:" not in res.output
    assert "orifice valve does not use it" in res.output
    assert not out.exists()


@pytest.mark.parametrize("args, expected", [
    (["--fit", "plant.no_such_key"], ["--fit", "'plant.no_such_key' is not a number"]),
    (["--fit", "plant.bulk_modulus=2e9:1e9"], ["--fit", "not a box"]),
    (["--fit", "plant.bulk_modulus=-1:1e9:log"], ["--fit", "not a box"]),
    (["--fit", "plant.bulk_modulus=1:1e11"], ["plant.bulk_modulus = 100000000000.0"]),
    (["--fit", "plant.air_fraction"], ["plant.air_fraction is 0.0 in the scenario",
                                       "give its box"]),
    (["--fit", "plant.mass", "--channel", "x1=position"], ["--channel x1 = 'position'",
                                                           "no column 'position'"]),
    (["--fit", "plant.mass", "--channel", "x9=x1"], ["unknown channel 'x9'"]),
    (["--fit", "plant.mass", "--channel", "x1=x1:inch"], ["unknown unit 'inch'"]),
    (["--fit", "plant.mass", "--channel", "x1=x1:mm:-3"], ["bad SIGMA '-3'"]),
    (["--fit", "plant.mass", "--shooting", "multiple:0"], ["--shooting 'multiple:0'"]),
    (["--fit", "plant.mass", "--shooting", "multiple:0.1", "--channel", "x1=x1"],
     ["needs x1, Pb and Ps"]),
])
def test_bad_input_exits_2_naming_the_key_and_writes_nothing(tmp_path, args, expected):
    toml, rec = _files(tmp_path)
    out = tmp_path / "fit"
    res = CliRunner().invoke(main, ["identify", "--data", rec, "--scenario", toml, *args,
                                    "--out", str(out), "--quiet"])
    assert res.exit_code == 2, res.output
    for part in expected:
        assert part in res.output, (part, res.output)
    assert "Traceback" not in res.output and not out.exists()


def test_a_bad_record_exits_2_naming_column_and_row(tmp_path):
    toml, rec = _files(tmp_path)
    lines = open(rec).read().splitlines()
    cells = lines[5].split(",")
    cells[2] = "oops"
    lines[5] = ",".join(cells)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "fit"
    res = CliRunner().invoke(main, ["identify", "--data", str(bad), "--scenario", toml,
                                    "--fit", "plant.mass", "--out", str(out), "--quiet"])
    assert res.exit_code == 2
    assert "column 'x1', row 5 (line 6): 'oops' is not a finite number" in res.output
    gap = tmp_path / "gap.csv"
    lines = open(rec).read().splitlines()
    gap.write_text("\n".join(lines[:21] + lines[22:]) + "\n")  # sample 21 missing
    res = CliRunner().invoke(main, ["identify", "--data", str(gap), "--scenario", toml,
                                    "--fit", "plant.mass", "--out", str(out), "--quiet"])
    assert res.exit_code == 2 and "evenly spaced" in res.output and "row 21" in res.output
    assert not out.exists()
