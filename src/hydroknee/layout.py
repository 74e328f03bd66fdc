"""Index layout of the flat arrays the compiled kernels exchange.

The kernel takes one float64 parameter vector ``p`` (built by
:func:`hydroknee.sim.packing.pack`), a state vector ``X`` (plant and controller), a
sampler state ``S`` (what the sampled-data controller and the valve's delay line keep
between samples), and fills a log and a metrics vector. These names are the one
definition of each position.
"""

from __future__ import annotations

# ---- parameter vector p -------------------------------------------------------------
(M, C, AB, AS, BETA_E, VB, VS, KV, B_UP, B_LO, CLI, CLE, TAU,
 D5, D6, D7, Q_OFF, Q_MEAN, Q_AMP, Q_FREQ,
 DIST_SCALE, DIST_FREQ, FD_SIN, FD_COS, FD_RAND, FD_CONST, FE_SIN, FE_COS, FE_CONST,
 K1, K2, K3, KD, KB, RBF_V0, RBF_DV, RBF_INV_C2, RBF_DECAY, PHI, SIGMA, EPS, BETA1,
 OF, DOB, BLF, DAG,
 DT, X_MIN, X_MAX, L_MIN, L_MAX, SETTLE,
 SAMPLE_N, DELAY, E_DOB, W_A, W_B, HGO_F11, HGO_F12, HGO_F21, HGO_F22, HGO_G1, HGO_G2,
 T_S, POS_RES, POS_NOISE, P_NOISE, VEL_MODE,
 VALVE_MODEL, U_LIM, P_SUP, P_TANK, Q_RATED, INV_SQRT_DPN, DP_LAM, E_POS, E_NEG,
 SP_W, SP_Z, P_CLAMP, P_MIN, P_MAX, FRICTION, F_COULOMB, F_STRIBECK, V_STRIBECK, V_FRICTION,
 KV_CTRL, OPEN_LOOP, IN_KIND, IN_OFFSET, IN_AMP, IN_F0, IN_F1, IN_T0, IN_T1,
 CTRL_KIND, DBI, DBI_BAND, PID_KP, PID_KI, PID_KD, PID_FA, PID_KA, PID_AW,
 LADRC_WC, LADRC_KA, ESO_F11, ESO_F12, ESO_F21, ESO_F22, ESO_GV1, ESO_GV2, ESO_GY1,
 ESO_GY2, REF_KIND, REF_N, REF_T0, REF_PERIOD,
 M_CTRL, BETA_CTRL, B_UP_CTRL, B_LO_CTRL,
 SMC_LAM, SMC_K, SMC_PHI, SMC_KA, SMC_AW,
 ESO_L1, ESO_L2) = range(130)
#: ``p[HP_B0]``, ``p[HP_A1]``, ``p[HP_A2]``: the chatter metrics' high-pass filter at the
#: plant step (:func:`hydroknee.sim.review.highpass_coefficients`).
HP_B0, HP_A1, HP_A2 = 130, 131, 132
#: ``p[AIR_X0]``, ``p[AIR_N]``: see below (:mod:`hydroknee.plant.fluid`).
AIR_X0, AIR_N = 133, 134
#: ``p[IN_N]``, ``p[IN_BASE]``, ``p[IN_TOL]``: a recorded open-loop input
#: (``input.kind = "table"``, :mod:`hydroknee.input_table`): its number of rows, where its
#: times [s] and then its values [V] start in ``p`` (after a table reference's spline),
#: and how early a row counts as reached [s].
IN_N, IN_BASE, IN_TOL = 135, 136, 137
N_PARAMS = 138

#: ``p[M_CTRL]``, ``p[BETA_CTRL]``, ``p[B_UP_CTRL]``, ``p[B_LO_CTRL]`` and ``p[KV_CTRL]``
#: are the controller's model of the plant (``controller.mass``, ``bulk_modulus``,
#: ``deadband_upper``, ``deadband_lower``, ``valve_gain``): the laws read these, the
#: plant ``M``, ``BETA_E``, ``B_UP``, ``B_LO``, ``KV``. By default they are equal.

#: ``p[AIR_X0]``, ``p[AIR_N]``: the entrained air of :mod:`hydroknee.plant.fluid`
#: (``plant.air_fraction``, ``plant.polytropic_exponent``); with air ``p[BETA_E]`` is the
#: liquid's modulus, and ``p[AIR_X0] = 0`` is the constant modulus of (2).

#: ``p[ESO_F11:ESO_GY2+1]``, ``p[ESO_L1]``, ``p[ESO_L2]``: the LADRC's observer in the
#: form ``controller.ladrc.observer`` chose, as data
#: (:func:`hydroknee.control.ladrc.eso_sample_constants`): the correction gains (zero in
#: the prediction form) and the update after the command.

#: ``p[CTRL_KIND]``: the law (``controller.kind``): the backstepping law of section 3,
#: PID with feed-forward (:mod:`hydroknee.control.pid`), linear ADRC
#: (:mod:`hydroknee.control.ladrc`), sliding mode with a boundary layer
#: (:mod:`hydroknee.control.smc`), or a user's law written in Python
#: (:mod:`hydroknee.control.python_law`: its command is computed outside the kernel).
KIND_BACKSTEPPING, KIND_PID, KIND_LADRC, KIND_SMC, KIND_PYTHON = 0, 1, 2, 3, 4
CONTROLLER_KINDS = {"backstepping": KIND_BACKSTEPPING, "pid": KIND_PID, "ladrc": KIND_LADRC,
                    "smc": KIND_SMC, "python": KIND_PYTHON}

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
# plant (xp, vp, Pb, Ps, spool position xs, spool velocity), disturbance observer Z_hat,
# high-gain observer (w1, w2), the baselines' states (C0, C1, C2: the PID's integral of
# the error, filtered error rate and last error; the LADRC's observer states z1, z2; the
# sliding mode's integral of the error in C0),
# then the RBF weights W_hat[0:N]. The pressure states are
# the chambers' liquid content expressed as a pressure; with the cavitation clamp on the
# physical pressure is :func:`hydroknee.plant.cylinder.chamber_pressure` of them. The
# spool position is in volts (the command that holds it in steady state); without spool
# dynamics (``plant.spool_bandwidth = 0``) both spool states stay at zero.
XP, VP, PB, PS, XSP, VSP, ZHAT, W1, W2, C0, C1, C2 = range(12)
W0 = 12
#: Number of plant states (the sampled-data loop integrates only these by RK4).
N_PLANT = 6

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
N_ACC = 35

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
