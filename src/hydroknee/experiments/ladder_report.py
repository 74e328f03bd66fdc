"""What a ladder run shows: its table (``table.csv``), first failures, figure, the
report's tables and ``report.md``, the documentation's blocks and the summary
(``metrics.json``) of a :class:`~hydroknee.experiments.ladder_rungs.LadderResult`.

Formatting only: the flow margin, the model's ``kv``, the claims and validation's
verdicts are computed by :func:`hydroknee.experiments.ladder.run_ladder` and read here
from the result (``tests/experiments/test_result_writer.py`` checks that no physics
is imported or called)."""

from __future__ import annotations

import math

import numpy as np

from .. import __version__
from ..tracking import TRACKING_FRACTION
from ..fmt import sig
from . import review_tables as rt
from .ladder_rungs import LadderResult


#: Columns of the ladder's table (``table.csv``), with their units.
TABLE_COLUMNS = {
    "rung": "", "controller": "", "rms_z1_settled": "m", "rms_z1": "m", "max_abs_z1": "m",
    "constraint_held": "", "tracks": "", "rms_u": "V", "max_abs_u": "V",
    "max_abs_u_settled": "V",
    "saturation_time": "s", "cavitation_time_b": "s", "cavitation_time_s": "s",
    "first_cavitation_time": "s", "min_pressure": "Pa", "max_pressure": "Pa",
    "event": "", "event_time": "s", **rt.LADDER_COLUMNS,
}


def run_row(rung: str, name: str, m: dict) -> dict:
    """One row of the table: the metrics the ladder compares.

    ``constraint_held``: the run completed with ``max |z1| < kb``; ``tracks``: besides,
    its settled RMS error (the whole run's when it ends before the settle time) is below
    the C1 criterion (``TRACKING_FRACTION kb``).
    """
    ev = m["event"]
    held = not m["stopped_early"] and m["max_abs_z1"] is not None and m["max_abs_z1"] < m["kb"]
    rms = m["rms_z1_settled"] if m["rms_z1_settled"] is not None else m["rms_z1"]
    return {
        "rung": rung, "controller": name, "rms_z1_settled": m["rms_z1_settled"],
        "rms_z1": m["rms_z1"], "max_abs_z1": m["max_abs_z1"],
        "constraint_held": held,
        "tracks": bool(held and rms is not None and rms < TRACKING_FRACTION * m["kb"]),
        "rms_u": m["rms_u"], "max_abs_u": m["max_abs_u"],
        "max_abs_u_settled": m["max_abs_u_settled"],
        "saturation_time": m["saturation_time"],
        "cavitation_time_b": m["cavitation_time"]["b"],
        "cavitation_time_s": m["cavitation_time"]["s"],
        "first_cavitation_time": m["first_cavitation_time"],
        "min_pressure": m["min_pressure"], "max_pressure": m["max_pressure"],
        "event": ev["type"] if ev else None, "event_time": ev["time"] if ev else None,
        **rt.ladder_values(m),
    }


def table_rows(result: LadderResult) -> list[dict]:
    """Every (rung, controller) row, rungs bottom to top."""
    return [run_row(rung.name, name, r.metrics)
            for rung, runs in zip(result.rungs, result.runs) for name, r in runs.items()]


def _failure(row: dict, kb: float) -> str:
    if row["event"]:
        return f"stops at t = {sig(row['event_time'], 4)} s ({row['event']})"
    if not row["max_abs_z1"] < kb:
        return f"max |z1| = {sig(row['max_abs_z1'] * 1e3)} mm reaches kb"
    settled = row["rms_z1_settled"] is not None
    rms = row["rms_z1_settled"] if settled else row["rms_z1"]
    return (f"{'settled ' if settled else ''}RMS {sig(rms * 1e3)} mm >= "
            f"{sig(TRACKING_FRACTION * kb * 1e3)} mm (does not track)")


def first_failures(result: LadderResult) -> dict[str, dict]:
    """Per controller, the first rung on which it stops meeting its part of the claims.

    A constrained controller's part is C1's: it completes, keeps ``|z1| < kb`` and
    tracks (settled RMS below ``TRACKING_FRACTION kb``). C4 asks the controllers
    without the BLF to cross ``kb`` and then settle, which a run that tracks does not
    do; for them the ladder records where they stop tracking (completing with the
    settled error below the C1 criterion), and whether C4 held on any rung.

    Returns
    -------
    dict
        Controller to ``{"rung": name or None, "index": i or None, "why": text,
        "held_below": [rung names below the first failure], "tracks_on": [every rung on
        which it tracks]}``.
    """
    rows = table_rows(result)
    kb = result.configs[0].controller.kb
    rungs = result.rungs
    out = {}
    for name in result.runs[0]:
        mine = [r for r in rows if r["controller"] == name]
        first = next((i for i, r in enumerate(mine) if not r["tracks"]), None)
        out[name] = {
            "rung": None if first is None else rungs[first].name,
            "index": first,
            "why": "tracks on every rung" if first is None else _failure(mine[first], kb),
            "held_below": [rungs[i].name for i in range(first if first is not None
                                                         else len(mine))],
            "tracks_on": [rungs[i].name for i, r in enumerate(mine) if r["tracks"]],
        }
    return out


# ---------------------------------------------------------------------------------------
# figure, table, report
# ---------------------------------------------------------------------------------------

def ladder_figure(result: LadderResult, title: str | None = None):
    """Settled RMS error of each controller on each rung [mm], log scale; a run that
    stopped or reached ``kb`` is marked at the top with its event."""
    from .plotting import DASHES, STYLE, plt

    rows = table_rows(result)
    kb = result.configs[0].controller.kb
    rungs = result.rungs
    wide = len(rungs) > 7  # more rungs than the physical-2026a preset's: more room for their names
    fig, ax = plt.subplots(figsize=(10.0 if wide else 8.0, 4.8), layout="constrained")
    x = np.arange(len(rungs))
    top = 10 ** math.ceil(math.log10(kb * 1e3)) * 2
    for name in result.runs[0]:
        color, label = STYLE[name]
        mine = [r for r in rows if r["controller"] == name]
        y = np.array([r["rms_z1_settled"] * 1e3 if r["rms_z1_settled"] is not None
                      and not r["event"] else np.nan for r in mine])
        ax.plot(x, y, color=color, ls=DASHES[name], marker="o", ms=4, lw=1.2, label=label)
        for i, r in enumerate(mine):
            if r["event"]:
                ax.plot(i, top, marker="x", ms=9, mew=2, color=color, ls="none")
    ax.axhline(TRACKING_FRACTION * kb * 1e3, color="grey", ls=":", lw=1.0,
               label=f"C1 tracking criterion ({sig(TRACKING_FRACTION * kb * 1e3)} mm)")
    ax.axhline(kb * 1e3, color="black", ls="--", lw=1.0, label=r"$k_b$")
    ax.set_yscale("log")
    ax.set_xticks(x, [f"{i + 1}. {r.name}" for i, r in enumerate(rungs)], rotation=20)
    ax.set_ylabel("settled RMS error of $z_1$ after 1 s [mm]")
    ax.set_title(title or f"fidelity ladder, {result.preset} gains (x: stopped by an event)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper left", ncol=2)
    return fig


def _fmt(value, scale=1.0, digits=3) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    return sig(value * scale, digits)


def rung_table(result: LadderResult) -> str:
    """The Markdown table, one row per (rung, controller)."""
    head = ("| rung | controller | settled RMS z1 [mm] | max abs z1 [mm] | abs z1 < kb | "
            "RMS u [V] | max abs u [V] | saturated [s] | cavitating b / s [s] | "
            "min / max P [MPa] | event |" + rt.HEADER)
    lines = [head, "|" + "|".join(["---"] * (head.count("|") - 1)) + "|"]
    for i, (rung, runs) in enumerate(zip(result.rungs, result.runs)):
        for name, r in runs.items():
            row = run_row(rung.name, name, r.metrics)
            ev = f"{row['event']} at {sig(row['event_time'], 4)} s" if row["event"] else "–"
            lines.append(
                f"| {i + 1}. {rung.name} | {name} | {_fmt(row['rms_z1_settled'], 1e3)} | "
                f"{_fmt(row['max_abs_z1'], 1e3)} | {_fmt(row['constraint_held'])} | "
                f"{_fmt(row['rms_u'])} | {_fmt(row['max_abs_u'])} | "
                f"{_fmt(row['saturation_time'])} | {_fmt(row['cavitation_time_b'])} / "
                f"{_fmt(row['cavitation_time_s'])} | {_fmt(row['min_pressure'], 1e-6)} / "
                f"{_fmt(row['max_pressure'], 1e-6)} | {ev} |" + rt.cells(row, "limit_cycle"))
    return "\n".join(lines) + "\n"


def claims_by_rung(result: LadderResult) -> str:
    """Which of the claims (:attr:`LadderResult.claim_names`) hold on each rung
    (Markdown table)."""
    names = result.claim_names
    lines = ["| rung | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for i, (rung, claims) in enumerate(zip(result.rungs, result.claims)):
        if not claims:
            continue
        cells = [("held" if claims[c]["held"] else "no") for c in names]
        lines.append(f"| {i + 1}. {rung.name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def failures_table(result: LadderResult) -> str:
    """Per controller, the first rung on which it stops tracking, and why."""
    lines = ["| controller | tracks on | first rung where it does not | why |",
             "|---|---|---|---|"]
    for name, f in first_failures(result).items():
        below = ", ".join(f["tracks_on"]) or "no rung"
        rung = "–" if f["rung"] is None else f"{f['index'] + 1}. {f['rung']}"
        lines.append(f"| {name} | {below} | {rung} | {f['why']} |")
    return "\n".join(lines) + "\n"


def margin_table(fm: dict, num=None) -> str:
    """The flow margin of a valve at full command (Markdown), from
    :func:`hydroknee.flow.flow_margin`'s record ``fm``; ``num`` formats the numbers
    (default :func:`~hydroknee.fmt.sig`)."""
    num = sig if num is None else num
    lines = ["| direction | peak speed [m/s] | peak flow needed [L/min] | valve at full "
             "command [L/min] | margin at the peak | smallest margin over the cycle |",
             "|---|---|---|---|---|---|"]
    for label in ("extend", "retract"):
        d = fm[label]
        lines.append(f"| {label} | {num(d['peak_speed'], 3)} | "
                     f"{num(d['peak_need'] * 6e4, 3)} | "
                     f"{num(d['available_at_peak'] * 6e4, 3)} | "
                     f"{num(d['margin_at_peak'], 3)} | {num(d['min_margin'], 3)} |")
    return "\n".join(lines) + "\n"


def _key_groups(keys) -> list[str]:
    """Keys as code, a run of more than eight of one section as ``section.*`` with their
    number (the leg rung's whole ``[leg]``)."""
    out, i = [], 0
    while i < len(keys):
        sec = keys[i].partition(".")[0]
        j = i
        while j < len(keys) and keys[j].partition(".")[0] == sec:
            j += 1
        out += [f"`{sec}.*` ({j - i} keys)"] if j - i > 8 else [f"`{k}`" for k in keys[i:j]]
        i = j
    return out


def rungs_table(summary: dict) -> str:
    """The rungs of a ladder run (Markdown, from ``metrics.json``): each rung's keys and
    its title, which states the top preset's values."""
    lines = ["| rung | keys | what it adds |", "|---|---|---|"]
    for i, r in enumerate(summary["rungs"]):
        keys = ", ".join(_key_groups(r["keys"])) or "(defaults)"
        lines.append(f"| {i + 1}. `{r['name']}` | {keys} | {r['title'].removeprefix('+ ')} |")
    return "\n".join(lines)


def _by_rung(summary: dict) -> list[tuple[int, str, list[dict]]]:
    rows = summary["rows"]
    names = [r["name"] for r in summary["rungs"]]
    return [(i, name, [r for r in rows if r["rung"] == name]) for i, name in enumerate(names)]


def _span(values, num, digits=3) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "–"
    lo, hi = num(min(values), digits), num(max(values), digits)
    if sig(min(values), digits) == sig(max(values), digits):  # one printed value
        return lo
    return f"{lo} to {hi}" if min(values) < 0.0 else f"{lo}–{hi}"


def settled_table(summary: dict, num=None, review: bool = False) -> str:
    """Settled RMS error per rung and controller [mm], or the event that stopped the
    run, and the claims that hold on the rung (Markdown, from ``metrics.json``).

    A run that completes but does not track (``tracks`` false: ``max |z1| >= kb`` or a
    settled error above the C1 criterion) shows its largest error too; with ``review``,
    a run in a limit cycle (:mod:`hydroknee.sim.review`) says so.
    """
    num = sig if num is None else num
    per_rung = _by_rung(summary)
    controllers = list(dict.fromkeys(r["controller"] for r in summary["rows"]))
    lines = ["| rung | " + " | ".join(controllers) + " | claims held |",
             "|" + "---|" * (len(controllers) + 2)]
    for i, rung, rows in per_rung:
        by_name = {r["controller"]: r for r in rows}
        cells = []
        for name in controllers:
            r = by_name[name]
            if r["event"]:
                cells.append(f"{r['event']} at {num(r['event_time'], 4)} s")
                continue
            rms = r["rms_z1_settled"] if r["rms_z1_settled"] is not None else r["rms_z1"]
            cell = num(rms * 1e3, 3)
            if not r["tracks"]:
                cell += f" (max {num(r['max_abs_z1'] * 1e3, 3)})"
            if review and r.get("limit_cycle"):
                cell += " **limit cycle**"
            cells.append(cell)
        held = [c for c, v in summary["claims"].get(rung, {}).items() if v]
        lines.append(f"| {i + 1}. {rung} | " + " | ".join(cells) + " | "
                     + (", ".join(held) or "none") + " |")
    return "\n".join(lines)


def effort_table(summary: dict, num=None, review: bool = False) -> str:
    """Per rung, the range over the controllers of what the valve and the chambers go
    through: the largest command over the run and after the settle time, the time the
    valve is saturated, the time chamber b and s cavitate, and the pressure range; with
    ``review`` and the reviewer's metrics in the record (:mod:`hydroknee.experiments.review_tables`),
    the chatter RMS, the cavitation episodes, the command's variation, the supply energy,
    the mechanical work done on the load and back (``F x2`` positive and negative) and the
    efficiency too."""
    num = sig if num is None else num
    review = review and rt.has_review(summary["rows"])
    lines = ["| rung | max abs u [V] | max abs u after the settle time [V] | saturated [s] | "
             "cavitating b [s] | cavitating s [s] | min P [MPa] | max P [MPa] |"
             + (" chatter RMS [mm/s] | cavitation episodes b | cavitation episodes s | "
                "command variation [V] | supply energy [J] | work on the load [J] | "
                "work back [J] | efficiency |" if review else ""),
             "|---|---|---|---|---|---|---|---|" + ("---|" * 8 if review else "")]
    for i, rung, rows in _by_rung(summary):
        def col(key, scale=1.0, digits=3):
            return _span([None if r[key] is None else r[key] * scale for r in rows], num,
                         digits)
        lines.append(f"| {i + 1}. {rung} | {col('max_abs_u')} | {col('max_abs_u_settled')} | "
                     f"{col('saturation_time')} | {col('cavitation_time_b')} | "
                     f"{col('cavitation_time_s')} | {col('min_pressure', 1e-6)} | "
                     f"{col('max_pressure', 1e-6)} |"
                     # the episodes are counts: one digit prints them whole
                     + (f" {col('chatter_velocity_rms', 1e3)} | "
                        f"{col('cavitation_episodes_b', digits=1)} | "
                        f"{col('cavitation_episodes_s', digits=1)} | {col('command_variation')} | "
                        f"{col('supply_energy')} | {col('mechanical_work_positive')} | "
                        f"{col('mechanical_work_negative')} | {col('efficiency')} |"
                        if review else ""))
    return "\n".join(lines)


def doc_tables(summary: dict, num=None, review: bool = False) -> dict[str, str]:
    """The tables docs/fidelity.md carries for a ladder run (its ``metrics.json``), by
    block name: ``ladder:PRESET`` (:func:`settled_table`) and ``ladder-effort:PRESET``
    (:func:`effort_table`), ``review`` adding the reviewer's metrics to them (off: the
    pages' tables as they were recorded before these metrics existed); and always, for
    the sections written since, ``ladder-review:PRESET`` and ``ladder-effort-review:PRESET``,
    the same tables with the reviewer's metrics (the limit cycles, the chatter, the
    cavitation episodes, the energy), ``ladder-rungs:PRESET`` (:func:`rungs_table`) and
    ``ladder-margin:PRESET``, the top rung's flow margin (:func:`margin_table`)."""
    preset = summary["preset"]
    return {f"ladder:{preset}": settled_table(summary, num, review),
            f"ladder-effort:{preset}": effort_table(summary, num, review),
            f"ladder-review:{preset}": settled_table(summary, num, True),
            f"ladder-effort-review:{preset}": effort_table(summary, num, True),
            f"ladder-rungs:{preset}": rungs_table(summary),
            f"ladder-margin:{preset}": margin_table(summary["flow_margin"], num).rstrip("\n")}


def _kv_exceptions(result: LadderResult) -> str:
    """The orifice rungs on which the model's ``kv`` is not the top's (an overlap below
    the rung that removes it changes the valve's full opening), as a clause; ``""``
    for none."""
    odd = [f"{result.model_kv[i]:.4g} on rung {i + 1} ({rung.name})"
           for i, (rung, cfg) in enumerate(zip(result.rungs, result.configs))
           if cfg.plant.valve_model == "orifice" and result.model_kv[i] != result.model_kv[-1]]
    return f" except {', '.join(odd)}" if odd else ""


def render_report(result: LadderResult) -> str:
    """``report.md`` of a ladder run."""
    cfg = result.configs[-1]
    sim = cfg.simulation
    parts = [
        f"# Fidelity ladder: `{result.preset}` gains\n",
        f"hydroknee {__version__}; every run {sig(sim.duration)} s, seed {sim.seed}; "
        f"each rung adds the keys of one physical effect, from the `{result.top}` preset, to "
        "the rungs below it (docs/fidelity.md). The controllers keep the paper's model "
        f"(7)-(9); their kv is {result.model_kv[0]:.4g} m^3/(s V) on "
        f"the paper's valve and {result.model_kv[-1]:.4g} m^3/(s V) (the orifice "
        "valve's linearised flow gain at the expected load) from the orifice rung on"
        f"{_kv_exceptions(result)}.\n",
        *([result.claims_note + "\n"] if result.claims_note else []),
        "## Rungs\n",
        "\n".join(f"{i + 1}. **{r.name}**: {r.title}" for i, r in enumerate(result.rungs))
        + "\n",
        "## Where each controller stops tracking\n",
        failures_table(result),
        *(["## Claims per rung\n", claims_by_rung(result)] if result.claim_names else []),
        "## Every run\n",
        rung_table(result),
        "## Flow margin of the top rung's valve\n",
        margin_table(result.flow_margin),
    ]
    refused = [(i, probs) for i, probs in enumerate(result.problems) if probs]
    if refused:
        parts.append("## What validation says about each rung\n")
        for i, probs in refused:
            parts.append(f"- rung {i + 1} ({result.rungs[i].name}): " + "; ".join(probs))
        parts.append("\nA rung is run even where validation would refuse it, to show "
                     "what happens there.\n")
    return "\n".join(parts)


def summary(result: LadderResult) -> dict:
    """The content of ``metrics.json``: the rows, the claims per rung, the first
    failures, the flow margin and the validation problems."""
    return {
        "preset": result.preset,
        "hydroknee_version": __version__,
        "duration": result.configs[0].simulation.duration,
        "seed": result.configs[0].simulation.seed,
        "rungs": [{"name": r.name, "title": r.title, "keys": list(r.keys)}
                  for r in result.rungs],
        "rows": table_rows(result),
        "claims": {result.rungs[i].name: {c: v["held"] for c, v in cl.items()}
                   for i, cl in enumerate(result.claims) if cl},
        "first_failures": first_failures(result),
        "flow_margin": result.flow_margin,
        "problems": {result.rungs[i].name: p for i, p in enumerate(result.problems)},
        "model_kv": list(result.model_kv),
    }


__all__ = ["TABLE_COLUMNS", "run_row", "table_rows", "first_failures", "ladder_figure",
           "rung_table", "claims_by_rung", "failures_table", "margin_table",
           "settled_table", "effort_table", "rungs_table", "doc_tables", "render_report",
           "summary"]
