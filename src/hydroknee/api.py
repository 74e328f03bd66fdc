"""The Python entry points that validate before they run.

:func:`simulate` is the package's :func:`hydroknee.simulate`: it checks the
configuration across fields (:func:`hydroknee.validation.validate`) and then runs it
(:func:`hydroknee.sim.simulate.simulate`, which trusts what it is given). It sits above
both, so that the simulator does not depend on validation.
"""

from __future__ import annotations

import warnings

from .params import Config
from .scenario import Scenario, ScenarioWarning
from .sim.results import RunResult
from .sim.simulate import run_config
from .sim.simulate import simulate as _simulate
from .validation import validate as _validate_scenario


def simulate(config: Config | None = None, controller: str | None = None, *,
             seed: int | None = None, progress=None, validate: bool = True,
             strict: bool = False) -> RunResult:
    """Simulate one closed-loop run, validated first.

    Parameters
    ----------
    config : Config, optional
        Complete configuration; default: the ``paper`` preset.
    controller : str, optional
        Name of one of the six study controllers (``sf``, ``of``, ``sf-nodob``,
        ``of-nodob``, ``sf-noblf``, ``of-noblf``) whose switches replace those in
        ``config.controller``; default: use ``config.controller`` as it is.
    seed : int, optional
        Seed of the random disturbance term; default ``config.simulation.seed``.
    progress : callable, optional
        Called as ``progress(steps_done, steps_total)`` between chunks.
    validate : bool
        Check the configuration first for the controller that runs
        (:func:`hydroknee.validation.validate`): errors raise, warnings are issued as
        :class:`~hydroknee.scenario.ScenarioWarning`. ``False`` trusts it: for inner
        loops (searches, the step chooser, the runner) that validated it once, and for
        runs made on purpose where validation would refuse them.
    strict : bool
        With ``validate``, treat warnings as errors.

    Returns
    -------
    RunResult
        The logged series (every ``config.simulation.log_every`` steps and the final state),
        the metrics and, when the run left the physical range, the event.

    Raises
    ------
    ScenarioError
        With ``validate``: every cross-field error, each naming its key, value, range
        and reason (nothing is simulated).
    StepError
        ``simulation.dt = "auto"`` and no plant step meets the tolerance.

    Examples
    --------
    >>> from hydroknee import simulate, presets
    >>> result = simulate(presets.get("calibrated"), "sf", seed=1)  # doctest: +SKIP
    >>> result.metrics["rms_z1"]  # doctest: +SKIP
    """
    if validate:
        _validate(run_config(config, controller, seed), strict)
    return _simulate(config, controller, seed=seed, progress=progress)


def _validate(config: Config, strict: bool) -> None:
    """Validate ``config`` for its own controller: raise its errors, warn its warnings."""
    for problem in _validate_scenario(
            config if isinstance(config, Scenario) else Scenario(**dict(config)), None, strict):
        warnings.warn(str(problem), ScenarioWarning, stacklevel=3)


__all__ = ["simulate"]
