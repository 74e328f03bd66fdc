"""One run of a user's Python law (``controller.kind = "python"``) on the simulator's loop.

The loop calls Python once per sample and the compiled kernel for everything else:

1. :func:`hydroknee.sim.law_inputs.sample_inputs` (compiled) measures at sample ``k`` by the sensor model
   (:func:`hydroknee.sensors.measure`, noise row ``k``), takes the velocity the sensor
   provides (:func:`hydroknee.control.python_law.sensed_velocity`) and evaluates the
   reference (:func:`hydroknee.sim.closed_loop.reference_at`);
2. the law's ``step(t, y)`` returns the command [V], written into ``S[S_UCMD]``;
3. :func:`hydroknee.sim.closed_loop.run_closed_loop`, the kernel every built-in law
   runs in, integrates the sample's ``N`` plant steps: its sampler takes the command
   through :func:`hydroknee.control.python_law.python_law_sample` at the sample,
   applies the delay line and the command limit, and its plant, metric accumulators,
   log and events are the built-in loop's.

The measurement at step 1 is the one the kernel's sampler takes at step 3 (the same
function on the same state, noise row and sampler state), so a built-in law wrapped as a
Python law through :class:`hydroknee.realtime.Controller` gives the command the kernel
computes itself, bit for bit (``tests/sim/test_python_loop.py``).

A law with a numba-compiled ``step_array`` runs the same three steps in one compiled loop
(:mod:`hydroknee.sim.compiled_law`), without a Python call per sample.

A law that fails (its import, a missing method, an exception in ``reset`` or ``step``,
a command ``float()`` refuses or that is not finite) stops the run at that sample with
the event ``controller_error``: the loop writes NaN as the command, the kernel logs the
row and stops there, and the event names the law, the time and the error.
"""

from __future__ import annotations

import math

import numpy as np

from ..params import Config
from ..user_law import STATE_METHOD, UserLawError, load
from .. import layout as L
from .closed_loop import run_closed_loop
from .law_inputs import _NAMES, _NO_VELOCITY, _NO_VELOCITY_INDEX, CHANNELS, sample_inputs

def _command(value, path: str, t: float) -> float:
    """The law's return value as a finite float, or a UserLawError naming it."""
    try:
        u = float(value)
    except (TypeError, ValueError) as exc:
        raise UserLawError(f"{path}: step returned {value!r} at t = {t!r} s, which float() "
                           f"refuses ({exc})") from None
    if not math.isfinite(u):
        raise UserLawError(f"{path}: step returned {u!r} at t = {t!r} s; a command is a "
                           "finite number of volts")
    return u


def make_law(config: Config):
    """A new instance of the configuration's user law: ``cls(params, sample_period)``.

    Raises
    ------
    UserLawError
        As :func:`hydroknee.user_law.load`, or the constructor raised.
    """
    ct = config.controller
    path = ct.python.path
    cls = load(path)
    try:
        return cls(dict(ct.python.params), float(ct.sample_period))
    except Exception as exc:  # noqa: BLE001 - any failure of the user's code
        raise UserLawError(f"{path}: {cls.__name__}(params, sample_period) raised "
                           f"{type(exc).__name__}: {exc}") from exc


def run_python_law(config: Config, p, X, S, rand, noise, steps, per_draw, log_every, log,
                   acc, progress=None, law=None):
    """Run ``config``'s user law on the kernel's arrays (:func:`hydroknee.sim.simulate.
    _run_arrays`), one sample at a time.

    Parameters
    ----------
    law : object, optional
        An instance to run instead of a new one of ``controller.python.path``.

    Returns
    -------
    tuple
        ``(status, row, error, states)``: the kernel's status (``CONTROLLER_ERROR``
        when the law failed), the log's rows written, the failure's message (or
        ``None``), and the values of the law's ``state()`` per sample (a list of
        mappings; empty without that method), or, for a law with a compiled
        ``step_array`` (run by :func:`hydroknee.sim.compiled_law.run_compiled_law`),
        its ``state_columns`` as ``{name: values per sample}``.
    """
    path = config.controller.python.path
    N = int(p[L.SAMPLE_N])
    dt = float(p[L.DT])
    buf = np.zeros(len(_NAMES))
    has_velocity = config.sensor.velocity in ("exact", "difference")
    names = _NAMES if has_velocity else _NO_VELOCITY
    error = None
    states: list = []
    try:
        if law is None:
            law = make_law(config)
        try:
            law.reset(int(config.simulation.seed))
        except Exception as exc:  # noqa: BLE001
            raise UserLawError(f"{path}: reset(seed) raised {type(exc).__name__}: {exc}") \
                from exc
        from .compiled_law import compiled_step, run_compiled_law

        step_array = compiled_step(law, path)
        if step_array is not None:  # the whole loop compiled
            return run_compiled_law(law, step_array, config, p, X, S, rand, noise, steps,
                                    per_draw, log_every, log, 0, acc, progress)
        step_fn = law.step
        state_fn = getattr(law, STATE_METHOD, None)
        state_fn = state_fn if callable(state_fn) else None
    except UserLawError as exc:
        error = str(exc)
        step_fn = state_fn = None
    step, row, status, k = 0, 0, L.OK, 0
    next_report = 0
    while step <= steps:
        if step < steps and error is None:
            t = (k * N) * dt  # the kernel's own sample times
            sample_inputs(t, X, S, p, noise, k, buf)
            values = buf.tolist()
            y = dict(zip(names, values if has_velocity else
                         [values[i] for i in _NO_VELOCITY_INDEX]))
            try:
                S[L.S_UCMD] = _command(step_fn(t, y), path, t)
                if state_fn is not None:
                    states.append(dict(state_fn()))
            except UserLawError as exc:
                error = str(exc)
            except Exception as exc:  # noqa: BLE001 - any failure of the user's code
                error = f"{path}: step raised {type(exc).__name__}: {exc} at t = {t!r} s"
        if error is not None:
            S[L.S_UCMD] = np.nan  # the kernel stops at this sample: controller_error
        stop = min(step + N, steps + 1)
        status, step, row = run_closed_loop(X, S, p, rand, noise, step, stop, steps,
                                            per_draw, log_every, log, row, acc)
        status, step, row = int(status), int(step), int(row)
        k += 1
        if progress is not None and (step >= next_report or status != L.OK):
            progress(min(step, steps), steps)
            next_report = step + 50_000
        if status != L.OK:
            break
    if status == L.CONTROLLER_ERROR and error is None:
        error = f"{path}: the command was not finite"
    return status, row, error, states


def state_columns(states, t: np.ndarray, N: int, dt: float) -> dict[str, np.ndarray]:
    """The law's ``state()`` values (a list of mappings, one per sample; or a compiled
    law's ``{name: values per sample}``) as columns on the log's times ``t``: each row
    holds the values of the last sample at or before it (NaN before the first, and for
    a name a sample did not report)."""
    if isinstance(states, dict):  # a compiled law's columns, one value per sample
        k = np.floor(np.round(np.asarray(t) / dt) / N + 1e-9).astype(int)
        return {f"state.{name}": np.asarray(col)[np.minimum(k, len(col) - 1)]
                for name, col in states.items() if len(col)}
    if not states:
        return {}
    names: list[str] = []
    for s in states:
        for name in s:
            if name not in names:
                names.append(name)
    k = np.floor(np.round(np.asarray(t) / dt) / N + 1e-9).astype(int)
    k = np.minimum(k, len(states) - 1)
    out = {}
    for name in names:
        col = np.array([float(s.get(name, np.nan)) for s in states])
        out[f"state.{name}"] = col[k]
    return out


__all__ = ["CHANNELS", "sample_inputs", "make_law", "run_python_law",
           "state_columns"]
