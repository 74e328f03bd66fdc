"""Index layout of the flat arrays the compiled kernels exchange.

The kernel takes one float64 parameter vector ``p`` (built by
:func:`hydroknee.sim.packing.pack`), a state vector ``X`` (plant and controller), a
sampler state ``S`` (what the sampled-data controller and the valve's delay line keep
between samples), and fills a log and a metrics vector. These names are the one
definition of each position. Each shared slot of ``p`` is declared once, in
:data:`KEYED` (a key's value) or :data:`DERIVED` (what ``pack`` computes, with its unit);
docs/parameter-vector.md is their table (``python tools/layout_docs.py``).
"""

from __future__ import annotations

# ---- parameter vector p -------------------------------------------------------------
_taken = 0


def _take(n: int) -> range:
    """The next ``n`` slots of the shared block, after those already named: blocks
    added by different changes cannot overlap, and a block whose names do not number
    ``n`` fails at import."""
    global _taken
    block = range(_taken, _taken + n)
    _taken += n
    return block


# The slots every run fills: plant, linkage, reference, disturbance, simulation, sampler,
# sensor, valve, open-loop input, the controller's model of the plant, the constraint
# bound kb and the barrier switch (which the simulator reads for its events and
# metrics whatever the law), the reviewer's filter and the fluid.
(M, C, AB, AS, BETA_E, VB, VS, KV, B_UP, B_LO, CLI, CLE, TAU,
 D5, D6, D7, Q_OFF, Q_MEAN, Q_AMP, Q_FREQ,
 DIST_SCALE, DIST_FREQ, FD_SIN, FD_COS, FD_RAND, FD_CONST, FE_SIN, FE_COS, FE_CONST,
 KB, BLF,
 DT, X_MIN, X_MAX, L_MIN, L_MAX, SETTLE,
 SAMPLE_N, DELAY, T_S, POS_RES, POS_NOISE, P_NOISE, VEL_MODE,
 VALVE_MODEL, U_LIM, P_SUP, P_TANK, Q_RATED, INV_SQRT_DPN, DP_LAM, E_POS, E_NEG,
 SP_W, SP_Z, P_CLAMP, P_MIN, P_MAX, FRICTION, F_COULOMB, F_STRIBECK, V_STRIBECK, V_FRICTION,
 KV_CTRL, OPEN_LOOP, IN_KIND, IN_OFFSET, IN_AMP, IN_F0, IN_F1, IN_T0, IN_T1,
 CTRL_KIND, DBI, DBI_BAND, REF_KIND, REF_N, REF_T0, REF_PERIOD,
 M_CTRL, BETA_CTRL, B_UP_CTRL, B_LO_CTRL,
 HP_B0, HP_A1, HP_A2, AIR_X0, AIR_N) = _take(88)
# ---- the leg as the load (plant.load, [leg], [human]; hydroknee.plant.leg) -------------
#: ``p[LOAD]``: the paper's constant mass at the rod or the leg about the knee
#: (``plant.load``, :data:`LOADS`); ``p[LEG_M]`` ... ``p[LEG_EXT_ANGLE]``: the ``[leg]``
#: section (``LEG_SIN_A``, ``LEG_COS_A``: the sine and cosine of ``thigh_pitch + q1 +
#: q3 - pi``, so that the shank's angle is ``phi = alpha + q2``); ``p[HUMAN_KIND]``,
#: ``p[HUMAN_BASE]``, ``p[HUMAN_N]``, ``p[HUMAN_T0]``, ``p[HUMAN_PERIOD]``: the human's
#: torque table, a spline at ``p[HUMAN_BASE:]`` after the reference's (:data:`HUMANS`);
#: ``p[LINK_K]``, ``p[LINK_INV_2K]``, ``p[LINK_SQ]``: the linkage's ``d5 d6``,
#: ``1 / (2 d5 d6)`` and ``d5^2 + d6^2``, packed once for the moment arm of every step
#: (:func:`hydroknee.plant.linkage.arm_terms`).
(LOAD, LEG_M, LEG_D, LEG_J, LEG_G, LEG_B, LEG_SIN_A, LEG_COS_A, LEG_ELASTIC,
 LEG_FLEX_M, LEG_FLEX_RATE, LEG_FLEX_ANGLE, LEG_EXT_M, LEG_EXT_RATE, LEG_EXT_ANGLE,
 HUMAN_KIND, HUMAN_BASE, HUMAN_N, HUMAN_T0, HUMAN_PERIOD,
 LINK_K, LINK_INV_2K, LINK_SQ) = _take(23)
# ---- the sized valve (hydroknee.plant.servo_valve) ----------------------------------------
#: ``p[UNDERLAP]``: the orifice valve's equivalent underlap, a normalised opening of each
#: land at null (``plant.null_leakage``; 0: critically lapped); ``p[SP_SLEW]``: the spool's
#: largest speed [V/s] (``plant.spool_slew_rate``; 0: no limit).
UNDERLAP, SP_SLEW = _take(2)
LOAD_PAPER, LOAD_LEG = 0, 1
LOADS = {"paper": LOAD_PAPER, "leg": LOAD_LEG}
HUMAN_NONE, HUMAN_TABLE = 0, 1
HUMANS = {"none": HUMAN_NONE, "table": HUMAN_TABLE}
#: ``p[IN_N]``, ``p[IN_BASE]``, ``p[IN_TOL]``: a recorded open-loop input
#: (``input.kind = "table"``, :mod:`hydroknee.input_table`): its number of rows, where its
#: times [s] and then its values [V] start in ``p`` (after a table reference's spline),
#: and how early a row counts as reached [s].
IN_N, IN_BASE, IN_TOL = _take(3)
#: ``p[LOG_X0]``, ``p[LOG_N]``: the running law's logged states
#: (:attr:`hydroknee.control.declaration.State.logged`): the index in ``X`` of the first
#: and how many, consecutive; the log keeps them in its columns from
#: :data:`N_CHANNELS` on (:func:`hydroknee.sim.accounting.log_row`, when it has them).
LOG_X0, LOG_N = _take(2)
#: ``p[AIR_K]``, ``p[AIR_A]``, ``p[AIR_FLOOR]``, ``p[AIR_BETA_F]``: the entrained air's
#: constants, computed once per run (:func:`hydroknee.plant.fluid.air_constants`,
#: :func:`~hydroknee.plant.fluid.floor_pressure`,
#: :func:`~hydroknee.plant.fluid.floor_modulus`): ``1 / n``, ``ln x0 + ln(P0) / n``, the
#: floor of (F3) [Pa] and its modulus [Pa]; all 0 without air (``p[AIR_X0] = 0``).
AIR_K, AIR_A, AIR_FLOOR, AIR_BETA_F = _take(4)

#: The shared slots that hold a scenario key's value as it is, slot -> dotted key (its
#: unit, range and meaning are the key's pydantic field's,
#: :func:`hydroknee.scenario.keys.field_doc`): :func:`hydroknee.sim.packing.pack` fills
#: them from this table; the other shared slots are derived from several keys (areas'
#: ratio, the linkage's geometry, the stroke's limits, the sample constants) or are codes,
#: and pack computes each of them once.
KEYED: dict[int, str] = {
    M: "plant.mass", C: "plant.damping", AB: "plant.area_b", AS: "plant.area_s",
    BETA_E: "plant.bulk_modulus", AIR_X0: "plant.air_fraction",
    AIR_N: "plant.polytropic_exponent", VB: "plant.volume_b", VS: "plant.volume_s",
    KV: "plant.valve_gain", B_UP: "plant.deadband_upper", B_LO: "plant.deadband_lower",
    CLI: "plant.internal_leakage", CLE: "plant.external_leakage",
    Q_MEAN: "reference.mean_angle", Q_AMP: "reference.amplitude",
    Q_FREQ: "reference.frequency",
    DIST_SCALE: "disturbance.scale", DIST_FREQ: "disturbance.frequency",
    FD_SIN: "disturbance.fd_sin", FD_COS: "disturbance.fd_cos",
    FD_RAND: "disturbance.fd_random", FD_CONST: "disturbance.fd_const",
    FE_SIN: "disturbance.fe_sin", FE_COS: "disturbance.fe_cos",
    FE_CONST: "disturbance.fe_const",
    KB: "controller.kb", DT: "simulation.dt", SETTLE: "simulation.settle_time",
    DELAY: "controller.delay_samples",
    POS_RES: "sensor.position_resolution", POS_NOISE: "sensor.position_noise",
    P_NOISE: "sensor.pressure_noise", U_LIM: "plant.command_limit",
    P_SUP: "plant.supply_pressure", P_TANK: "plant.tank_pressure",
    Q_RATED: "plant.rated_flow", DP_LAM: "plant.laminar_pressure",
    SP_Z: "plant.spool_damping", SP_SLEW: "plant.spool_slew_rate",
    P_CLAMP: "plant.pressure_clamp", P_MIN: "plant.min_pressure",
    F_COULOMB: "plant.coulomb_friction", F_STRIBECK: "plant.stribeck_friction",
    V_STRIBECK: "plant.stribeck_velocity", V_FRICTION: "plant.friction_velocity",
    OPEN_LOOP: "controller.open_loop", IN_OFFSET: "input.offset",
    IN_AMP: "input.amplitude", IN_F0: "input.frequency", IN_F1: "input.frequency_end",
    IN_T0: "input.start_time", IN_T1: "simulation.duration",
    DBI_BAND: "controller.deadband_band",
    LEG_M: "leg.mass", LEG_D: "leg.com_distance", LEG_J: "leg.inertia",
    LEG_G: "leg.gravity", LEG_B: "leg.passive_damping",
    LEG_FLEX_M: "leg.elastic_flexion_moment", LEG_FLEX_RATE: "leg.elastic_flexion_rate",
    LEG_FLEX_ANGLE: "leg.elastic_flexion_angle",
    LEG_EXT_M: "leg.elastic_extension_moment", LEG_EXT_RATE: "leg.elastic_extension_rate",
    LEG_EXT_ANGLE: "leg.elastic_extension_angle",
}

#: The other shared slots, slot -> (unit, what :func:`hydroknee.sim.packing.pack`
#: computes there): values derived from several keys, codes of a key's choice (their
#: tables below), flags, and where a table's spline or rows sit in ``p``. With
#: :data:`KEYED` this declares every shared slot once (``tests/test_layout.py``), and
#: ``python tools/layout_docs.py`` writes both as the table of docs/parameter-vector.md.
DERIVED: dict[int, tuple[str, str]] = {
    TAU: ("-", "Ab / As, the flow factor of (3)"),
    D5: ("m", "hypot(d1, d2), the knee-to-thigh-mount side of the linkage's triangle"),
    D6: ("m", "hypot(d3, d4), the knee-to-shank-mount side"),
    D7: ("m", "the actuator length at x1 = 0 (kinematics.d7, or derived from the "
              "reference's extension)"),
    Q_OFF: ("rad", "q1 + q3, the linkage's fixed angles: q = Q_OFF + q2(x1)"),
    BLF: ("-", "1 when the law has the barrier and controller.backstepping.barrier is on (not open loop)"),
    X_MIN: ("m", "the rod's lower end stop, where chamber b's volume reaches zero"),
    X_MAX: ("m", "the rod's upper end stop, where chamber s's volume reaches zero"),
    L_MIN: ("m", "the shortest actuator length the linkage reaches"),
    L_MAX: ("m", "the longest actuator length the linkage reaches"),
    SAMPLE_N: ("-", "plant steps per controller sample, controller.sample_period / "
                    "simulation.dt (0: continuous control)"),
    T_S: ("s", "the sample period SAMPLE_N dt"),
    VEL_MODE: ("code", "sensor.velocity (VELOCITY_MODES)"),
    VALVE_MODEL: ("code", "plant.valve_model (VALVE_MODELS)"),
    INV_SQRT_DPN: ("Pa^-1/2", "1 / sqrt(plant.rated_pressure_drop)"),
    E_POS: ("V", "the deadband's opening (4) at +command limit"),
    E_NEG: ("V", "the deadband's opening (4) at -command limit, as a magnitude"),
    SP_W: ("rad/s", "2 pi plant.spool_bandwidth"),
    UNDERLAP: ("-", "the equivalent underlap that passes plant.null_leakage at null"),
    P_MAX: ("Pa", "the relief valve's cracking pressure"),
    FRICTION: ("-", "1 when plant.coulomb_friction or plant.stribeck_friction is > 0"),
    KV_CTRL: ("m^3/(s V)", "kv of the controller's model (controller.valve_gain, or the "
                           "orifice valve's linearised flow gain at the expected load)"),
    IN_KIND: ("code", "input.kind (INPUT_KINDS)"),
    IN_N: ("-", "rows of a recorded open-loop command (0: none)"),
    IN_BASE: ("index", "where that command's times and values start in p"),
    IN_TOL: ("s", "how early one of its rows counts as reached"),
    CTRL_KIND: ("code", "controller.kind, by the law's declared code"),
    DBI: ("-", "1 when controller.deadband_inverse is on (not open loop)"),
    REF_KIND: ("code", "reference.kind (REFERENCE_KINDS)"),
    REF_N: ("-", "intervals of a table reference's spline (0: the sine)"),
    REF_T0: ("s", "the table reference's first time"),
    REF_PERIOD: ("s", "the table reference's period (0: not periodic)"),
    M_CTRL: ("kg", "m of the controller's model (controller.mass: plant.mass, a value, "
                   "or the leg's equivalent mass at the reference's mean angle)"),
    BETA_CTRL: ("Pa", "beta_e of the controller's model (controller.bulk_modulus)"),
    B_UP_CTRL: ("V", "b-bar of the controller's model (controller.deadband_upper)"),
    B_LO_CTRL: ("V", "b of the controller's model (controller.deadband_lower)"),
    HP_B0: ("-", "the chatter metrics' high-pass filter at the plant step: its gain"),
    HP_A1: ("-", "that filter's first feedback coefficient"),
    HP_A2: ("-", "that filter's second feedback coefficient"),
    LOAD: ("code", "plant.load (LOADS)"),
    LEG_SIN_A: ("-", "sin(leg.thigh_pitch + q1 + q3 - pi)"),
    LEG_COS_A: ("-", "cos(leg.thigh_pitch + q1 + q3 - pi)"),
    LEG_ELASTIC: ("-", "1 when the leg has a passive elastic moment"),
    HUMAN_KIND: ("code", "human.kind (HUMANS)"),
    HUMAN_BASE: ("index", "where the human's torque spline starts in p"),
    HUMAN_N: ("-", "intervals of that spline (0: none)"),
    HUMAN_T0: ("s", "its first time"),
    HUMAN_PERIOD: ("s", "its period (0: not periodic)"),
    LINK_K: ("m^2", "d5 d6"),
    LINK_INV_2K: ("m^-2", "1 / (2 d5 d6)"),
    LINK_SQ: ("m^2", "d5^2 + d6^2"),
    LOG_X0: ("index", "where the running law's logged states start in X (0: none)"),
    LOG_N: ("-", "how many of them the log records"),
    AIR_K: ("-", "1 / plant.polytropic_exponent (0 without air)"),
    AIR_A: ("-", "ln x0 + ln(P0) / n, P0 = 101325 Pa: a chamber's air volume is "
                 "exp(AIR_A - AIR_K ln P) (0 without air)"),
    AIR_FLOOR: ("Pa", "the pressure floor of (F3) with air (0 without)"),
    AIR_BETA_F: ("Pa", "the effective modulus at that floor (0 without air)"),
}

#: ``p[LAW0:LAW0 + LAW_WIDTH]``: the law's own slice. Each law module names its own
#: slots from ``LAW0`` on (``hydroknee.control.pid.PID_KP`` is ``LAW0``) and its
#: declaration says how many it uses (:attr:`hydroknee.control.declaration.Law.slots`);
#: only one law runs in a run, so every law's slice starts here and no law's positions
#: depend on which other laws exist. The registry checks that each fits.
LAW0 = _taken
LAW_WIDTH = 32
N_PARAMS = LAW0 + LAW_WIDTH

#: ``p[HP_B0]``, ``p[HP_A1]``, ``p[HP_A2]``: the chatter metrics' high-pass filter at the
#: plant step (:func:`hydroknee.sim.review.highpass_coefficients`).

#: ``p[M_CTRL]``, ``p[BETA_CTRL]``, ``p[B_UP_CTRL]``, ``p[B_LO_CTRL]`` and ``p[KV_CTRL]``
#: are the controller's model of the plant (``controller.mass``, ``bulk_modulus``,
#: ``deadband_upper``, ``deadband_lower``, ``valve_gain``): the laws read these, the
#: plant ``M``, ``BETA_E``, ``B_UP``, ``B_LO``, ``KV``. By default they are equal.

#: ``p[AIR_X0]``, ``p[AIR_N]``: the entrained air of :mod:`hydroknee.plant.fluid`
#: (``plant.air_fraction``, ``plant.polytropic_exponent``); with air ``p[BETA_E]`` is the
#: liquid's modulus, and ``p[AIR_X0] = 0`` is the constant modulus of (2).

#: ``p[CTRL_KIND]``: the law (``controller.kind``), by its declared code
#: (:attr:`hydroknee.control.declaration.Law.code`; the kinds and codes are
#: :data:`hydroknee.control.registry.CONTROLLER_KINDS`).

#: A table reference's spline follows the parameters: ``p[N_PARAMS:]`` holds its
#: ``p[REF_N] + 1`` breaks and ``4 p[REF_N]`` coefficients
#: (:func:`hydroknee.reference_table.spline_array`); the sine reference adds nothing.
REF_BASE = N_PARAMS

#: ``p[REF_KIND]``: the paper's sinusoid or a table (``reference.kind``).
REF_SINE, REF_TABLE = 0, 1
REFERENCE_KINDS = {"sine": REF_SINE, "table": REF_TABLE}

#: ``p[VEL_MODE]``: how a state-feedback law gets x2 (``sensor.velocity``).
VEL_EXACT, VEL_DIFFERENCE, VEL_OBSERVER = 0, 1, 2
VELOCITY_MODES = {"exact": VEL_EXACT, "difference": VEL_DIFFERENCE, "observer": VEL_OBSERVER}

#: ``p[VALVE_MODEL]``: the valve of (3)-(4) or the critically lapped 4/3 servo valve
#: (``plant.valve_model``; :mod:`hydroknee.plant.servo_valve`).
VALVE_PAPER, VALVE_ORIFICE = 0, 1
VALVE_MODELS = {"paper": VALVE_PAPER, "orifice": VALVE_ORIFICE}

#: ``p[IN_KIND]``: the open-loop input signal (``input.kind``;
#: :mod:`hydroknee.control.open_loop`).
IN_CONSTANT, IN_STEP, IN_SINE, IN_CHIRP, IN_TABLE = 0, 1, 2, 3, 4
INPUT_KINDS = {"constant": IN_CONSTANT, "step": IN_STEP, "sine": IN_SINE, "chirp": IN_CHIRP,
               "table": IN_TABLE}

# ---- state vector X -----------------------------------------------------------------
# the plant (xp, vp, Pb, Ps, spool position xs, spool velocity), then the controller's
# block from X_LAW0 on: each law declares its states and their slots in it
# (hydroknee.control.declaration.State, Law.states) and its module names their indices;
# only one law runs in a run, so the laws' states share the block. The pressure states
# are the chambers' liquid content expressed as a pressure; with the cavitation clamp on
# the physical pressure is :func:`hydroknee.plant.cylinder.chamber_pressure` of them. The
# spool position is in volts (the command that holds it in steady state); without spool
# dynamics (``plant.spool_bandwidth = 0``) both spool states stay at zero.
XP, VP, PB, PS, XSP, VSP = range(6)
#: Number of plant states (the sampled-data loop integrates only these by RK4).
N_PLANT = 6
#: ``X[X_LAW0:]``: the controller's block, where the laws' declared states sit.
X_LAW0 = N_PLANT

# ---- sampler state S ------------------------------------------------------------------
# the last command the law computed and the one the valve receives, the last measured
# rod position (for the difference velocity), what the law used at the last sample
# (velocity, disturbance estimate), the number of samples taken, then the delay line.
S_UCMD, S_UVALVE, S_X1M, S_X2C, S_DHAT, S_COUNT = range(6)
S_DELAY0 = 6

# ---- log channels -------------------------------------------------------------------
# ``Pb``, ``Ps`` are the physical chamber pressures; ``u`` is the controller's command and
# ``u_valve`` what the valve receives (delayed, then saturated at ``plant.command_limit``).
LOG_CHANNELS = ("t", "x1", "x2", "x2_hat", "Pb", "Ps", "x1d", "dx1d", "z1", "u",
                "D_hat", "W_norm", "f_total", "u_valve")
(L_T, L_X1, L_X2, L_X2HAT, L_PB, L_PS, L_X1D, L_DX1D, L_Z1, L_U,
 L_DHAT, L_WNORM, L_FTOT, L_UVALVE) = range(14)
N_CHANNELS = 14

# ---- metrics accumulators -----------------------------------------------------------
(A_N, A_SUM_Z1SQ, A_MAX_Z1, A_N_AFTER, A_SUM_Z1SQ_AFTER, A_MAX_Z1_AFTER,
 A_FIRST_VIOLATION, A_SUM_USQ, A_MAX_U, A_EVENT_T, A_MIN_P, A_MAX_P,
 A_SAT_T, A_CAV_B, A_CAV_S, A_FIRST_CAV, A_RELIEF_B, A_RELIEF_S, A_MAX_U_AFTER) = range(19)
# what a reviewer reads (:mod:`hydroknee.sim.review`): the high-pass filter's two states
# and its last output, the settled sums of its square and of the reference velocity's
# square, its sign changes; per chamber the time above the cavitation floor since the
# last step at it and the episodes; the last command, the sum of its changes and their
# count (settled samples); the supply energy and the positive and negative mechanical
# work.
(A_HP_S1, A_HP_S2, A_HP_Y, A_SUM_HPSQ_AFTER, A_SUM_VREFSQ_AFTER, A_HP_CROSS,
 A_ABOVE_B, A_ABOVE_S, A_EPISODES_B, A_EPISODES_S, A_U_LAST, A_SUM_DU, A_N_DU,
 A_SUPPLY_E, A_WORK_POS, A_WORK_NEG) = range(19, 35)
# the leg's (hydroknee.sim.review.accumulate_leg): the largest knee speed [rad/s], the
# smallest and largest rod position [m] (the knee angle's, through (11)), the sum of the
# human's torque squared [N^2 m^2] and its largest magnitude [N m].
A_LEG_SPEED, A_LEG_QMIN, A_LEG_QMAX, A_HUMAN_SQ, A_HUMAN_MAX = range(35, 40)
N_ACC = 40

# ---- status codes -------------------------------------------------------------------
OK = 0
END_STOP_B = 1  # chamber b volume reached zero (rod fully retracted)
END_STOP_S = 2  # chamber s volume reached zero (rod fully extended)
OUT_OF_REACH = 3  # actuator length outside the linkage's triangle
BARRIER = 4  # |z1| >= kb under a barrier law
NON_FINITE = 5  # non-finite state or control
UNSTABLE = 6  # a step left the valid range far beyond what the rod could travel in it
NO_STEP = 7  # simulation.dt = "auto" found no plant step (set by the batch; no kernel run)
CONTROLLER_ERROR = 8  # a user's Python law failed (import, method, exception, bad command)

EVENTS = {
    OK: None,
    END_STOP_B: "end_stop_b",
    END_STOP_S: "end_stop_s",
    OUT_OF_REACH: "out_of_reach",
    BARRIER: "barrier_violation",
    NON_FINITE: "non_finite",
    UNSTABLE: "integration_unstable",
    NO_STEP: "no_plant_step",
    CONTROLLER_ERROR: "controller_error",
}
