"""Run the six controllers of the study on one or more configurations."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from ..params import CONTROLLERS, Config, with_controller
from ..sim.batch import simulate_many
from ..sim.results import RunResult
from .claims import evaluate, final_window_max


def study_configs(config: Config, seed: int | None = None,
                  controllers: Sequence[str] = tuple(CONTROLLERS)) -> list[Config]:
    """The study's configurations: ``config`` with each controller's switches (and seed)."""
    if seed is not None:
        config = config.model_copy(update={"simulation": config.simulation.model_copy(update={"seed": seed})})
    return [with_controller(config, name) for name in controllers]


def run_studies(configs: Sequence[Config], seed: int | None = None,
                progress: Callable[[int, int], None] | None = None,
                controllers: Sequence[str] = tuple(CONTROLLERS)) -> list[dict[str, RunResult]]:
    """Simulate the study controllers on each configuration, all runs in parallel.

    Parameters
    ----------
    configs : sequence of Config
        One configuration per study (its controller switches are replaced).
    seed : int, optional
        Seed of the random disturbance; default each configuration's.
    progress : callable, optional
        ``progress(runs_done, runs_total)``.
    controllers : sequence of str
        Which controllers to run; default all six.

    Returns
    -------
    list of dict
        Per configuration, controller name to its
        :class:`~hydroknee.sim.results.RunResult`.
    """
    flat, names = [], []
    for config in configs:
        flat += study_configs(config, seed, controllers)
        names += list(controllers)
    results = simulate_many(flat, names, keep_series=True, progress=progress)
    k = len(controllers)
    return [dict(zip(controllers, results[i * k:(i + 1) * k])) for i in range(len(configs))]


def run_study(config: Config, seed: int | None = None,
              progress: Callable[[int, int], None] | None = None,
              controllers: Sequence[str] = tuple(CONTROLLERS)) -> dict[str, RunResult]:
    """Simulate each study controller on ``config`` (see :func:`run_studies`)."""
    return run_studies([config], seed, progress, controllers)[0]


def study_claims(runs: dict[str, RunResult]) -> dict:
    """Claims C1-C4 decided from the six runs (:func:`hydroknee.paper.claims.evaluate`)."""
    metrics = {name: r.metrics for name, r in runs.items()}
    final = {name: final_window_max(r.series) for name, r in runs.items()}
    return evaluate(metrics, final)
