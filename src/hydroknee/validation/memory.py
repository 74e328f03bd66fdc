"""The check of a run's outputs: the memory its arrays would take
(:func:`hydroknee.sim.step.memory_problem`)."""

from __future__ import annotations

from ..scenario import Problem
from ..sim.step import MAX_RUN_BYTES, memory_problem
from .context import TIME_KEYS, Check, Context


def _run_memory(ctx: Context) -> list[Problem]:
    sc = ctx.scenario
    sim, T = sc.simulation, sc.controller.sample_period
    if sim.dt == "auto" and not T > 0.0:
        return []  # no automatic step under continuous control: auto_step reports it
    problem = memory_problem(ctx.config, None if sim.dt == "auto" else sim.dt)
    return [] if problem is None else [problem]


RUN_MEMORY = Check("run_memory", TIME_KEYS + ("simulation.log_every",
                                              "disturbance.random_period",
                                              "controller.sample_period"), _run_memory)

__all__ = ["MAX_RUN_BYTES", "RUN_MEMORY", "memory_problem"]
