"""Run the six controllers of the study on one configuration."""

from __future__ import annotations

from collections.abc import Callable

from ..params import CONTROLLERS, Config
from ..sim.results import RunResult
from ..sim.simulate import simulate
from .claims import evaluate, final_window_max


def run_study(config: Config, seed: int | None = None,
              progress: Callable[[str, int, int], None] | None = None,
              controllers=tuple(CONTROLLERS)) -> dict[str, RunResult]:
    """Simulate each study controller on ``config``.

    Parameters
    ----------
    config : Config
        Configuration (its controller switches are replaced per controller).
    seed : int, optional
        Seed of the random disturbance; default ``config.sim.seed``.
    progress : callable, optional
        ``progress(controller, steps_done, steps_total)``.
    controllers : sequence of str
        Which controllers to run; default all six.

    Returns
    -------
    dict
        Controller name to its :class:`~hydroknee.sim.results.RunResult`.
    """
    runs = {}
    for name in controllers:
        cb = None if progress is None else (lambda d, n, _name=name: progress(_name, d, n))
        runs[name] = simulate(config, name, seed=seed, progress=cb)
    return runs


def study_claims(runs: dict[str, RunResult]) -> dict:
    """Claims C1-C4 decided from the six runs (:func:`hydroknee.experiments.claims.evaluate`)."""
    metrics = {name: r.metrics for name, r in runs.items()}
    final = {name: final_window_max(r.series) for name, r in runs.items()}
    return evaluate(metrics, final)
