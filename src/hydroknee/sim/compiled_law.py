"""A user's law compiled with numba (``step_array``): the whole closed loop compiled.

A user's law (docs/your-controller.md) may offer, besides or instead of ``step(t, y)``,
a numba-compiled function ``step_array(t, y, state) -> volts``:

- ``y`` is a float64 array of the channels :data:`CHANNELS`, in that order (the ones the
  Mapping ``y`` of ``step`` holds, with NaN in the ``x2`` and ``q_dot`` slots when the
  sensor provides no velocity), filled by the same compiled
  :func:`hydroknee.sim.law_inputs.sample_inputs`;
- ``state`` is the float64 array the law's ``initial_state()`` returns after
  ``reset(seed)``: its parameters and its memory, which ``step_array`` reads and
  updates in place (numba cannot take the instance, ``self``).

:func:`run_compiled_law` runs the samples and the plant steps between them in one
compiled loop (:func:`_law_samples`): per sample it fills ``y``, calls the user's
function through numba's first-class function type (a function pointer of the fixed
signature :data:`STEP_ARRAY_SIGNATURE`, so the loop is compiled once and cached on disk,
whatever law it runs), writes the command into ``S[S_UCMD]`` and integrates the sample's
plant steps with :func:`hydroknee.sim.closed_loop.run_closed_loop`, as the Python loop
(:func:`hydroknee.sim.python_loop.run_python_law`) does from Python. A command that is
not finite stops the run at that sample with ``controller_error``
(:func:`hydroknee.control.python_law.python_law_sample`); an exception the compiled
function raises is caught here and does the same.
"""

from __future__ import annotations

import functools
import types as pytypes

import numba
import numpy as np
from numba import types as nt

from .. import layout as L
from ..user_law import COMPILED_STEP, UserLawError
from .closed_loop import run_closed_loop
from .law_inputs import CHANNELS, sample_inputs

#: The numba type of ``step_array(t, y, state) -> float``: ``t`` [s], ``y`` the channels
#: of :data:`CHANNELS` and ``state`` the law's own array, both float64 and C-contiguous.
STEP_ARRAY_SIGNATURE = nt.float64(nt.float64, nt.float64[::1], nt.float64[::1])
#: The method that gives the law's ``state`` array, called once after ``reset(seed)``.
INITIAL_STATE_METHOD = "initial_state"
#: The optional mapping ``{column name: index into state}`` logged as ``state.<name>``.
STATE_COLUMNS_ATTRIBUTE = "state_columns"
#: Where the loop records its progress before each call of the law: step, row, sample.
_P_STEP, _P_ROW, _P_K = range(3)


def _law_samples(step_array, state, cols, record, X, S, p, rand, noise, y, step, stop,
                 n_steps, per_draw, log_every, log, row, acc, prog):
    """Samples of a compiled user's law and the plant steps between them, from global
    step ``step`` (a sample's) until the step ``stop`` or the run's end or an event.

    Per sample ``k``: ``y`` is filled (:func:`sample_inputs`), the law's command
    ``step_array(t, y, state)`` goes into ``S[S_UCMD]``, the law's logged states
    ``state[cols]`` into ``record[k]``, and :func:`run_closed_loop` integrates the
    sample's steps (a command that is not finite: ``controller_error`` there). ``prog``
    holds the step, the row and the sample before each call of the law, for the caller
    to resume from when the law raises.

    Returns
    -------
    tuple
        ``(status, next_step, next_row)``, as :func:`run_closed_loop`.
    """
    N = np.int64(p[L.SAMPLE_N])
    dt = p[L.DT]
    status = np.int64(L.OK)
    while step <= n_steps and step < stop:
        k = step // N
        if step < n_steps:
            t = (k * N) * dt  # the kernel's own sample times
            sample_inputs(t, X, S, p, noise, k, y)
            prog[_P_STEP] = step
            prog[_P_ROW] = row
            prog[_P_K] = k
            S[L.S_UCMD] = step_array(t, y, state)
            for j in range(cols.shape[0]):
                record[k, j] = state[cols[j]]
        status, step, row = run_closed_loop(X, S, p, rand, noise, step,
                                            min(step + N, n_steps + 1), n_steps,
                                            per_draw, log_every, log, row, acc)
        if status != L.OK:
            break
    return status, step, row


_ARR = nt.float64[::1]
_MAT = nt.float64[:, ::1]
_I = nt.int64
_SIGNATURE = nt.Tuple((_I, _I, _I))(
    nt.FunctionType(STEP_ARRAY_SIGNATURE), _ARR, nt.int64[::1], _MAT, _ARR, _ARR, _ARR,
    _ARR, _MAT, _ARR, _I, _I, _I, _I, _I, _MAT, _I, _ARR, nt.int64[::1])


@functools.cache
def _compiled_loop():
    """:func:`_law_samples` compiled for :data:`_SIGNATURE` (once, cached on disk), on
    first use: importing this module compiles nothing."""
    return numba.njit(_SIGNATURE, cache=True, nogil=True, error_model="numpy")(_law_samples)


def compiled_step(law, path: str):
    """The law's ``step_array`` as a numba dispatcher, or ``None`` when it has none.

    Raises
    ------
    UserLawError
        ``step_array`` is not a numba-compiled function (under ``NUMBA_DISABLE_JIT=1``
        a plain function is taken: nothing is compiled then), or it does not compile
        for :data:`STEP_ARRAY_SIGNATURE`.
    """
    fn = getattr(law, COMPILED_STEP, None)
    if fn is None:
        return None
    if isinstance(fn, pytypes.MethodType):  # a dispatcher set on the class, bound
        fn = fn.__func__
    if numba.config.DISABLE_JIT:
        if not callable(fn):
            raise UserLawError(f"{path}: step_array is {fn!r}, not a function")
        return fn
    if not isinstance(fn, numba.core.registry.CPUDispatcher):
        raise UserLawError(
            f"{path}: step_array is {type(fn).__name__} {getattr(fn, '__name__', fn)!r}, "
            "not a numba-compiled function: decorate it with @numba.njit (a law without "
            "numba defines step(t, y) instead)")
    args = STEP_ARRAY_SIGNATURE.args
    wanted = ("step_array(t: float64, y: float64[::1], state: float64[::1]) -> float64")
    if args not in fn.overloads and fn.signatures and not fn._can_compile:
        declared = ", ".join(str(sig) for sig in fn.signatures)
        raise UserLawError(f"{path}: step_array is declared for {declared} only: declare "
                           f"{wanted} (float64(float64, float64[::1], float64[::1])) or "
                           "no signature")
    if args not in fn.overloads:  # not compiled (or declared) for these types yet
        try:
            fn.compile(args)
        except Exception as exc:  # noqa: BLE001 - any failure of the user's code
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            raise UserLawError(f"{path}: step_array does not compile for {wanted}: "
                               f"{type(exc).__name__}: {first}") from exc
    returns = fn.overloads[args].signature.return_type
    if returns != STEP_ARRAY_SIGNATURE.return_type:
        raise UserLawError(f"{path}: step_array returns {returns}, not float64 ({wanted}):"
                           " return a float, e.g. 0.0 rather than 0")
    return fn


def law_state(law, path: str) -> tuple[np.ndarray, list[str], np.ndarray]:
    """The law's ``state`` array (``initial_state()``, taken itself when it is a 1-D
    C-contiguous float64 array, else converted), the names of its logged columns and
    their indices into it (``state_columns``).

    Raises
    ------
    UserLawError
        No ``initial_state`` method, it raised, its value is not a 1-D array of numbers,
        or a ``state_columns`` index is not an index of it.
    """
    make = getattr(law, INITIAL_STATE_METHOD, None)
    if not callable(make):
        raise UserLawError(f"{path}: a law with step_array needs the method "
                           "initial_state() -> float64 array (its parameters and memory)")
    try:
        value = make()
    except Exception as exc:  # noqa: BLE001
        raise UserLawError(f"{path}: initial_state() raised {type(exc).__name__}: "
                           f"{exc}") from exc
    try:
        state = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise UserLawError(f"{path}: initial_state() returned {value!r}, not an array of "
                           f"numbers ({exc})") from None
    if state.ndim != 1:
        raise UserLawError(f"{path}: initial_state() returned an array of shape "
                           f"{state.shape}; it must be one-dimensional")
    columns = dict(getattr(law, STATE_COLUMNS_ATTRIBUTE, None) or {})
    index = []
    for name, i in columns.items():
        if not (isinstance(i, (int, np.integer)) and -len(state) <= i < len(state)):
            raise UserLawError(f"{path}: state_columns[{name!r}] = {i!r} is not an index "
                               f"of the state array (length {len(state)})")
        index.append(int(i) % len(state))
    return state, [str(n) for n in columns], np.array(index, dtype=np.int64)


def run_compiled_law(law, step_array, config, p, X, S, rand, noise, steps, per_draw,
                     log_every, log, row, acc, progress=None, chunk=50_000):
    """Run a user's compiled law (its ``reset`` done) on the kernel's arrays, the whole
    loop compiled; ``chunk`` steps per call when ``progress`` is reported.

    Returns
    -------
    tuple
        ``(status, row, error, columns)``: the kernel's status, the log's rows written,
        the failure's message (or ``None``) and the logged states ``{name: values per
        sample}``.
    """
    path = config.controller.python.path
    state, names, cols = law_state(law, path)
    N = int(p[L.SAMPLE_N])
    dt = float(p[L.DT])
    samples = -(-steps // N)  # the samples at steps 0, N, 2N, ... before the last step
    record = np.full((samples if len(cols) else 0, len(cols)), np.nan)
    y = np.zeros(len(CHANNELS))
    prog = np.zeros(3, dtype=np.int64)
    loop = _compiled_loop()
    arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in (rand, noise)]
    step, status, error = 0, L.OK, None
    stop_each = steps + 1 if progress is None else chunk
    while step <= steps:
        try:
            status, step, row = loop(step_array, state, cols, record, X, S, p, arrays[0],
                                     arrays[1], y, step, step + stop_each, steps, per_draw,
                                     log_every, log, row, acc, prog)
            status, step, row = int(status), int(step), int(row)
        except Exception as exc:  # noqa: BLE001 - the user's compiled code raised
            step, row, k = (int(v) for v in prog)
            t = (k * N) * dt
            error = (f"{path}: step_array raised {type(exc).__name__}: {exc} "
                     f"at t = {t!r} s")
            S[L.S_UCMD] = np.nan  # the kernel stops at this sample: controller_error
            status, step, row = run_closed_loop(X, S, p, rand, noise, step,
                                                min(step + N, steps + 1), steps, per_draw,
                                                log_every, log, row, acc)
            status, step, row = int(status), int(step), int(row)
        if progress is not None:
            progress(min(step, steps), steps)
        if status != L.OK:
            break
    taken = samples
    if status == L.CONTROLLER_ERROR:  # at sample k: the samples before it are kept
        t = float(acc[L.A_EVENT_T])
        taken = round(t / dt) // N
        if error is None:
            error = (f"{path}: step_array returned {float(S[L.S_UCMD])!r} at t = {t!r} "
                     "s; a command is a finite number of volts")
    return status, row, error, {n: record[:taken, j] for j, n in enumerate(names)}


__all__ = ["CHANNELS", "STEP_ARRAY_SIGNATURE", "INITIAL_STATE_METHOD",
           "STATE_COLUMNS_ATTRIBUTE", "compiled_step", "law_state", "run_compiled_law"]
