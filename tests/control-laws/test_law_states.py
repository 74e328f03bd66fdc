"""Each built-in law declares its states once (hydroknee.control.declaration.State, in
Law.states), and what a run logs of them and where they start come from those
declarations: checked against a run (its columns, and the PID's and the sliding mode's
integral recomputed by hand from the logged error) and against the source (no module
outside a law's own names its states)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np
import pytest

import hydroknee
from hydroknee import layout as L
from hydroknee import presets
from hydroknee.sim.simulate import simulate  # unvalidated: the ideal sensor at 10 kHz for every law
from hydroknee.control import registry
from hydroknee.control.declaration import Law, State
from hydroknee.params import ALL_CONTROLLERS, with_controller
from hydroknee.scenario import apply_overrides
from hydroknee.sim.packing import initial_state
from hydroknee.sim.results import CSV_COLUMNS, column_description, column_unit

ROOT = Path(hydroknee.__file__).parent
T = 1e-4


def _ideal(name: str, **extra):
    """The retuned preset under ``name`` sampled at 10 kHz, with an ideal position sensor,
    one log row per sample and 50 ms."""
    return apply_overrides(with_controller(presets.get("retuned"), name), {
        "controller.sample_period": T, "simulation.dt": 1e-5, "simulation.log_every": 10,
        "simulation.duration": 0.05, "sensor.position_resolution": 0.0,
        "sensor.position_noise": 0.0, "sensor.pressure_noise": 0.0, **extra})


@pytest.mark.parametrize("name", [n for n in ALL_CONTROLLERS])
def test_a_runs_columns_are_the_shared_ones_and_its_laws_logged_states(name):
    """The columns are CSV_COLUMNS, then <kind>.<state> for each state the running law
    declares logged (the PID's three, the LADRC's two, the sliding mode's one, none for
    the backstepping law and the open-loop controller), each with its declared unit."""
    r = simulate(_ideal(name), name)
    kind = ALL_CONTROLLERS[name]["kind"]
    expected = {"pid": ["pid.integral", "pid.error_rate", "pid.last_error"],
                "ladrc": ["ladrc.z1", "ladrc.z2"], "smc": ["smc.integral"]}.get(kind, [])
    if name == "open-loop":
        expected = []
    assert list(r.series) == [*CSV_COLUMNS, *expected]
    units = {"pid.integral": "m s", "pid.error_rate": "m/s", "pid.last_error": "m",
             "ladrc.z1": "m", "ladrc.z2": "m/s", "smc.integral": "m s"}
    for column in expected:
        assert column_unit(column) == units[column]
        assert column_description(column) == registry.STATE_COLUMNS[column].description
    assert list(r.to_pandas().columns) == [k for k in r.series if k != "t"]


def _sampled_rows(r):
    """The rows at a sample (all but the final one, which the run logs after its last
    sample) and the error x1d - x1m of each, the sensor being ideal."""
    e = -np.asarray(r.series["z1"])[:-1]
    return e, {k: np.asarray(v)[:-1] for k, v in r.series.items()}


@pytest.mark.parametrize("name", ["pid", "smc"])
def test_the_logged_integral_is_the_sum_of_the_logged_error_times_T(name):
    """Forward Euler, I <- I + T e, summed by hand over the logged errors (one row per
    sample, after the sample): without anti-windup and with an ideal sensor the logged
    integral is that sum; the PID's last error is the row's error."""
    key = f"controller.{name}.anti_windup"
    r = simulate(_ideal(name, **{key: False}), name)
    assert not r.stopped_early
    e, s = _sampled_rows(r)
    by_hand = np.zeros_like(e)
    acc = 0.0
    for k, ek in enumerate(e):
        acc = acc + T * ek
        by_hand[k] = acc
    np.testing.assert_allclose(s[f"{name}.integral"], by_hand, rtol=1e-12, atol=1e-18)
    assert np.any(by_hand != 0.0)
    if name == "pid":
        np.testing.assert_array_equal(s["pid.last_error"], e)


def test_the_ladrc_observer_state_follows_the_rod():
    """The ESO's logged z1 estimates the rod position: once its transient has passed (the
    double pole at 200 rad/s, 5 ms; it starts at the first measurement), it stays within
    0.2 mm of the logged x1 (about 0.1 mm, the module ladrc says); z2, the velocity it attributes to the disturbance, is
    finite."""
    r = simulate(_ideal("ladrc"), "ladrc")
    z1, x1 = np.asarray(r.series["ladrc.z1"]), np.asarray(r.series["x1"])
    t = np.asarray(r.series["t"])
    assert np.max(np.abs(z1 - x1)[t >= 0.025]) < 2e-4
    assert np.all(np.isfinite(r.series["ladrc.z2"]))


def test_the_initial_state_is_every_laws_declared_initial_values():
    """The controller's block starts at the declared values: the high-gain observer's w1
    at the rod with initial.observer = "rod", the weights at controller.backstepping.initial_weight,
    as many as controller.backstepping.rbf_nodes; a PID's states at 0."""
    from hydroknee.control import law, pid
    cfg = apply_overrides(presets.get("retuned"), {"initial.observer": "rod",
                                                   "controller.backstepping.initial_weight": 0.25,
                                                   "controller.backstepping.rbf_nodes": 7})
    X = initial_state(cfg)
    assert X.shape == (L.X_LAW0 + 6 + 7,)
    assert X[law.W1] == X[L.XP] and X[law.ZHAT] == 0.0 and X[law.W2] == 0.0
    assert np.all(X[law.W0:] == 0.25)
    X = initial_state(with_controller(cfg, "pid"))
    assert X[pid.PID_XI] == X[pid.PID_XD] == X[pid.PID_XE] == 0.0


def test_a_declaration_with_overlapping_or_scattered_states_is_refused():
    kw = dict(kind="x", code=9, slots=0, summary="", module="m", record=None,
              controllers={}, styles={}, pack=lambda c, T: {})
    Law(states=(State("a", "m", 0, ""), State("b", "m", 1, "")), **kw)
    with pytest.raises(ValueError, match="overlap"):
        Law(states=(State("a", "m", 0, ""), State("b", "m", 0, "")), **kw)
    with pytest.raises(ValueError, match="named alike"):
        Law(states=(State("a", "m", 0, ""), State("a", "m", 1, "")), **kw)
    with pytest.raises(ValueError, match="consecutive"):
        Law(states=(State("a", "m", 0, "", logged=True), State("b", "m", 2, "", logged=True)),
            **kw)


def _constant_names(module: str) -> set[str]:
    """The module-level names a law module binds to its states' indices: the targets of
    the assignment whose value reads ``STATES``."""
    tree = ast.parse((ROOT / "control" / f"{module}.py").read_text())
    names = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and "STATES" in ast.unparse(node.value) \
                and not any(isinstance(t, ast.Name) and t.id == "STATES" for t in node.targets):
            for target in node.targets:
                if isinstance(target, ast.Name) and target.id == "LAW":
                    continue
                names.update(n.id for n in ast.walk(target) if isinstance(n, ast.Name))
    return names


#: The backstepping law's front ends outside hydroknee.control, which read its states by
#: the indices its module names: the real-time controller, python-control's system, the
#: solve_ivp cross-check's error scales, the margins' linearisation, and the closed loop,
#: whose shared column W_norm is the norm of its weights.
BACKSTEPPING_READERS = ["experiments/margins.py", "interop/python_control.py", "realtime.py",
                        "sim/closed_loop.py", "sim/scipy_path.py"]


@pytest.mark.parametrize("module", ["law", "pid", "ladrc", "smc"])
def test_no_module_outside_a_laws_own_names_its_states(module):
    """A law's states' indices are named in its module only (layout names none of them),
    and neither the results' columns, the initial state nor the log spell a state's
    name: they read the declarations. The backstepping law's indices are read by its own
    front ends, listed here."""
    names = _constant_names(module)
    kind = {"law": "backstepping"}.get(module, module)
    assert len(names) == sum(1 for _ in registry.LAWS[kind].states)
    for name in names:
        assert not hasattr(L, name)
    word = re.compile(r"\b(" + "|".join(sorted(names)) + r")\b")
    naming = sorted(p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*.py")
                    if p.relative_to(ROOT).as_posix() != f"control/{module}.py"
                    and word.search(p.read_text()))
    assert naming == (BACKSTEPPING_READERS if module == "law" else [])
    # a state's name (but a shared column's, such as the tracking error z1) or its column
    states = [x.name for x in registry.LAWS[kind].states if x.name not in CSV_COLUMNS]
    states += [f"{kind}.{x.name}" for x in registry.LAWS[kind].states]
    spelled = re.compile("|".join(rf"[\"']{re.escape(n)}[\"']" for n in states))
    for reader in ("sim/results.py", "sim/packing.py", "sim/accounting.py", "layout.py"):
        assert not spelled.search((ROOT / reader).read_text()), (reader, states)
