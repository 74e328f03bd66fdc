"""``hydroknee reproduce``: the study of section 4 (Figs 5-9), its claims and its report.

With the paper's study (:func:`is_paper_study`: one of the presets of the paper's plant,
whatever its horizon and seed) it also draws Fig. 10, the reconstruction's sampled-data
study: the ``retuned`` preset's constrained controllers at lower sample rates. That
figure is of the ``retuned`` preset, not of the scenario, so for any other scenario it
is not drawn, and the report and the command say so.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field

from .. import __version__
from ..outputs import OutputExistsError
from ..params import Config
from ..result import ExperimentResult, write_result
from ..scenario import Scenario
from ..scenario.records import SCHEMA_VERSION
from .. import presets as preset_module
from . import (fig05_reference, fig06_tracking_constrained, fig07_error_constrained,
               fig08_tracking_unconstrained, fig09_error_unconstrained, fig10_sample_rate)
from .claims import CONSTRAINED, UNCONSTRAINED
from .report import render_report
from .study import run_studies, study_claims

FIGURES = (fig05_reference, fig06_tracking_constrained, fig07_error_constrained,
           fig08_tracking_unconstrained, fig09_error_unconstrained)


#: Why Fig. 10 is not drawn for a scenario other than the paper's study.
NO_FIG10 = ("Fig. 10 (the retuned preset's constrained controllers at 20-1 kHz, the "
            "reconstruction's sampled-data study) is drawn for the paper's study only (the "
            "presets paper, calibrated and retuned); this scenario is not one of them. "
            "To see it at another sample rate: hydroknee simulate --scenario scenario.toml "
            "--set controller.sample_period=1e-4 --set controller.delay_samples=1")


def is_paper_study(config: Config, preset: str) -> bool:
    """Whether ``config`` is the preset ``preset`` of the paper's plant
    (:data:`hydroknee.presets.STUDY_PRESETS`), its horizon and seed aside."""
    if preset not in preset_module.STUDY_PRESETS:
        return False
    ref = preset_module.get(preset)
    sim = {"seed": config.simulation.seed, "duration": config.simulation.duration}
    return config.same_configuration(
        ref.model_copy(update={"simulation": ref.simulation.model_copy(update=sim)}))


def _summary(runs, claims, config: Config, preset: str, seed: int) -> dict:
    return {
        "preset": preset,
        "seed": seed,
        "hydroknee_version": __version__,
        "controllers": {name: r.metrics for name, r in runs.items()},
        "claims": claims,
        "schema_version": SCHEMA_VERSION,
        "config": config.model_dump(mode="json", include=set(Config.model_fields)),
    }


@dataclass(frozen=True)
class Reproduction:
    """The study and what it shows (:func:`run_reproduction`).

    Attributes
    ----------
    preset : str
        The preset's name (the figures' label).
    config : Config
        The configuration the study ran.
    summary : dict
        The content of ``metrics.json`` (``figures`` lists the figure files).
    runs : dict
        Controller to its :class:`~hydroknee.sim.results.RunResult`.
    initial : tuple of float
        The initial rod position [m] and velocity [m/s] the configuration stands for
        (``initial.rod_position = "reference"``: the reference's at t = 0).
    formats : tuple of str
        The figures' formats.
    rate_runs : dict, optional
        Fig. 10's study runs (the ``retuned`` constrained controllers), when it is drawn.
    """

    preset: str
    config: Config
    summary: dict
    runs: dict = field(repr=False)
    initial: tuple[float, float]
    formats: tuple[str, ...] = ("png",)
    rate_runs: dict | None = field(default=None, repr=False)


def run_reproduction(preset: str = "paper", config: Config | None = None,
                     seed: int | None = None, compare: bool = True,
                     progress: Callable[[int, int], None] | None = None,
                     pdf: bool = False) -> Reproduction:
    """Run the study (and, with ``compare``, the other presets of the paper's plant) and
    decide what it shows; nothing is written (:func:`reproduction_result`).

    Parameters are those of :func:`reproduce`.
    """
    from ..reference_table import initial_rod_state

    config = config if config is not None else preset_module.get(preset)
    seed = config.simulation.seed if seed is None else seed

    def same_run(name: str) -> Config:  # a preset at the scenario's horizon and seed
        other = preset_module.get(name)
        return other.model_copy(update={"simulation": other.simulation.model_copy(
            update={"duration": config.simulation.duration, "seed": seed})})

    others = [o for o in preset_module.STUDY_PRESETS
              if compare and not (o == preset and config.model_copy(update={
                  "simulation": config.simulation.model_copy(update={"seed": seed})}
              ).same_configuration(same_run(o)))]
    studies = run_studies([config] + [same_run(o) for o in others], seed=seed,
                          progress=progress)
    runs = studies[0]
    claims = study_claims(runs)
    summary = _summary(runs, claims, config, preset, seed)
    formats = ("png", "pdf") if pdf else ("png",)
    figures = [f"{module.STEM}.{ext}" for module in FIGURES for ext in formats]
    rt_runs = None
    # the sampled-data rows and Fig. 10: the retuned controllers at lower sample
    # rates, part of the paper's study only
    if is_paper_study(config, preset):
        if preset == "retuned":
            rt_runs = runs
        elif "retuned" in others:
            rt_runs = studies[1 + others.index("retuned")]
        else:  # the study's own rate at the horizon of the figure's other runs
            rt_runs = run_studies([same_run("retuned")], seed=seed,
                                  controllers=fig10_sample_rate.CONSTRAINED)[0]
        summary["sampled_rates"] = fig10_sample_rate.run_rates(seed, config.simulation.duration)
        figures += [f"{FIG10}.{ext}" for ext in formats]
        summary["fig10"] = {"drawn": True, "why": "the paper's study"}
    else:
        summary["fig10"] = {"drawn": False, "why": NO_FIG10}
    summary["figures"] = figures
    comparison = {}
    if compare:
        by_name = dict(zip(others, studies[1:]))
        columns = list(preset_module.STUDY_PRESETS)
        if preset not in columns:
            columns.append(preset)
        for other in columns:
            if other in by_name:
                oruns = by_name[other]
                comparison[other] = {"controllers": {n: r.metrics for n, r in oruns.items()},
                                     "claims": study_claims(oruns)}
            else:
                comparison[other] = {"controllers": summary["controllers"], "claims": claims}
    summary["comparison"] = comparison
    initial = initial_rod_state(config.initial, config.reference, config.kinematics)
    return Reproduction(preset=preset, config=config, summary=summary, runs=runs,
                        initial=(float(initial[0]), float(initial[1])), formats=formats,
                        rate_runs=rt_runs)


#: Stem of Fig. 10's files.
FIG10 = "fig10_sample_rate"

#: The line ``scenario.toml`` of a reproduction carries.
SCENARIO_NOTE = ("reproduce replaces the controller switches (output_feedback, "
                 "disturbance_observer, barrier) by those of each study controller.")


def reproduction_result(study: Reproduction, scenario: Scenario | None = None,
                        compare: bool = True) -> ExperimentResult:
    """A reproduction as it is written: ``runs/*.csv``, the figures, ``metrics.json``
    (sorted keys), ``report.md`` (:func:`hydroknee.paper.report.render_report`,
    formatting only), ``scenario.toml`` (``scenario``, default the configuration under
    the preset's name) and ``provenance.json``."""
    from ..params import CONTROLLERS

    summary, runs, preset = study.summary, study.runs, study.preset
    scenario = scenario if scenario is not None else Scenario(
        **{**dict(study.config), "preset": preset})
    figures = {module.STEM: (lambda m=module: m.figure(runs, preset)) for module in FIGURES}
    if summary["fig10"]["drawn"]:
        figures[FIG10] = lambda: fig10_sample_rate.figure(summary["sampled_rates"],
                                                          study.rate_runs)
    return ExperimentResult(
        command="reproduce", scenario=scenario, controllers=tuple(CONTROLLERS),
        rows={f"runs/{name}.csv": (lambda path, r=run: r.to_csv(path))
              for name, run in runs.items()},
        figures=figures, formats=study.formats,
        metrics=summary, sort_keys=True,
        report=render_report(summary, summary["figures"], study.initial),
        scenario_note=SCENARIO_NOTE, provenance={"compare": compare})


def reproduce(out_dir: str | os.PathLike, preset: str = "paper", config: Config | None = None,
              seed: int | None = None, compare: bool = True, force: bool = False,
              progress: Callable[[int, int], None] | None = None,
              root: str | os.PathLike | None = None, pdf: bool = False,
              html: bool = False, scenario: Scenario | None = None) -> dict:
    """Run the study and write its figures, CSVs, ``metrics.json`` and ``report.md``.

    Parameters
    ----------
    out_dir : path
        Output directory; written in a staging directory beside it and moved into
        place when complete (:func:`hydroknee.result.write_result`), so an interrupted
        run leaves no half-written result.
    preset : str
        Name of the preset the figures use (``paper``, ``calibrated``, ``retuned``).
    config : Config, optional
        Configuration to use instead of the preset's (for ``--scenario``/``--set``);
        ``preset`` is then only its label.
    seed : int, optional
        Seed of the random disturbance; default the configuration's.
    compare : bool
        Also run the presets of the paper's plant (:data:`hydroknee.presets.STUDY_PRESETS`),
        at the scenario's horizon and seed, and append the side-by-side table to the
        report.
    force : bool
        Replace an existing ``out_dir``.
    progress : callable, optional
        ``progress(runs_done, runs_total)`` over all the simulations.
    root : path, optional
        The directory the user named, ``out_dir`` or an ancestor of it (default
        ``out_dir``): its parent must exist (:func:`hydroknee.outputs.staged_directory`).
    pdf : bool
        Also write each figure as PDF (default: PNG only).
    html : bool
        Also write ``report.html`` (:mod:`hydroknee.report_html`), built from the
        directory's files once they are all written.
    scenario : Scenario, optional
        The scenario written as ``scenario.toml`` (:func:`reproduction_result`).

    Returns
    -------
    dict
        The content of ``metrics.json``; ``figures`` lists the figure files written,
        ``fig10`` whether Fig. 10 was drawn and why (:func:`is_paper_study`).
    """
    study = run_reproduction(preset, config, seed, compare, progress, pdf)
    write_result(reproduction_result(study, scenario, compare), out_dir, force=force,
                 root=root, html=html)
    return study.summary


__all__ = ["reproduce", "run_reproduction", "reproduction_result", "Reproduction",
           "is_paper_study", "NO_FIG10", "OutputExistsError", "CONSTRAINED",
           "UNCONSTRAINED"]
