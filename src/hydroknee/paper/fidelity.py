"""The paper's claims on the fidelity ladder (docs/fidelity.md): C1-C4 decided on every
rung's runs of the six study controllers, the verdict ``hydroknee ladder`` passes to the
reusable ladder (:func:`hydroknee.experiments.ladder.run_ladder`)."""

from __future__ import annotations

from ..experiments.ladder_rungs import Verdict
from ..params import CONTROLLERS
from ..sim.results import RunResult
from .claims import evaluate, final_window_max, reference_note


def rung_claims(runs: dict[str, RunResult]) -> dict:
    """C1-C4 (:func:`hydroknee.paper.claims.evaluate`) on one rung's runs; empty unless
    all six study controllers ran."""
    if not set(CONTROLLERS) <= set(runs):
        return {}
    metrics = {n: r.metrics for n, r in runs.items()}
    final = {n: final_window_max(r.series) for n, r in runs.items()}
    return evaluate(metrics, final)


#: The paper's claims as the ladder's verdict.
LADDER_VERDICT = Verdict(names=("C1", "C2", "C3", "C4"), decide=rung_claims,
                         note=reference_note)
