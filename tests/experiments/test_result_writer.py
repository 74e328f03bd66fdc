"""A result's report, figures and files are formatting of what the analysis stored: once
an analysis has run, writing its result calls no physics.

Oracle: each analysis's result is written twice, once as is and once with every physics
and analysis function of the package (the flow margin, the valve's gains, the reference
and the linkage, the simulator, validation, the step chooser, the Bode estimate, the
comparison's statistics, the claims) replaced, wherever it was imported, by one that
raises. Both writes must succeed and give the same bytes, file by file.
"""

from __future__ import annotations

import sys

import pytest

from hydroknee.result import write_result
from hydroknee.scenario import load

#: (module, function) of the physics and the analyses a writer must not call.
PHYSICS = [
    ("hydroknee.flow", "flow_margin"),
    ("hydroknee.plant.servo_valve", "model_valve_gain"),
    ("hydroknee.plant.servo_valve", "linearised_flow_gains"),
    ("hydroknee.plant.servo_valve", "expected_load_force"),
    ("hydroknee.plant.linkage", "geometry"),
    ("hydroknee.plant.linkage", "rod_from_angle"),
    ("hydroknee.plant.cylinder", "stroke_limits"),
    ("hydroknee.reference_table", "initial_rod_state"),
    ("hydroknee.reference_table", "knee_reference_series"),
    ("hydroknee.sim.batch", "simulate_many"),
    ("hydroknee.sim.packing", "pack"),
    ("hydroknee.sim.simulate", "resolve_step"),
    ("hydroknee.api", "simulate"),
    ("hydroknee.validation", "check"),
    ("hydroknee.paper.claims", "evaluate"),
    ("hydroknee.paper.claims", "final_window_max"),
    ("hydroknee.experiments.bode", "estimate_response"),
    ("hydroknee.experiments.bode", "model_response"),
    ("hydroknee.experiments.compare", "table_rows"),
    ("hydroknee.experiments.compare", "rate_rows"),
    ("hydroknee.paper.reproduce", "is_paper_study"),
    ("hydroknee.paper.fig10_sample_rate", "run_rates"),
    ("hydroknee.stats", "mean_interval"),
    ("hydroknee.stats", "wilson_interval"),
]


def _forbid_physics(monkeypatch) -> int:
    """Replace every function of :data:`PHYSICS`, in every loaded hydroknee module that
    holds it, by one that raises; return how many places were patched."""
    import importlib

    originals = {}
    for module, name in PHYSICS:
        originals[id(getattr(importlib.import_module(module), name))] = f"{module}.{name}"
    patched = 0
    for mod_name, module in list(sys.modules.items()):
        if not mod_name.startswith("hydroknee") or module is None:
            continue
        for attr, value in list(vars(module).items()):
            if callable(value) and id(value) in originals:
                def forbidden(*a, _name=originals[id(value)], **kw):
                    raise AssertionError(f"the writer called {_name}")
                monkeypatch.setattr(module, attr, forbidden)
                patched += 1
    return patched


def _files(root):
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def _same_without_physics(build, tmp_path, monkeypatch):
    """Write ``build()`` as is, then with the physics forbidden; the same bytes."""
    write_result(build(), tmp_path / "a")
    with monkeypatch.context() as m:
        assert _forbid_physics(m) >= len(PHYSICS)
        write_result(build(), tmp_path / "b")
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert a.keys() == b.keys() and a  # something was written
    for name in a:
        assert a[name] == b[name], name
    return a


def test_the_forbidding_catches_a_call_of_the_physics(monkeypatch):
    """The oracle itself: with the physics forbidden, computing a flow margin fails."""
    from hydroknee.experiments import ladder

    with monkeypatch.context() as m:
        _forbid_physics(m)
        with pytest.raises(AssertionError, match="flow_margin"):
            ladder.flow_margin(load(preset="physical-2026a"))


def test_the_ladders_report_reads_the_result_only(tmp_path, monkeypatch):
    from hydroknee.experiments.ladder import ladder_result, run_ladder

    result = run_ladder("physical-2026a", duration=0.01, controllers=("sf", "pid"))
    files = _same_without_physics(lambda: ladder_result(result), tmp_path, monkeypatch)
    report = files["report.md"].decode()
    assert "## Flow margin of the top rung's valve" in report
    assert f"{result.model_kv[-1]:.4g} m^3/(s V)" in report


def test_the_comparisons_report_reads_the_result_only(tmp_path, monkeypatch):
    from hydroknee.experiments.compare import compare_result, run_compare

    result = run_compare("retuned", ("sf", "pid"), seeds=(1, 2), duration=0.05,
                         overrides={"simulation.settle_time": 0.02})
    files = _same_without_physics(lambda: compare_result(result), tmp_path, monkeypatch)
    assert "scenarios/pid.toml" in files and "series.parquet" in files


def test_the_studys_report_reads_the_result_only(tmp_path, monkeypatch):
    from hydroknee.paper.reproduce import reproduction_result, run_reproduction

    study = run_reproduction("physical-2026a", load(preset="physical-2026a", overrides={
        "simulation.duration": 0.05}), compare=False)
    files = _same_without_physics(lambda: reproduction_result(study, compare=False),
                                  tmp_path, monkeypatch)
    # the rod starts on the reference: the number the analysis resolved, x1d(0)
    assert 'x1 = -37.5063 mm (x1d(0): initial.rod_position = "reference")' in \
        files["report.md"].decode()


def test_the_bode_result_reads_the_result_only(tmp_path, monkeypatch):
    from hydroknee.experiments.bode import bode_result, run_bode

    result = run_bode(load(preset="physical-2026a"), f0=10.0, f1=100.0, duration=0.3)
    _same_without_physics(lambda: bode_result(result), tmp_path, monkeypatch)


@pytest.mark.parametrize("which", ["reference", "kinematics"])
def test_the_reference_and_kinematics_figures_read_the_summary_only(which, tmp_path,
                                                                   monkeypatch):
    from hydroknee.experiments.reference_show import (kinematics_result, reference_result,
                                                      reference_summary)

    scenario = load(preset="physical-2026a")
    summary = reference_summary(scenario)
    build = reference_result if which == "reference" else kinematics_result
    files = _same_without_physics(lambda: build(scenario, summary), tmp_path, monkeypatch)
    assert f"{which}.png" in files
