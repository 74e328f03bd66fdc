"""A tuning's result (``hydroknee tune``): its record, table, summary, figure, report and
tuned scenario, as :func:`hydroknee.result.write_result` writes them.

Everything here formats the record :func:`.tune.tune` returned; nothing is simulated.
"""

from __future__ import annotations

import json
import shlex

import numpy as np

from ...fmt import sig
from ...outputs import csv_table, jsonable
from ...params import with_controller
from ...scenario import Scenario, apply_overrides, resolve
from .tune import tuned_overrides

#: The held-out seeds the report's ``compare`` command runs (the comparison's).
HELDOUT_SEEDS = "10-19"


def tuned_scenario(record: dict) -> Scenario:
    """The plant preset's scenario with the search's fixed keys, the best point's keys
    and the controller's switches: what ``hydroknee simulate --scenario`` runs. Without
    a feasible point, the starting point's."""
    best = record["best"] or record["rows"][0]
    base = resolve({"preset": record["plant"],
                    "description": f"{record['controller']} tuned on the "
                                   f"{record['plant']} plant by hydroknee tune"}).scenario
    cfg = apply_overrides(base, {**record["fixed"], **best["gains"]})
    return with_controller(cfg, record["controller"])


def summary(record: dict) -> dict:
    """``metrics.json``: what was tuned, how, the starting point's and the best point's
    costs [m] and gains."""
    start, best = record["rows"][0], record["best"]
    return jsonable({
        "plant": record["plant"], "controller": record["controller"],
        "optimiser": record["optimiser"], "optimiser_settings": record["optimiser_settings"],
        "budget": record["budget"], "evaluations": record["evaluations"],
        "n_feasible": record["n_feasible"], "seeds": record["seeds"],
        "duration": record["duration"], "seed": record["seed"],
        "space": record["space"], "bounds": record["bounds"], "log_keys": record["log_keys"],
        "fixed": record["fixed"],
        "start": {"gains": start["gains"], "feasible": start["feasible"],
                  "cost": start["cost"] if start["feasible"] else None,
                  "failure": start["failure"]},
        "best": None if best is None else {"gains": best["gains"], "cost": best["cost"],
                                           "evaluation": best["evaluation"],
                                           "rms_mm": best["rms_mm"]},
        "wall_s": record["wall_s"]})


def evaluations_csv(record: dict) -> str:
    """``evaluations.csv``: one row per evaluation, its cost [mm], whether it was
    feasible, why not, and its gains."""
    keys = record["keys"]
    rows = [{"evaluation": r["evaluation"],
             "cost_mm": r["cost"] * 1e3 if r["feasible"] else None,
             "feasible": r["feasible"], "failure": r["failure"] or None,
             **{k: r["gains"][k] for k in keys}} for r in record["rows"]]
    return csv_table(rows, ["evaluation", "cost_mm", "feasible", "failure", *keys])


def compare_command(record: dict, out: str = "compare-tuned") -> str:
    """The ``hydroknee compare`` command that runs the tuned law beside the comparison's
    tuned PID and ``sf`` on held-out seeds, its tuned keys by ``--set`` (another law
    ignores a law's own keys)."""
    name = record["controller"]
    others = [c for c in ("pid", "sf") if c != name]
    args = ["hydroknee", "compare", "--preset", record["plant"],
            "--controllers", ",".join([*others, name]), "--seeds", HELDOUT_SEEDS]
    for key, value in tuned_overrides(record).items():
        args += ["--set", f"{key}={value!r}"]
    return shlex.join([*args, "--out", out])


def report(record: dict, space_file: str | None) -> str:
    """``report.md``: the search, its box, the start's and the best's costs and gains,
    and what to run next."""
    start, best = record["rows"][0], record["best"]
    lines = [f"# Tuning `{record['controller']}` on the `{record['plant']}` plant", "",
             f"hydroknee's fair search (docs/comparison.md): Optuna's TPE, "
             f"{record['evaluations']} evaluations (seed {record['seed']}), the first the "
             f"starting point; objective the mean settled RMS error over the training "
             f"seeds {', '.join(map(str, record['seeds']))} on a {sig(record['duration'])} "
             "s horizon; a point is infeasible at an event, at |z1| >= kb, beyond the "
             "plant's command bound or where validation refuses it.", "",
             "## The box", "",
             f"From {'`' + space_file + '`' if space_file else 'the law declaration'}; "
             "searched on log10 of the log keys, on the value of the others.", "",
             "| key | low | high | log | start | best |", "|---|---|---|---|---|---|"]
    for k in record["keys"]:
        lo, hi = record["bounds"][k]
        log = k in record["log_keys"]
        lo, hi = (10.0 ** lo, 10.0 ** hi) if log else (lo, hi)
        lines.append(f"| `{k}` | {sig(lo)} | {sig(hi)} | {'yes' if log else 'no'} | "
                     f"{sig(start['gains'][k])} | "
                     f"{sig(best['gains'][k]) if best else '-'} |")
    cost = (lambda r: f"{sig(r['cost'] * 1e3)} mm" if r["feasible"]
            else f"infeasible ({r['failure']})")
    lines += ["", "## Result", "",
              f"- feasible evaluations: {record['n_feasible']} of {record['evaluations']}",
              f"- the starting point: {cost(start)}",
              (f"- the best: {cost(best)}, at evaluation {best['evaluation']}" if best
               else "- no feasible point: the scenario is the starting point's"),
              f"- wall time: {sig(record['wall_s'])} s", "",
              "## Next", "",
              "`scenario.toml` is the tuned scenario (`hydroknee simulate --scenario "
              "scenario.toml`). Beside the comparison's own tuned laws, on held-out "
              "seeds:", "", "```bash", compare_command(record), "```", ""]
    return "\n".join(lines)


def convergence_figure(record: dict):
    """The cost of each evaluation and the best so far [mm], infeasible ones marked."""
    from ..plotting import plt

    rows = record["rows"]
    n = np.arange(1, len(rows) + 1)
    cost = np.array([r["cost"] * 1e3 if r["feasible"] else np.nan for r in rows])
    best = np.fmin.accumulate(np.where(np.isnan(cost), np.inf, cost))
    fig, ax = plt.subplots(figsize=(7.0, 4.0), layout="constrained")
    ax.semilogy(n, cost, "o", ms=3, color="tab:blue", label="evaluation (feasible)")
    bad = np.isnan(cost)
    if bad.any() and np.isfinite(cost).any():
        ax.plot(n[bad], np.full(bad.sum(), np.nanmax(cost)), "x", color="tab:red", ms=4,
                label="infeasible (drawn at the top)")
    ok = np.isfinite(best)
    ax.semilogy(n[ok], best[ok], "-", color="black", lw=1.2, label="best so far")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("training cost: mean settled RMS of $z_1$ [mm]")
    ax.set_title(f"{record['controller']} on the {record['plant']} plant")
    ax.legend(loc="upper right", fontsize=8)
    return fig


def tune_result(record: dict, space_file: str | None):
    """The :class:`hydroknee.result.ExperimentResult` of a tuning."""
    from ...result import ExperimentResult

    return ExperimentResult(
        command="tune", scenario=tuned_scenario(record),
        controllers=(record["controller"],),
        rows={"record.json": json.dumps(jsonable(record), indent=1) + "\n",
              "evaluations.csv": evaluations_csv(record)},
        metrics=summary(record), report=report(record, space_file),
        figures={"convergence": lambda: convergence_figure(record)},
        scenario_note=f"tuned by hydroknee tune ({record['evaluations']} evaluations)",
        provenance={"space_file": space_file, "budget": record["budget"],
                    "optimiser_seed": record["seed"]},
        repeat=None)


__all__ = ["HELDOUT_SEEDS", "tuned_scenario", "summary", "evaluations_csv",
           "compare_command", "report", "convergence_figure", "tune_result"]
