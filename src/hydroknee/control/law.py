"""The controller of section 3 in the one shape every caller uses: measurement and its
own state in, command and its state update out.

- :func:`control_law`: the errors, virtual laws and the command (15)-(37) / (53)-(63),
  and the network output with its adaptation (38) written in affine form.
- :func:`law_rates`: continuous control, the rates of the controller's states (27),
  (38), (51), integrated with the plant by RK4 at every stage (the ``solve_ivp``
  cross-check's form).
- :func:`backstepping_law_sample`: sampled-data control, one evaluation per sample period ``T``
  and the exact update of the controller's states over the period with the
  measurements frozen (zero-order hold): the disturbance observer (27) by
  :func:`~hydroknee.control.disturbance_observer.dob_sample`, the high-gain observer
  (51) by :func:`~hydroknee.observers.high_gain.hgo_sample`, the weights (38) by
  :func:`~hydroknee.control.rbf.rbf_update` in its one-sample form. Each of these
  linear updates is exact for frozen inputs and stable for every ``T``; what remains
  is the sampling itself, whose error is first order in ``T`` (docs/sampled-data.md).

The simulator (:mod:`hydroknee.sim.closed_loop`), the real-time object
(:class:`hydroknee.realtime.Controller`) and python-control's system
(:mod:`hydroknee.interop.python_control`) call these functions (the sampled one through
:func:`hydroknee.control.dispatch.law_sample`); there is no second copy.
"""

from __future__ import annotations

import math

import numpy as np

from pydantic import Field

from .._jit import kernel
from ..fields import Record
from ..observers.high_gain import hgo_rates, hgo_sample, hgo_sample_matrices, hgo_velocity
from ..plant.cylinder import chamber_pressure, load_acceleration
from ..sensors import difference_velocity
from .. import layout as L
from ..problems import STROKE_KEYS, Check, Problem
from .backstepping import control_voltage, virtual_laws
from .declaration import Law, State, Style
from .disturbance_observer import dob_rate, dob_sample, dob_sample_constant
from .rbf import rbf_constants, rbf_sample_constants, rbf_update
from .valve_inverse import model_deadband_inverse

#: The backstepping law's switches that the named controllers set (its table's keys;
#: a named controller of another law has none of them: each is ``False`` in its set).
SWITCHES = ("output_feedback", "disturbance_observer", "barrier")


class BacksteppingParams(Record):
    """The backstepping law of section 3 (controller.kind = "backstepping", control.law).

    Its switches (state or output feedback, the disturbance observer, the barrier) and
    its gains: the scenario table ``[controller.backstepping]``."""

    output_feedback: bool = Field(
        False, description="estimate the velocity with the high-gain observer (51)"
    )
    disturbance_observer: bool = Field(True, description="use the disturbance observer (27)-(28)")
    barrier: bool = Field(
        True, description="barrier Lyapunov term z1/(kb^2 - z1^2) in (31); false uses z1"
    )
    direction_aware_gain: bool = Field(
        False, description="use tau g(x1) as the input gain when the velocity estimate is negative"
    )
    k1: float = Field(20.0, gt=0, description="k1: gain of the virtual law (19) [1/s]")
    k2: float = Field(60.0, gt=0, description="k2: gain of the virtual law (31) [1/s]")
    k3: float = Field(100.0, gt=0, description="k3: gain of the control law (37) [1/s]")
    kd: float = Field(5.0, gt=0, description="kd: disturbance observer gain (27) [1/s]")
    rbf_nodes: int = Field(11, ge=1, le=64, description="number of RBF nodes [-]")
    rbf_center_min: float = Field(-1.5, description="first RBF centre value [-]")
    rbf_center_max: float = Field(1.5, description="last RBF centre value [-]")
    rbf_width: float = Field(1.0, gt=0, description="c_i: RBF width (not given by the paper) [-]")
    adaptation_gain: float = Field(120.0, gt=0, description="Phi_h: NN adaptation gain (38) [-]")
    sigma: float = Field(0.01, ge=0, description="sigma_h: sigma-modification (38) [-]")
    initial_weight: float = Field(0.0, description="W_hat(0), every component [-]")
    observer_epsilon: float = Field(0.002, gt=0, description="epsilon of the high-gain observer (51) [s]")
    observer_beta1: float = Field(
        2.0, gt=0, description="beta1 of the high-gain observer (51) (not given; 2 = critical) [-]"
    )


#: The backstepping law's slots of the parameter vector: its own slice from
#: :data:`hydroknee.layout.LAW0`, filled by its declaration's ``pack``.
(K1, K2, K3, KD, RBF_V0, RBF_DV, RBF_INV_C2, RBF_DECAY, PHI, SIGMA, EPS, BETA1, OF,
 DOB, DAG, E_DOB, W_A, W_B, HGO_F11, HGO_F12, HGO_F21, HGO_F22, HGO_G1, HGO_G2) = range(
    L.LAW0, L.LAW0 + 24)

#: The backstepping law's states, in the controller's block of ``X`` from
#: :data:`hydroknee.layout.X_LAW0` (slots 3 to 5 are the baselines'). None is logged as
#: a column of its own: a run's shared columns ``D_hat`` (the estimate (28) from
#: ``Z_hat``), ``W_norm`` (``|W_hat|``) and ``x2_hat`` (under output feedback
#: ``w2 / epsilon``, (51)) show them.
STATES = (
    State("Z_hat", "m/s^2", 0, "the disturbance observer's state (27)"),
    State("w1", "m", 1, "the high-gain observer's estimate of x1 (51)",
          initial=lambda config, x0: x0 if config.initial.observer == "rod" else 0.0),
    State("w2", "m", 2, "the high-gain observer's estimate of epsilon x2 (51)"),
    State("W_hat", "-", 6, "the RBF network's weights (38)",
          initial=lambda config, x0: config.controller.backstepping.initial_weight,
          count=lambda controller: controller.backstepping.rbf_nodes),
)
#: The indices of those states in ``X`` (the weights ``W_hat[0:N]`` from ``W0`` on).
ZHAT, W1, W2, W0 = (L.X_LAW0 + x.slot for x in STATES)


@kernel
def control_law(x1, x2c, x3, x1d, dx1d, X, p, W_target, a_w, b_w):
    """The command of (37) / (63) and the errors it comes from.

    Parameters
    ----------
    x1, x2c, x3 : float
        Rod position [m], the velocity the law uses [m/s] and the load acceleration
        ``(Pb Ab - Ps As)/m`` (5) [m/s^2].
    x1d, dx1d : float
        Desired rod position [m] and velocity [m/s].
    X : ndarray
        State array holding ``Z_hat`` and the weights (:data:`STATES`).
    p : ndarray
        Parameter vector.
    W_target : ndarray
        Receives ``a_w W_i + b_w Pi_i z3`` at the weights' positions: the rates of (38)
        (a rate array) or the weights one sample later (``X`` itself).
    a_w, b_w : float
        Coefficients of that affine form (:func:`~hydroknee.control.rbf.rbf_update`).

    Returns
    -------
    tuple
        ``(status, u [V], z1 [m], z2 [m/s], D_hat [m/s^2])``; status ``BARRIER`` (and
        ``u`` not computed, ``W_target`` untouched) when ``|z1| >= kb`` under the
        barrier law, which is undefined there.
    """
    m = p[L.M_CTRL]
    c = p[L.C]
    use_barrier = p[L.BLF] != 0.0
    z1, dz1, alpha1, z2, D_hat, alpha2 = virtual_laws(
        x1, x2c, x1d, dx1d, X[ZHAT], m, c, p[K1], p[K2], p[KD], p[L.KB],
        p[DOB] != 0.0, use_barrier)
    if use_barrier and abs(z1) >= p[L.KB]:
        return L.BARRIER, 0.0, z1, z2, D_hat
    z3 = x3 - alpha2  # (15)
    W_Pi = rbf_update(x1, x2c, z1, dz1, alpha1, alpha2, X, W_target, W0,
                      X.shape[0] - W0, p[RBF_V0], p[RBF_DV], p[RBF_INV_C2],
                      p[RBF_DECAY], z3, a_w, b_w)  # Lemma 3, (38)
    u = control_voltage(x1, x2c, z3, W_Pi, p[K3], m, p[L.AB], p[L.AS], p[L.VB], p[L.VS],
                        p[L.BETA_CTRL], p[L.KV_CTRL], p[L.TAU], p[DAG] != 0.0)  # (37)
    return L.OK, u, z1, z2, D_hat


@kernel
def law_rates(X, x1d, dx1d, p, dX):
    """Continuous control: the command from the state ``X`` and the rates of the
    controller's states written into ``dX`` (27), (38), (51).

    The law reads the plant's position, pressures and (under state feedback) velocity
    exactly; output feedback uses the high-gain observer's estimate.

    Returns
    -------
    tuple
        ``(status, u, z1, x2c, D_hat)`` as :func:`control_law`, with the velocity the
        law used.
    """
    output_feedback = p[OF] != 0.0
    x1 = X[L.XP]
    x2c = hgo_velocity(X[W2], p[EPS]) if output_feedback else X[L.VP]  # (51)
    Pb = chamber_pressure(X[L.PB], p[L.P_CLAMP], p[L.P_MIN], p[L.P_MAX])
    Ps = chamber_pressure(X[L.PS], p[L.P_CLAMP], p[L.P_MIN], p[L.P_MAX])
    x3 = load_acceleration(Pb, Ps, p[L.AB], p[L.AS], p[L.M_CTRL])  # (5)
    st, u, z1, z2, D_hat = control_law(x1, x2c, x3, x1d, dx1d, X, p, dX,
                                       -p[PHI] * p[SIGMA], p[PHI])
    if st != L.OK:
        return st, u, z1, x2c, D_hat
    u = model_deadband_inverse(u, p)  # (4) inverted (sf-dbi)
    for i in range(W2 + 1, W0):  # the block's slots of the baselines (sampled-data only)
        dX[i] = 0.0
    dX[ZHAT] = dob_rate(x3, x2c, D_hat, p[L.C] / p[L.M_CTRL], p[KD]) if p[DOB] != 0.0 \
        else 0.0  # (27)
    if output_feedback:
        dw1, dw2 = hgo_rates(X[W1], X[W2], x1, p[EPS], p[BETA1])  # (51)
        dX[W1] = dw1
        dX[W2] = dw2
    else:
        dX[W1] = 0.0
        dX[W2] = 0.0
    return L.OK, u, z1, x2c, D_hat


@kernel
def backstepping_law_sample(t, x1d, dx1d, ddx1d, x1m, x2m, Pbm, Psm, X, S, p):
    """Sampled-data control: one sample of the law at the measurement, and the exact
    update of the controller's states over the sample period ``p[T_S]``. With ``p[DBI]``
    the command passes through the deadband inverse (``sf-dbi``). The compiled dispatch
    (:func:`hydroknee.control.dispatch.law_sample`) calls it for
    ``controller.kind = "backstepping"``.

    Parameters
    ----------
    t : float
        Time of the sample [s].
    x1d, dx1d, ddx1d : float
        Desired rod position [m], velocity [m/s] and acceleration [m/s^2] at the sample
        time (:func:`hydroknee.sim.closed_loop.reference_at`); the backstepping law
        reads the first two, the baselines' feed-forward the acceleration too.
    x1m, x2m, Pbm, Psm : float
        Measured rod position [m], velocity [m/s] (read only under state feedback with
        ``sensor.velocity = "exact"``), chamber pressures [Pa].
    X : ndarray
        Controller states at their layout positions (``Z_hat``, ``w1``, ``w2``,
        weights); advanced by one period in place.
    S : ndarray
        Sampler state (layout ``S_*``): the previous measured position is read and the
        command, the velocity used, ``D_hat`` and the sample count are written.
    p : ndarray
        Parameter vector.

    Returns
    -------
    tuple
        ``(status, u [V], z1 [m])``; status ``BARRIER`` when ``|z1| >= kb`` under the
        barrier law (the states are then left as they were).
    """
    T = p[L.T_S]
    use_hgo = p[OF] != 0.0 or p[L.VEL_MODE] == L.VEL_OBSERVER
    if use_hgo:
        x2c = hgo_velocity(X[W2], p[EPS])  # (51)
    elif p[L.VEL_MODE] == L.VEL_DIFFERENCE:
        x2c = difference_velocity(x1m, S[L.S_X1M], S[L.S_COUNT], T)
    else:
        x2c = x2m
    x3 = load_acceleration(Pbm, Psm, p[L.AB], p[L.AS], p[L.M_CTRL])  # (5)
    Z_hat = X[ZHAT]
    st, u, z1, z2, D_hat = control_law(x1m, x2c, x3, x1d, dx1d, X, p, X, p[W_A], p[W_B])
    if st != L.OK:
        return st, u, z1
    u = model_deadband_inverse(u, p)  # (4) inverted (sf-dbi)
    if p[DOB] != 0.0:
        X[ZHAT] = dob_sample(Z_hat, x3, x2c, z2, p[L.C] / p[L.M_CTRL], p[KD], p[E_DOB])
    if use_hgo:
        w1, w2 = hgo_sample(X[W1], X[W2], x1m, p[HGO_F11], p[HGO_F12], p[HGO_F21],
                            p[HGO_F22], p[HGO_G1], p[HGO_G2])
        X[W1] = w1
        X[W2] = w2
    S[L.S_X1M] = x1m
    S[L.S_UCMD] = u
    S[L.S_X2C] = x2c
    S[L.S_DHAT] = D_hat
    S[L.S_COUNT] += 1.0
    return L.OK, u, z1


def _pack(controller, T: float) -> dict[int, float]:
    """The backstepping law's slots of the parameter vector: its gains, the network's
    constants, its observers' switches (off for the open-loop controller, which has no
    observers or network; the barrier's switch is shared, :data:`hydroknee.layout.BLF`) and, under sampled-data control (``T > 0``
    [s]), the exact one-sample updates of (27), (38) and (51)."""
    ct = controller.backstepping
    v0, dv, inv_c2, decay = rbf_constants(ct.rbf_nodes, ct.rbf_center_min, ct.rbf_center_max,
                                          ct.rbf_width)
    if T > 0:
        e_dob = dob_sample_constant(ct.kd, T)
        w_a, w_b = rbf_sample_constants(ct.adaptation_gain, ct.sigma, T)
        F, G = hgo_sample_matrices(ct.observer_epsilon, ct.observer_beta1, T)
    else:  # continuous control: the rates of (27), (38), (51) are used instead
        e_dob, w_a, w_b, F, G = 0.0, 0.0, 0.0, np.zeros((2, 2)), np.zeros(2)
    on = not controller.open_loop
    return {
        K1: ct.k1, K2: ct.k2, K3: ct.k3, KD: ct.kd, DAG: ct.direction_aware_gain,
        RBF_V0: v0, RBF_DV: dv, RBF_INV_C2: inv_c2, RBF_DECAY: decay,
        PHI: ct.adaptation_gain, SIGMA: ct.sigma,
        EPS: ct.observer_epsilon, BETA1: ct.observer_beta1,
        OF: ct.output_feedback and on, DOB: ct.disturbance_observer and on,
        E_DOB: e_dob, W_A: w_a, W_B: w_b,
        HGO_F11: F[0, 0], HGO_F12: F[0, 1], HGO_F21: F[1, 0], HGO_F22: F[1, 1],
        HGO_G1: G[0], HGO_G2: G[1],
    }


#: The sampled law is refused from this fraction of the sampled loop's stability bound
#: (:func:`sampled_stability_bound`) and warned about from the second: measured on the
#: ``retuned`` preset, state feedback diverged from 0.94 (no delay), 0.67 (one sample) and
#: 0.69 (two samples) of the bound (docs/sampled-data.md).
SAMPLED_ERROR_FRACTION = 0.6
_MEASURED_ONSET = {0: "measured: the retuned state-feedback loop diverges from 0.94 of it",
                   1: "measured: the retuned state-feedback loop diverges from 0.67 of it",
                   2: "measured: the retuned state-feedback loop diverges from 0.69 of it"}
_UNMEASURED = "not measured at this delay"
SAMPLED_WARNING_FRACTION = 0.3
#: ``(delay + 1) T / epsilon`` from which the law fed by the high-gain observer is
#: refused (half of it: a warning); measured on the ``retuned`` preset, output feedback
#: diverged from 0.31 (no delay) and 0.39 (one sample) and ran at 0.24 and 0.31.
OBSERVER_SAMPLE_LIMIT = 0.3

#: The paper's stability conditions: lower bounds (strict) of the gains.
STABILITY_STATE = {"k1": 0.0, "k2": 1.0, "k3": 1.0, "kd": 1.0}
STABILITY_OUTPUT = {"k1": 0.0, "k2": 1.5, "k3": 1.5, "kd": 1.0}


# -- its own checks (validation's registry runs them: Law.checks) --


def _initial_barrier_error(ctx) -> list[Problem]:
    barrier = [name for name, s in ctx.selected.items() if s["barrier"]]
    if not (barrier and ctx.reference_in_reach and ctx.initial_ok):
        return []
    ct = ctx.scenario.controller
    x0 = ctx.x0
    x1d0 = ctx.desired_rod_at(0.0)
    z10 = x0 - x1d0  # nan (an absurd frequency) is reported by the step check
    if not abs(z10) >= ct.kb:
        return []
    return [Problem(
        "controller.kb", ct.kb,
        f"> |z1(0)| = {abs(z10):.6g} m, or initial.rod_position inside "
        f"({x1d0 - ct.kb:.6g}, {x1d0 + ct.kb:.6g}) m",
        f"the initial tracking error z1(0) = x1(0) - x1d(0) = {x0:.6g} - ({x1d0:.6g}) "
        f"= {z10:.6g} m is already at or beyond kb; the barrier law of "
        f"{', '.join(barrier)} is undefined there")]


def _stability_conditions(ctx) -> list[Problem]:
    families = {False: ("state feedback", STABILITY_STATE, "section 3.1, after eq 44"),
                True: ("output feedback", STABILITY_OUTPUT, "section 3.2, after eq 68")}
    problems = []
    for k in ("k1", "k2", "k3", "kd"):
        value = getattr(ctx.scenario.controller.backstepping, k)
        broken, strictest = [], -math.inf
        for of, (label, cond, where) in families.items():
            names = [n for n, s in ctx.closed_loop_laws.items()
                     if s["output_feedback"] == of
                     and (k != "kd" or s["disturbance_observer"])]
            if not names:
                continue
            strictest = max(strictest, cond[k])
            if not value > cond[k]:
                broken.append(f"{k} > {cond[k]:g} for {label} ({', '.join(names)}; {where})")
        if broken:
            problems.append(Problem(
                f"controller.backstepping.{k}", value, f"> {strictest:g} 1/s",
                "violates the paper's stability condition " + " and ".join(broken),
                severity="warning", depends=(f"controller.backstepping.{k}",)))
    return problems


def _sampled_law_stability(ctx) -> list[Problem]:
    sc = ctx.scenario
    ct = sc.controller
    T, d = ct.sample_period, ct.delay_samples
    if T == 0.0 or not ctx.closed_loop_laws:
        return []
    delay = "no delay" if d == 0 else f"{d} sample{'s' if d > 1 else ''} of delay"
    deps = ("controller.sample_period", "controller.delay_samples")
    problems = []
    rate, what, keys = ctx.sampled_law_limit()
    bound = ctx.sampled_stability_bound(d)
    kT = rate * T
    if kT >= SAMPLED_WARNING_FRACTION * bound:
        error = kT >= SAMPLED_ERROR_FRACTION * bound
        limit = (SAMPLED_ERROR_FRACTION if error else SAMPLED_WARNING_FRACTION) * bound / rate
        verdict = ("the sampled law is unstable" if error
                   else "close to the sampled law's stability limit")
        problems.append(Problem(
            "controller.sample_period", T,
            f"< {limit:.4g} s at {delay}, or smaller gains",
            f"{verdict}: {what} = {rate:.4g} 1/s times the sample period {T!r} s is {kT:.3g}, "
            f"{kT / bound:.2f} of the bound kT = {bound:.3g} of the sampled loop "
            f"z[n+1] = z[n] - kT z[n-d] with {delay} ({_MEASURED_ONSET.get(d, _UNMEASURED)}; "
            f"refused from {SAMPLED_ERROR_FRACTION:g})",
            severity="error" if error else "warning", depends=deps + keys))
    observed = [n for n, s_ in ctx.selected.items() if s_["output_feedback"]]
    if sc.sensor.velocity == "observer":
        observed = list(ctx.closed_loop_laws)
    if observed:
        ratio = (d + 1) * T / ct.backstepping.observer_epsilon
        if ratio >= 0.5 * OBSERVER_SAMPLE_LIMIT:
            error = ratio >= OBSERVER_SAMPLE_LIMIT
            limit = (1.0 if error else 0.5) * OBSERVER_SAMPLE_LIMIT * ct.backstepping.observer_epsilon / (d + 1)
            verdict = ("the sampled law with the high-gain observer is unstable" if error
                       else "close to the stability limit of the sampled law with the "
                       "high-gain observer")
            problems.append(Problem(
                "controller.sample_period", T, f"< {limit:.4g} s at {delay} "
                f"(epsilon = {ct.backstepping.observer_epsilon!r} s), or a slower observer",
                f"{verdict} ({', '.join(observed)}): (delay + 1) T / epsilon = {ratio:.3g} "
                f"(measured: the retuned output-feedback loop diverges from 0.31 without "
                f"delay and 0.39 with one sample; refused from {OBSERVER_SAMPLE_LIMIT:g})",
                severity="error" if error else "warning",
                depends=deps + ("controller.backstepping.observer_epsilon",)))
    return problems

INITIAL_BARRIER_ERROR = Check("initial_barrier_error", ("controller.kb", "initial.rod_position",
                                                        "reference.frequency") + STROKE_KEYS,
                              _initial_barrier_error, stage="initial")
STABILITY_CONDITIONS = Check("stability_conditions", ("controller.backstepping.k1", "controller.backstepping.k2",
                                                      "controller.backstepping.k3", "controller.backstepping.kd"),
                             _stability_conditions, stage="gains")
SAMPLED_LAW_STABILITY = Check("sampled_law_stability", (
    "controller.sample_period", "controller.delay_samples", "controller.backstepping.k1", "controller.backstepping.k2",
    "controller.backstepping.k3", "controller.backstepping.kd", "controller.backstepping.observer_epsilon", "sensor.velocity"),
    _sampled_law_stability, stage="sampled")


#: The six controllers of the paper's study and the switches that define them.
STUDY_CONTROLLERS: dict[str, dict[str, bool]] = {
    "sf": dict(output_feedback=False, disturbance_observer=True, barrier=True),
    "of": dict(output_feedback=True, disturbance_observer=True, barrier=True),
    "sf-nodob": dict(output_feedback=False, disturbance_observer=False, barrier=True),
    "of-nodob": dict(output_feedback=True, disturbance_observer=False, barrier=True),
    "sf-noblf": dict(output_feedback=False, disturbance_observer=True, barrier=False),
    "of-noblf": dict(output_feedback=True, disturbance_observer=True, barrier=False),
}

#: The backstepping law's declaration (:mod:`hydroknee.control.registry`): the study's
#: six controllers and the state-feedback law with a deadband inverse (``sf-dbi``). Its
#: parameters are the table ``[controller.backstepping]`` (:class:`BacksteppingParams`);
#: its fair-search box is the plant presets'
#: own (:mod:`hydroknee.paper.search.retune`); its checks are its initial barrier
#: error, the paper's stability conditions and its sampled loop (above), which
#: validation runs (:mod:`hydroknee.validation.registry`).
LAW = Law(
    kind="backstepping", code=0, slots=24, barrier=True,
    summary="the backstepping law of section 3 (its switches and gains: controller.backstepping)",
    module=__name__, record=BacksteppingParams,
    controllers={
        **{name: dict(switches, kind="backstepping", deadband_inverse=False)
           for name, switches in STUDY_CONTROLLERS.items()},
        "sf-dbi": dict(kind="backstepping", output_feedback=False, disturbance_observer=True,
                       barrier=True, deadband_inverse=True),
    },
    styles={
        "sf": Style("tab:blue", "state feedback (SF)", "-"),
        "of": Style("tab:orange", "output feedback (OF)", "-"),
        "sf-nodob": Style("tab:green", "SF without DOB", "--"),
        "of-nodob": Style("tab:red", "OF without DOB", "--"),
        "sf-noblf": Style("tab:purple", "SF without BLF", "-"),
        "of-noblf": Style("tab:brown", "OF without BLF", "--"),
        "sf-dbi": Style("tab:cyan", "SF with deadband inverse", ":"),
    },
    pack=_pack, sample=backstepping_law_sample, sampled_only=False,
    fair=("sf", "of", "sf-noblf", "sf-dbi"), states=STATES,
    checks=(INITIAL_BARRIER_ERROR, STABILITY_CONDITIONS, SAMPLED_LAW_STABILITY),
)
