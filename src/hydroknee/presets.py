"""Named, complete configurations.

- ``paper``: the published values exactly (Table 1, section 4); the quantities the
  paper leaves open as the SPEC's reconstruction chooses them; the control law as
  printed (``direction_aware_gain`` off).
- ``calibrated``: the published gains; only the open quantities (and the
  direction-aware gain, a named deviation) chosen by the systematic search of
  :mod:`hydroknee.experiments.search` for the setting in which most claims hold.
- ``retuned``: gains and adaptation rates re-chosen by the search of
  :mod:`hydroknee.experiments.search` against the settled RMS error with
  ``|z1| < kb`` as a hard constraint, on seeds other than the figures' seed.
- ``physical``: the paper's cylinder and linkage on a physically credible plant, the top
  rung of the fidelity ladder: a critically lapped servo valve rated +-10 V and 20 L/min
  at 3.5 MPa per land on a 14 MPa supply, with spool dynamics, cavitation and relief,
  seal friction, and 1 kHz sampled-data control on quantised and noisy sensors; the
  gains re-chosen by the retune search under ``|u| <= 10 V``.

- ``<plant>-<controller>`` (``retuned-pid``, ``physical-sf``, ...): the ``retuned`` or
  ``physical`` preset with one controller's switches and the gains the fair tuning of the
  comparison chose for it (:data:`FAIR_GAINS`; docs/comparison.md, docs/search.md).

``docs/reproduction.md`` and ``docs/fidelity.md`` give the evidence for each choice.
"""

from __future__ import annotations

from .params import Config

#: Overrides of each preset relative to the ``paper`` defaults, as dotted keys.
PRESET_OVERRIDES: dict[str, dict[str, object]] = {
    "paper": {},
    # docs/search.md: the best of a 2160-point grid over the open quantities with the
    # published gains (5 s screening: C2 held in 6 settings, nothing else anywhere;
    # the 20 best re-run on 10 s with 3 seeds held no claim).
    "calibrated": {
        "plant.valve_gain": 2e-6,
        "plant.internal_leakage": 0.0,
        "plant.external_leakage": 0.0,
        "controller.observer_beta1": 1.0,
        "controller.direction_aware_gain": True,
    },
    # docs/search.md: differential evolution over the gains and adaptation rates, seeds
    # 1 and 2, |z1| < kb and the valve's rated flow as hard constraints.
    "retuned": {
        "plant.valve_gain": 3e-6,
        "controller.direction_aware_gain": True,
        "controller.k1": 6.677,
        "controller.k2": 3927.0,
        "controller.k3": 6073.0,
        "controller.kd": 147.4,
        "controller.adaptation_gain": 1278.0,
        "controller.sigma": 0.04672,
        "controller.observer_epsilon": 0.0002547,
    },
    # docs/fidelity.md: the plant, each value from a class of hardware; docs/search.md:
    # the gains, differential evolution on this plant under |u| <= 10 V, every point
    # validated (search/retune_physical.json).
    "physical": {
        # a critically lapped 4/3 servo valve of the 10-30 L/min class (Moog D633/D661
        # data: rated flow at 3.5 MPa per land, +-10 V); the paper's deadband is its overlap
        "plant.valve_model": "orifice",
        "plant.command_limit": 10.0,
        "plant.supply_pressure": 14e6,          # 140 bar, the D636 data sheet's test supply
        "plant.tank_pressure": 1e5,             # a tank vented to the atmosphere
        "plant.rated_flow": 20.0 / 60000.0,     # 20 L/min per land at 3.5 MPa
        "plant.rated_pressure_drop": 3.5e6,
        "plant.laminar_pressure": 3e5,          # keeps the laminar stiffness within dt = 1e-5 s
        "plant.spool_bandwidth": 100.0,         # -90 degrees at 100 Hz (class: 50-200 Hz)
        "plant.spool_damping": 0.7,
        "plant.pressure_clamp": True,           # cavitation at 0 Pa, relief at 1.1 x supply
        "plant.coulomb_friction": 40.0,         # seal friction, ~0.4 % of the 9.8 kN stall force
        "plant.stribeck_friction": 20.0,        # breakaway 60 N
        "plant.stribeck_velocity": 0.01,
        "plant.friction_velocity": 1e-3,
        # the paper valve's kv on the ladder's lower rungs: the orifice valve's linearised
        # flow gain at the expected load (plant.servo_valve.model_valve_gain), which the
        # controller's model uses on every rung
        "plant.valve_gain": 3.984e-5,
        "controller.direction_aware_gain": True,
        # the rod starts where the reference does, x1d(0) (qd(0) = 90 deg through the
        # linkage: -0.03750626337718169 m), as an exoskeleton starts from the wearer's knee:
        # from x1(0) = 0 the 37.5 mm initial error alone asks any tracking gains for more
        # than 10 V
        "initial.rod_position": "reference",
        # 1 kHz sampled-data control, the plant step chosen automatically (hydroknee.sim.
        # step: within the plant's time scales, checked against simulation.tolerance); a
        # 1 um position encoder (velocity by difference for state feedback) and 10 kPa RMS
        # pressure noise
        "controller.sample_period": 1e-3,
        "simulation.dt": "auto",
        # the random disturbance is drawn once per control period: a period of its own,
        # independent of the automatic step, and a whole multiple of every candidate
        # step T/N (the default 1e-5 s is a multiple of none of them here)
        "disturbance.random_period": 1e-3,
        # ten counts of the encoder: the step-doubling estimate cannot fall below one count,
        # which a one-count difference between the runs at dt and dt/2 already makes
        "simulation.tolerance": 1e-5,
        "sensor.position_resolution": 1e-6,
        "sensor.pressure_noise": 1e4,
        "sensor.velocity": "difference",
        # the gains of the recorded search (docs/search.md, section 3)
        "controller.k1": 340.6,
        "controller.k2": 1161.0,
        "controller.k3": 1180.0,
        "controller.kd": 1.945,
        "controller.adaptation_gain": 7796.0,
        "controller.sigma": 0.1977,
        "controller.observer_epsilon": 0.03865,
    },
}

#: The fair tuning's best gains (docs/search.md, section 4; the records are
#: docs/search/fair-<plant>.json): one preset ``<plant>-<controller>`` each.
FAIR_GAINS: dict[str, dict[str, dict[str, float]]] = {
    # BEGIN FAIR_GAINS (written from the search records)
    "retuned": {
        "sf": {
            "controller.k1": 7.014,
            "controller.k2": 9786.0,
            "controller.k3": 9855.0,
            "controller.kd": 86.13,
            "controller.adaptation_gain": 1.758,
            "controller.sigma": 0.01685,
            "controller.observer_epsilon": 0.003142,
        },
        "of": {
            "controller.k1": 6.899,
            "controller.k2": 5404.0,
            "controller.k3": 9688.0,
            "controller.kd": 195.0,
            "controller.adaptation_gain": 8.772,
            "controller.sigma": 0.009721,
            "controller.observer_epsilon": 0.0002017,
        },
        "sf-noblf": {
            "controller.k1": 6.946,
            "controller.k2": 9821.0,
            "controller.k3": 9391.0,
            "controller.kd": 280.5,
            "controller.adaptation_gain": 27.6,
            "controller.sigma": 0.005949,
            "controller.observer_epsilon": 0.0002297,
        },
        "sf-dbi": {
            "controller.k1": 7.906,
            "controller.k2": 9918.0,
            "controller.k3": 1705.0,
            "controller.kd": 474.9,
            "controller.adaptation_gain": 38.4,
            "controller.sigma": 0.0001291,
            "controller.observer_epsilon": 0.0004316,
        },
        "pid": {
            "controller.pid.kp": 30.09,
            "controller.pid.ki": 915.6,
            "controller.pid.kd": 0.002639,
            "controller.pid.acceleration_feedforward": 0.0001311,
        },
        "ladrc": {
            "controller.ladrc.controller_bandwidth": 33.03,
            "controller.ladrc.observer_bandwidth": 299.4,
            "controller.ladrc.acceleration_feedforward": 1.02e-05,
        },
        "smc": {
            "controller.smc.surface_bandwidth": 29.07,
            "controller.smc.switching_gain": 0.1188,
            "controller.smc.boundary_layer": 0.001938,
            "controller.smc.acceleration_feedforward": 0.0002764,
        },
    },
    "physical": {
        "sf": {
            "controller.k1": 408.2,
            "controller.k2": 1157.0,
            "controller.k3": 1176.0,
            "controller.kd": 1.933,
            "controller.adaptation_gain": 9924.0,
            "controller.sigma": 0.2782,
            "controller.observer_epsilon": 0.03607,
        },
        "of": {
            "controller.k1": 481.8,
            "controller.k2": 1068.0,
            "controller.k3": 1186.0,
            "controller.kd": 1.225,
            "controller.adaptation_gain": 699.2,
            "controller.sigma": 0.5643,
            "controller.observer_epsilon": 0.02803,
        },
        "sf-noblf": {
            "controller.k1": 421.8,
            "controller.k2": 1142.0,
            "controller.k3": 1149.0,
            "controller.kd": 7.045,
            "controller.adaptation_gain": 3528.0,
            "controller.sigma": 0.01127,
            "controller.observer_epsilon": 0.03861,
        },
        "sf-dbi": {
            "controller.k1": 8.01,
            "controller.k2": 11.51,
            "controller.k3": 19.77,
            "controller.kd": 990.7,
            "controller.adaptation_gain": 5699.0,
            "controller.sigma": 0.1076,
            "controller.observer_epsilon": 0.02618,
        },
        "pid": {
            "controller.pid.kp": 150.1,
            "controller.pid.ki": 30630.0,
            "controller.pid.kd": 0.1643,
            "controller.pid.acceleration_feedforward": 0.01075,
        },
        "ladrc": {
            "controller.ladrc.controller_bandwidth": 929.0,
            "controller.ladrc.observer_bandwidth": 108.2,
            "controller.ladrc.acceleration_feedforward": 0.03561,
        },
        "smc": {
            "controller.smc.surface_bandwidth": 102.5,
            "controller.smc.switching_gain": 0.3595,
            "controller.smc.boundary_layer": 0.003539,
            "controller.smc.acceleration_feedforward": 2.156e-05,
        },
    },
    # END FAIR_GAINS
}


#: What the fair tuning holds fixed on top of the plant's preset for the baselines with
#: a law of their own (the PID, the LADRC and the sliding mode): the deadband inverse.
BASELINE_FIXED: dict[str, object] = {"controller.deadband_inverse": True}


def _fair_presets() -> dict[str, dict[str, object]]:
    """``<plant>-<controller>``: the plant's preset, the controller's switches (its
    :data:`hydroknee.params.ALL_CONTROLLERS` entry), for the PID, the LADRC and the
    sliding mode the deadband inverse (:data:`BASELINE_FIXED`, which their searches held
    on), and the searched gains."""
    from .params import ALL_CONTROLLERS

    out = {}
    for plant, by_controller in FAIR_GAINS.items():
        for name, gains in by_controller.items():
            switches = {f"controller.{k}": v for k, v in ALL_CONTROLLERS[name].items()}
            extra = BASELINE_FIXED if ALL_CONTROLLERS[name]["kind"] != "backstepping" else {}
            out[f"{plant}-{name}"] = {**PRESET_OVERRIDES[plant], **switches, **extra, **gains}
    return out


PRESET_OVERRIDES.update(_fair_presets())

PRESETS = tuple(PRESET_OVERRIDES)

#: The presets of the paper's plant, which ``hydroknee reproduce`` compares side by side;
#: the ``physical`` preset's plant is another one, climbed to by ``hydroknee ladder``.
STUDY_PRESETS = ("paper", "calibrated", "retuned")

def get(name: str) -> Config:
    """The named preset (``paper``, ``calibrated``, ``retuned`` or ``physical``) as a
    configuration.

    Its overrides are applied to the defaults by the one override applier,
    :func:`hydroknee.scenario.apply_overrides`.
    """
    from .scenario import apply_overrides

    if name not in PRESET_OVERRIDES:
        raise KeyError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}")
    return apply_overrides(Config(), PRESET_OVERRIDES[name])
