"""Translate a :class:`hydroknee.params.Config` into the kernel's flat arrays."""

from __future__ import annotations

import functools

import numpy as np

from ..control.registry import CONTROLLER_KINDS, LAWS
from ..params import CONTROLLER_MODEL, Config
from ..plant.cylinder import flow_factor, stroke_limits
from ..plant.fluid import air_constants, floor_modulus, floor_pressure
from ..plant.leg import model_mass
from ..plant.linkage import geometry
from ..plant.servo_valve import full_openings, model_valve_gain, relief_pressure, underlap
from ..human_table import human_spline
from ..input_table import input_array
from ..reference_table import initial_rod_state, spline_array
from .. import layout as L
from .review import highpass_coefficients

def pack(config: Config) -> np.ndarray:
    """Parameter vector ``p`` of the kernels for ``config``.

    Parameters
    ----------
    config : Config
        A validated configuration.

    Returns
    -------
    ndarray, shape (N_PARAMS,) or longer
        With a table reference of ``n`` intervals its spline (``5 n + 1`` values) follows
        the parameters; with a recorded open-loop command of ``m`` rows
        (``input.kind = "table"``) its ``2 m`` values follow them.
    """
    if config.simulation.dt == "auto":
        raise ValueError('simulation.dt = "auto" is chosen by hydroknee.sim.simulate.resolve_step '
                         "before a run (hydroknee.simulate does it)")
    pl, ct, ds, ref = config.plant, config.controller, config.disturbance, config.reference
    geom = geometry(config.kinematics)
    x_min, x_max = stroke_limits(pl.area_b, pl.area_s, pl.volume_b, pl.volume_s)
    l_min, l_max = geom.length_range
    N = sample_steps(config)
    T = N * config.simulation.dt
    if ct.open_loop and N == 0:
        raise ValueError("the open-loop controller needs controller.sample_period > 0: its "
                         "input is applied by the sampler")
    if LAWS[ct.kind].sampled_only and not ct.open_loop and N == 0:
        raise ValueError(f"the {ct.kind} controller is sampled-data only: it needs "
                         "controller.sample_period > 0")
    sn = config.sensor
    inp = config.input
    logged = logged_states(config)
    e_pos, e_neg = full_openings(pl)
    friction = pl.coulomb_friction > 0.0 or pl.stribeck_friction > 0.0
    model = controller_model(config)
    p = np.zeros(L.N_PARAMS)
    # the slots that hold a key's value as it is (hydroknee.layout.KEYED), then the
    # derived ones and the codes
    values = {slot: functools.reduce(getattr, key.split("."), config)
              for slot, key in L.KEYED.items()}
    values.update({
        L.TAU: flow_factor(pl.area_b, pl.area_s),
        L.D5: geom.d5, L.D6: geom.d6, L.D7: geom.d7, L.Q_OFF: geom.q_offset,
        L.BLF: LAWS[ct.kind].barrier and ct.law_params.barrier and not ct.open_loop,
        L.X_MIN: x_min, L.X_MAX: x_max, L.L_MIN: l_min, L.L_MAX: l_max,
        L.SAMPLE_N: N, L.T_S: T, L.VEL_MODE: L.VELOCITY_MODES[sn.velocity],
        L.VALVE_MODEL: L.VALVE_MODELS[pl.valve_model],
        L.INV_SQRT_DPN: 1.0 / np.sqrt(pl.rated_pressure_drop),
        L.E_POS: e_pos, L.E_NEG: e_neg, L.SP_W: 2.0 * np.pi * pl.spool_bandwidth,
        L.UNDERLAP: underlap(pl), L.P_MAX: relief_pressure(pl), L.FRICTION: friction,
        L.KV_CTRL: model_valve_gain(config),
        L.IN_KIND: L.INPUT_KINDS[inp.kind], L.IN_N: 0, L.IN_BASE: 0, L.IN_TOL: 0.0,
        L.REF_KIND: L.REFERENCE_KINDS[ref.kind], L.REF_N: 0, L.REF_T0: 0.0, L.REF_PERIOD: 0.0,
        L.CTRL_KIND: CONTROLLER_KINDS[ct.kind], L.DBI: ct.deadband_inverse and not ct.open_loop,
        L.LOG_X0: L.X_LAW0 + logged[0].slot if logged else 0, L.LOG_N: len(logged),
        L.M_CTRL: model["mass"], L.BETA_CTRL: model["bulk_modulus"],
        L.B_UP_CTRL: model["deadband_upper"], L.B_LO_CTRL: model["deadband_lower"],
    })
    fc, dt = config.simulation.chatter_frequency, config.simulation.dt
    if fc < 0.5 / dt:  # (validation refuses it otherwise; an automatic step may not)
        values[L.HP_B0], values[L.HP_A1], values[L.HP_A2] = highpass_coefficients(fc, dt)
    else:  # the step cannot resolve it: no chatter metrics (hydroknee.sim.review)
        values[L.HP_B0], values[L.HP_A1], values[L.HP_A2] = 0.0, 0.0, 0.0
    values.update(leg_slots(config, geom))
    values.update(air_slots(pl))
    assert len(values) == L.LAW0
    law = LAWS[ct.kind]  # the law's own slice (hydroknee.layout.LAW0)
    own = law.pack(ct, T if N > 0 else 0.0)
    if not all(L.LAW0 <= index < L.LAW0 + law.slots for index in own):
        raise RuntimeError(f"law {law.kind!r} packs slots outside its {law.slots} from "
                           f"hydroknee.layout.LAW0")
    values.update(own)
    for index, value in values.items():
        p[index] = float(value)
    if ref.kind == "table":
        spline, t0, period = spline_array(ref)
        p[L.REF_N] = (len(spline) - 1) // 5
        p[L.REF_T0] = t0
        p[L.REF_PERIOD] = period
        p = np.concatenate([p, spline])
    if config.human.kind == "table":  # the human's torque, after the reference's spline
        spline, t0, period = human_spline(config.human)
        p[L.HUMAN_BASE] = len(p)
        p[L.HUMAN_N] = (len(spline) - 1) // 5
        p[L.HUMAN_T0] = t0
        p[L.HUMAN_PERIOD] = period
        p = np.concatenate([p, spline])
    if inp.kind == "table" and ct.open_loop:  # a recorded command after them
        rows, n, tol = input_array(inp)
        p[L.IN_N], p[L.IN_BASE], p[L.IN_TOL] = n, len(p), tol
        p = np.concatenate([p, rows])
    return p


def air_slots(pl) -> dict:
    """The entrained air's constants of a run (:data:`hydroknee.layout.AIR_K` ...), each
    computed once by the fluid's own kernels; all 0 without air."""
    x0, n = pl.air_fraction, pl.polytropic_exponent
    if x0 == 0.0:
        return {L.AIR_K: 0.0, L.AIR_A: 0.0, L.AIR_FLOOR: 0.0, L.AIR_BETA_F: 0.0}
    x0, n, beta_l, floor = (np.float64(v) for v in (x0, n, pl.bulk_modulus,
                                                     pl.min_pressure))
    k, A = air_constants(x0, n)
    return {L.AIR_K: k, L.AIR_A: A, L.AIR_FLOOR: floor_pressure(floor),
            L.AIR_BETA_F: floor_modulus(beta_l, x0, n, floor)}


def leg_slots(config: Config, geom) -> dict:
    """The derived slots of ``plant.load``, ``[leg]`` and ``[human]``
    (:mod:`hydroknee.plant.leg`; the keys' own values are :data:`hydroknee.layout.KEYED`'s,
    the human's table is placed by :func:`pack`), and the linkage's constants of the
    moment arm (:func:`hydroknee.plant.linkage.arm_terms`) for the linkage ``geom``
    (:class:`hydroknee.plant.linkage.Geometry`)."""
    leg = config.leg
    alpha = leg.thigh_pitch + geom.q_offset - np.pi  # phi = alpha + q2 (G1)
    k = geom.d5 * geom.d6
    elastic = leg.elastic_flexion_moment > 0.0 or leg.elastic_extension_moment > 0.0
    return {
        L.LOAD: L.LOADS[config.plant.load],
        L.LEG_SIN_A: np.sin(alpha), L.LEG_COS_A: np.cos(alpha), L.LEG_ELASTIC: elastic,
        L.HUMAN_KIND: L.HUMANS[config.human.kind], L.HUMAN_BASE: 0, L.HUMAN_N: 0,
        L.HUMAN_T0: 0.0, L.HUMAN_PERIOD: 0.0,
        L.LINK_K: k, L.LINK_INV_2K: 0.5 / k, L.LINK_SQ: geom.d5 * geom.d5 + geom.d6 * geom.d6,
    }


def controller_model(config: Config) -> dict[str, float]:
    """The controller's model of the plant, :data:`hydroknee.params.CONTROLLER_MODEL`'s
    keys to the values the law reads: each ``controller.*`` value, the plant's where it
    says ``"plant"``, and for ``controller.mass = "leg"`` the leg's equivalent mass at the
    reference's mean angle (:func:`hydroknee.plant.leg.model_mass`)."""
    ct, pl = config.controller, config.plant
    model = {n: model_value(getattr(ct, n), getattr(pl, n)) for n in CONTROLLER_MODEL
             if not (n == "mass" and ct.mass == "leg")}
    if ct.mass == "leg":  # the leg's equivalent mass at the reference's mean angle
        model["mass"] = model_mass(config)
    return model


def model_value(controller_value: float | str, plant_value: float) -> float:
    """A parameter of the controller's model: its own ``controller.*`` value, or the
    plant's where it says ``"plant"``."""
    return plant_value if controller_value == "plant" else controller_value


def stack_params(vectors) -> np.ndarray:
    """Parameter vectors of several runs as the rows of one array, each padded with zeros
    to the longest (a table reference's spline makes a vector longer; the kernel reads
    only its own ``p[REF_N]`` intervals)."""
    width = max(len(v) for v in vectors)
    out = np.zeros((len(vectors), width))
    for i, v in enumerate(vectors):
        out[i, :len(v)] = v
    return out


def logged_states(config: Config) -> tuple:
    """The running law's logged states (:meth:`hydroknee.control.declaration.Law.
    logged_states`; none for the open-loop controller), which a run's log keeps after
    its :data:`hydroknee.layout.N_CHANNELS` channels."""
    ct = config.controller
    return () if ct.open_loop else LAWS[ct.kind].logged_states()


def log_width(config: Config) -> int:
    """Columns of a run's log: the shared channels and the running law's logged states."""
    return L.N_CHANNELS + len(logged_states(config))


def initial_state(config: Config) -> np.ndarray:
    """Closed-loop initial state: plant (``initial.rod_position = "reference"``: at
    x1d(0), :func:`hydroknee.reference_table.initial_rod_state`; the spool at
    ``initial.spool_position`` when it has dynamics), then the controller's block
    (:data:`hydroknee.layout.X_LAW0`): every law's declared states
    (:attr:`hydroknee.control.declaration.Law.states`) at their declared initial values,
    the running law's last. The laws share the block, so it is as long as the longest
    law needs, whichever runs (the backstepping law's weights, whose norm every run logs
    as ``W_norm``)."""
    ct = config.controller
    x0, v0 = initial_rod_state(config.initial, config.reference, config.kinematics)
    n = L.X_LAW0 + max((x.slot + x.size(ct) for law in LAWS.values() for x in law.states),
                       default=0)
    X = np.zeros(n)
    X[L.XP] = x0
    X[L.VP] = v0
    X[L.PB] = config.initial.pressure_b
    X[L.PS] = config.initial.pressure_s
    if config.plant.spool_bandwidth > 0:  # spool dynamics: the spool starts where it is
        X[L.XSP] = config.initial.spool_position
    for law in (*LAWS.values(), LAWS[ct.kind]):
        for x in law.states:
            first = L.X_LAW0 + x.slot
            X[first:first + x.size(ct)] = x.value(config, x0)
    return X


def sample_steps(config: Config) -> int:
    """Integration steps per control sample, ``round(sample_period / dt)``; 0 for
    continuous control (validation checks that the period is a whole multiple of dt)."""
    T = config.controller.sample_period
    return 0 if T == 0.0 else max(1, int(round(T / config.simulation.dt)))


def n_samples(config: Config) -> int:
    """Number of control samples of the run (0 under continuous control)."""
    N = sample_steps(config)
    return 0 if N == 0 else -(-n_steps(config) // N)


def sampler_state(config: Config) -> np.ndarray:
    """Initial sampler state: no command yet (0 V at the valve), no sample taken, an
    empty delay line of ``controller.delay_samples`` entries."""
    return np.zeros(L.S_DELAY0 + config.controller.delay_samples)


def n_steps(config: Config) -> int:
    """Number of integration steps of the run, ``round(duration / dt)``."""
    return max(1, int(round(config.simulation.duration / config.simulation.dt)))
