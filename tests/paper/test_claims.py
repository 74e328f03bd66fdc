"""The claims C1-C4 decided on hand-made metrics whose verdicts are known."""

import copy

import pytest

from hydroknee.paper.claims import DOB_REDUCTION, TRACKING_FRACTION, evaluate

KB = 0.05


def run(rms_settled, max_abs, first=None, event=None):
    return {"rms_z1_settled": rms_settled, "max_abs_z1": max_abs, "kb": KB,
            "first_violation_time": first, "stopped_early": event is not None,
            "event": None if event is None else {"type": event, "time": 0.5, "state": {}}}


@pytest.fixture
def all_hold():
    """Every claim holds: sf best, of worse, the DOB halves the error, the unconstrained
    laws cross kb early and then settle."""
    metrics = {
        "sf": run(0.002, 0.038), "of": run(0.003, 0.040),
        "sf-nodob": run(0.005, 0.045), "of-nodob": run(0.007, 0.047),
        "sf-noblf": run(0.002, 0.060, first=0.1), "of-noblf": run(0.003, 0.065, first=0.1),
    }
    final = {name: 0.004 for name in metrics}
    return metrics, final


def test_all_claims_hold(all_hold):
    claims = evaluate(*all_hold)
    assert [claims[c]["held"] for c in ("C1", "C2", "C3", "C4")] == [True] * 4


def test_c1_fails_on_a_stopped_run_a_violation_or_poor_tracking(all_hold):
    metrics, final = all_hold
    for name, bad in [("of", run(None, 0.049, event="barrier_violation")),
                      ("sf-nodob", run(0.005, KB)),
                      ("of-nodob", run(TRACKING_FRACTION * KB, 0.047))]:
        m = copy.deepcopy(metrics)
        m[name] = bad
        c1 = evaluate(m, final)["C1"]
        assert not c1["held"] and name in c1["why"]


def test_c2_needs_sf_smallest_and_of_larger(all_hold):
    metrics, final = all_hold
    m = copy.deepcopy(metrics)
    m["of"]["rms_z1_settled"] = 0.0015  # of better than sf
    assert not evaluate(m, final)["C2"]["held"]
    m = copy.deepcopy(metrics)
    m["sf-nodob"]["rms_z1_settled"] = 0.001  # an ablation better than sf
    assert not evaluate(m, final)["C2"]["held"]


def test_c3_threshold_is_a_30_percent_reduction(all_hold):
    metrics, final = all_hold
    m = copy.deepcopy(metrics)
    m["sf-nodob"]["rms_z1_settled"] = m["sf"]["rms_z1_settled"] / (1 - DOB_REDUCTION) * 1.01
    assert evaluate(m, final)["C3"]["held"]
    m["sf-nodob"]["rms_z1_settled"] = m["sf"]["rms_z1_settled"] / (1 - DOB_REDUCTION) * 0.99
    c3 = evaluate(m, final)["C3"]
    assert not c3["held"]
    assert c3["numbers"]["rms_ratio_dob_over_nodob"]["sf"] > 1 - DOB_REDUCTION


def test_c4_needs_a_violation_and_then_settling(all_hold):
    metrics, final = all_hold
    m = copy.deepcopy(metrics)
    m["sf-noblf"] = run(0.002, 0.045)  # never reaches kb
    assert not evaluate(m, final)["C4"]["held"]
    f = dict(final, **{"of-noblf": 0.051})  # still beyond kb in the last second
    c4 = evaluate(metrics, f)["C4"]
    assert not c4["held"] and "did not settle" in c4["why"]


def test_c2_is_not_held_when_a_constrained_run_stopped(all_hold):
    """A stopped run has no settled error: it cannot count as the 'larger' one."""
    metrics, final = all_hold
    m = copy.deepcopy(metrics)
    m["of"] = run(None, 0.049, event="barrier_violation")
    c2 = evaluate(m, final)["C2"]
    assert not c2["held"] and "of stopped early" in c2["why"]


def test_a_horizon_shorter_than_the_settle_time_holds_no_claim_and_says_why(all_hold):
    """No settled window (rms_z1_settled None, a 0.5 s run with a 1 s settle time) and no
    last second after the violation (final window None): C1-C4 are not held, each
    saying that, instead of failing on the missing numbers."""
    metrics, _ = all_hold
    short = {name: dict(m, rms_z1_settled=None, simulated_time=0.5, settle_time=1.0)
             for name, m in metrics.items()}
    claims = evaluate(short, {name: None for name in short})
    assert [claims[c]["held"] for c in ("C1", "C2", "C3", "C4")] == [False] * 4
    assert "sf has no settled error: the run ends at t = 0.5 s" in claims["C1"]["why"]
    assert "no settled error" in claims["C2"]["why"]
    assert "n/a" in claims["C3"]["why"]
    assert "sf-noblf: no last second after the violation" in claims["C4"]["why"]


def test_reproduce_on_a_horizon_shorter_than_the_settle_time_writes_its_report(tmp_path):
    """hydroknee reproduce with simulation.duration = 0.5 s (the settle time is 1 s)
    completes and its report says why no claim holds."""
    from click.testing import CliRunner

    from hydroknee.cli import main

    res = CliRunner().invoke(main, ["reproduce", "--set", "simulation.duration=0.5",
                                    "--no-compare", "--quiet", "--out", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    report = (tmp_path / "r" / "report.md").read_text()
    assert "sf has no settled error: the run ends at t = 0.5 s" in report
