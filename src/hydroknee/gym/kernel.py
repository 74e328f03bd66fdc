"""The environment's compiled step: the simulator's own kernels, one sample at a time.

:func:`advance` applies the agent's command at sample ``k`` exactly as the simulator's
sampler applies a law's (:func:`hydroknee.sim.closed_loop.sample_controller`): the
command passes the valve's delay line (:func:`hydroknee.sim.delay.valve_delay`), then
the plant alone is integrated to the next sample by
:func:`hydroknee.sim.closed_loop.plant_steps` under the held valve command.
:func:`observe` measures at the sample by the sensor model
(:func:`hydroknee.sensors.measure`) and evaluates the reference there
(:func:`hydroknee.sim.closed_loop.reference_at`). No equation of the plant, the sensor
or the reference is written here.
"""

from __future__ import annotations


from .._jit import kernel
from ..sensors import difference_velocity, measure
from ..sim import layout as L
from ..sim.closed_loop import plant_steps, reference_at
from ..sim.delay import valve_delay


@kernel(allocates=True)
def advance(X, S, p, rand, k, u, n_steps, per_draw):
    """Apply the command ``u`` [V] at sample ``k`` and integrate to sample ``k + 1``.

    Parameters
    ----------
    X : ndarray
        State (:func:`hydroknee.sim.packing.initial_state`); the plant's entries are
        advanced in place (on an event: the last valid state).
    S : ndarray
        Sampler state (:func:`hydroknee.sim.packing.sampler_state`): the command is
        stored at ``S[S_UCMD]``, the valve's at ``S[S_UVALVE]``, the delay line after.
    p : ndarray
        Parameter vector (:func:`hydroknee.sim.packing.pack`).
    rand : ndarray
        The run's random disturbance draws (:func:`hydroknee.disturbance.random_samples`).
    k : int
        The sample index; the sample is at step ``k N`` (``N = p[SAMPLE_N]`` steps of
        ``p[DT]`` per sample).
    u : float
        The command [V], before the delay line and the command limit.
    n_steps, per_draw : int
        Steps of the whole run; steps per random draw.

    Returns
    -------
    int
        The status of :func:`~hydroknee.sim.closed_loop.plant_steps`: ``OK`` or the
        event (end stop, reach, non-finite state, unstable step).
    """
    S[L.S_UCMD] = u
    valve_delay(S, u, k, p)
    N = int(p[L.SAMPLE_N])
    start = k * N
    n = min(N, n_steps - start)
    if n <= 0:
        return L.OK
    return plant_steps(X, S[L.S_UVALVE], p, rand, start, n, n_steps, per_draw)


@kernel
def observe(X, S, p, noise, k, inv_scale, bound, obs):
    """The observation at sample ``k`` (time ``k N dt``), written into ``obs``.

    The measurement of :func:`hydroknee.sensors.measure` (noise row ``k``), the velocity
    the sensor provides (``sensor.velocity``: the plant's, the difference of measured
    positions by :func:`hydroknee.sensors.difference_velocity`, or 0 for ``observer``),
    the reference at the sample time and the measured error, each multiplied by
    ``inv_scale`` (powers of two: exact) and clipped to ``+-bound`` (a value that is not
    a number reads 0). The measured position is kept in ``S[S_X1M]`` for the next
    difference and ``S[S_COUNT]`` counts the samples observed.

    Returns
    -------
    tuple of float
        ``(t [s], z1 [m])``: the sample time and the true tracking error
        ``x1 - x1d`` of the state.
    """
    N = int(p[L.SAMPLE_N])
    t = (k * N) * p[L.DT]
    x1d, dx1d, ddx1d = reference_at(t, p)
    x1m, x2, Pbm, Psm = measure(X, noise, k, p)
    mode = p[L.VEL_MODE]
    if mode == L.VEL_DIFFERENCE:
        x2 = difference_velocity(x1m, S[L.S_X1M], S[L.S_COUNT], p[L.T_S])
    elif mode == L.VEL_OBSERVER:
        x2 = 0.0
    S[L.S_X1M] = x1m
    S[L.S_COUNT] = k + 1.0
    obs[0] = x1m
    obs[1] = x2
    obs[2] = Pbm
    obs[3] = Psm
    obs[4] = x1d
    obs[5] = dx1d
    obs[6] = ddx1d
    obs[7] = x1m - x1d
    for i in range(obs.shape[0]):
        v = obs[i] * inv_scale[i]
        if not v == v:
            v = 0.0
        elif v > bound:
            v = bound
        elif v < -bound:
            v = -bound
        obs[i] = v
    return t, X[L.XP] - x1d


__all__ = ["advance", "observe"]
