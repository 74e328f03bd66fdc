"""``report.md`` of a reproduction, and the tables the documentation pages show.

Every table here is rendered from the summary that
:func:`hydroknee.paper.reproduce.reproduce` returns (the content of
``metrics.json``). The documentation pages carry the same tables between the markers
``<!-- hydroknee:NAME -->`` and ``<!-- /hydroknee:NAME -->`` (names in
:func:`doc_tables`), so that every number they show comes from one run::

    hydroknee reproduce --out results
    hydroknee ladder --preset physical-2026a --out ladder-physical-2026a
    hydroknee ladder --preset retuned --out ladder-retuned
    python tools/reproduction_docs.py results/metrics.json README.md docs/*.md \
        --ladder ladder-physical-2026a/metrics.json --ladder ladder-retuned/metrics.json

rewrites those blocks (``--check`` only reports the pages that differ), and
``tests/experiments/test_documented_numbers.py`` runs the study and checks the pages.

Numbers are printed with three significant digits in fixed notation (integer parts
keep all their digits: 1796, not 1.80e+03), times with four.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from ..fmt import DIGITS, sig
from .claims import (CONSTRAINED, DOB_REDUCTION, TRACKING_FRACTION, UNCONSTRAINED,
                     reference_note)

_CONTROLLERS = CONSTRAINED + UNCONSTRAINED

#: Significant digits of the tables (times get one more).

#: ``num(value, digits) -> str``, how a table prints a number (default :func:`sig`).
NumberFormat = Callable[[float, int], str]


class _Fmt:
    """The number printer of one rendering: :func:`sig`, or a caller's ``num``."""

    def __init__(self, digits: int, num: NumberFormat | None):
        self.digits = digits
        self.num = sig if num is None else num

    def __call__(self, x, scale: float = 1.0, extra: int = 0) -> str:
        return "–" if x is None else self.num(x * scale, self.digits + extra)

    def mm(self, x) -> str:
        return self(x, 1e3)

    def time(self, x) -> str:
        return self(x, extra=1)

    def span(self, values, scale: float = 1.0, extra: int = 0) -> str:
        """``lo–hi`` of the values, or one number when both print alike."""
        lo, hi = min(values) * scale, max(values) * scale
        if sig(lo, self.digits + extra) == sig(hi, self.digits + extra):
            return self.num(lo, self.digits + extra)
        return f"{self.num(lo, self.digits + extra)}–{self.num(hi, self.digits + extra)}"


def _event(m, f: _Fmt, review: bool = False) -> str:
    """The run's outcome; with ``review``, a limit cycle (:mod:`hydroknee.sim.review`)
    is named after it."""
    ev = m["event"]
    out = "completed" if ev is None else f"{ev['type']} at {f.time(ev['time'])} s"
    return out + ", **limit cycle**" if review and m.get("limit_cycle") else out


def metrics_table(controllers: dict, digits: int = DIGITS,
                  num: NumberFormat | None = None, review: bool = False) -> str:
    """Markdown table of the per-controller metrics (lengths in mm, u in V, p in MPa);
    ``review`` flags the runs in a limit cycle (off: the pages' tables as recorded)."""
    f = _Fmt(digits, num)
    first = next(iter(controllers.values()))
    after = f"after {first['settle_time']:g} s"
    rows = [f"| controller | RMS z1 [mm] | max abs z1 [mm] | RMS z1 {after} [mm] | "
            f"max abs z1 {after} [mm] | first abs z1 >= kb [s] | RMS u [V] | "
            "max abs u [V] | min pressure [MPa] | run |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for name in _CONTROLLERS:
        if name not in controllers:
            continue
        m = controllers[name]
        rows.append(
            f"| `{name}` | {f.mm(m['rms_z1'])} | {f.mm(m['max_abs_z1'])} | "
            f"{f.mm(m['rms_z1_settled'])} | {f.mm(m['max_abs_z1_settled'])} | "
            f"{f.time(m['first_violation_time'])} | {f(m['rms_u'])} | "
            f"{f(m['max_abs_u'])} | {f(m['min_pressure'], 1e-6)} | "
            f"{_event(m, f, review)} |")
    return "\n".join(rows)


def sampled_rates_table(rates: dict, digits: int = DIGITS,
                        num: NumberFormat | None = None) -> str:
    """Markdown table of the study's sampled-data rows
    (:func:`hydroknee.paper.fig10_sample_rate.run_rates`): per rate of the report
    and controller, the settled RMS and max abs z1, the run's outcome and validation's
    verdict on the sample period."""
    from .fig10_sample_rate import DELAY, ROW_RATES

    f = _Fmt(digits, num)
    rows = ["| controller | sample rate | delay | RMS z1 after 1 s [mm] | max abs z1 [mm] | "
            "run | validation |", "|---|---|---|---|---|---|---|"]
    for rate in ROW_RATES:
        for name in CONSTRAINED:
            entry = rates.get(f"{name}@{rate:g}")
            if entry is None:
                continue
            m = entry["metrics"]
            rows.append(f"| `{name}` | {rate / 1e3:g} kHz | {DELAY} | "
                        f"{f.mm(m['rms_z1_settled'])} | {f.mm(m['max_abs_z1'])} | "
                        f"{_event(m, f)} | {entry['validation']} |")
    return "\n".join(rows)


def _cell(text: str) -> str:
    """Text for a markdown table cell (a ``|`` would end the cell)."""
    return text.replace("|", "\\|")


def claims_table(claims: dict) -> str:
    """Markdown table of claims C1-C4: held or not, and why (``claims.evaluate``'s words)."""
    rows = ["| claim | statement | held | numbers |", "|---|---|---|---|"]
    for cid in ("C1", "C2", "C3", "C4"):
        c = claims[cid]
        rows.append(f"| {cid} | {_cell(c['statement'])} | "
                    f"{'**held**' if c['held'] else 'not held'} | {_cell(c['why'])} |")
    return "\n".join(rows)


# ---- one cell per claim and preset: held or not, with the numbers that decide it ------

def _group(names: Sequence[str], of: Sequence[str]) -> tuple[str, bool]:
    """Subject naming ``names`` among ``of`` and whether it is plural."""
    if len(names) == len(of):
        return ("all four" if len(of) == 4 else "both"), True
    return ", ".join(names), len(names) > 1


def _verb(plural: bool, singular: str, plural_form: str) -> str:
    return plural_form if plural else singular


def _c1(ctrl: dict, claim: dict, kb: float, f: _Fmt) -> str:
    stopped = [n for n in CONSTRAINED if ctrl[n]["stopped_early"]]
    over = [n for n in CONSTRAINED if n not in stopped and ctrl[n]["max_abs_z1"] >= kb]
    unsettled = [n for n in CONSTRAINED if n not in stopped and n not in over
                 and ctrl[n]["rms_z1_settled"] is None]
    loose = [n for n in CONSTRAINED if n not in stopped and n not in over
             and n not in unsettled and ctrl[n]["rms_z1_settled"] >= TRACKING_FRACTION * kb]
    if claim["held"]:
        return (f"**held**: {f.span([ctrl[n]['rms_z1_settled'] for n in CONSTRAINED], 1e3)} mm "
                f"RMS after {ctrl['sf']['settle_time']:g} s, max abs z1 "
                f"{f.span([ctrl[n]['max_abs_z1'] for n in CONSTRAINED], 1e3)} mm < kb")
    parts = []
    if stopped:
        who, pl = _group(stopped, CONSTRAINED)
        kinds = ", ".join(sorted({ctrl[n]["event"]["type"] for n in stopped}))
        parts.append(f"{who} {_verb(pl, 'stops', 'stop')} ({kinds}) at "
                     f"{f.span([ctrl[n]['event']['time'] for n in stopped], extra=1)} s")
    if over:
        who, pl = _group(over, CONSTRAINED)
        parts.append(f"{who} {_verb(pl, 'reaches', 'reach')} kb")
    if unsettled:
        who, pl = _group(unsettled, CONSTRAINED)
        parts.append(f"{who} {_verb(pl, 'has', 'have')} no settled error: the run ends "
                     f"before {ctrl['sf']['settle_time']:g} s")
    if loose:
        who, pl = _group(loose, CONSTRAINED)
        parts.append(f"{who} {_verb(pl, 'has', 'have')} "
                     f"{f.span([ctrl[n]['rms_z1_settled'] for n in loose], 1e3)} mm RMS after "
                     f"{ctrl['sf']['settle_time']:g} s "
                     f"(tracking needs < {TRACKING_FRACTION * kb * 1e3:g} mm)")
    return "not held: " + ("; ".join(parts) if parts else _cell(claim["why"]))


def _c2(ctrl: dict, claim: dict, f: _Fmt) -> str:
    stopped = [n for n in CONSTRAINED if ctrl[n]["stopped_early"]]
    if stopped:
        who, pl = _group(stopped, CONSTRAINED)
        return f"not held: {who} {_verb(pl, 'stops', 'stop')}, no settled errors to compare"
    rms = {n: ctrl[n]["rms_z1_settled"] for n in CONSTRAINED}
    if any(v is None for v in rms.values()):
        return (f"not held: no settled error, the run ends before "
                f"{ctrl['sf']['settle_time']:g} s")
    sf, of = f.mm(rms["sf"]), f.mm(rms["of"])
    if claim["held"]:
        return f"**held**: sf {sf} mm < of {of} mm"
    best = min(CONSTRAINED, key=rms.get)
    if rms[best] < rms["sf"]:
        return f"not held: {best} {f.mm(rms[best])} mm < sf {sf} mm"
    return f"not held: of {of} mm is not larger than sf {sf} mm"


def _c3(ctrl: dict, claim: dict, f: _Fmt) -> str:
    ratios = claim["numbers"]["rms_ratio_dob_over_nodob"]
    if any(r is None for r in ratios.values()):
        stopped = [n for n in CONSTRAINED if ctrl[n]["stopped_early"]]
        if not stopped:  # no settled window: the horizon ends before the settle time
            return (f"not held: no settled error, the run ends before "
                    f"{ctrl['sf']['settle_time']:g} s")
        who, pl = _group(stopped, CONSTRAINED)
        return f"not held: {who} {_verb(pl, 'stops', 'stop')}, no ratios"
    held = "**held**" if claim["held"] else "not held"
    text = ", ".join(f"{f(ratios[k])} ({k})" for k in ("sf", "of"))
    return (f"{held}: RMS with / without observer {text}; "
            f"needs <= {1.0 - DOB_REDUCTION:g}")


def _c4(ctrl: dict, claim: dict, kb: float, f: _Fmt) -> str:
    nums = claim["numbers"]
    stopped = [n for n in UNCONSTRAINED if not nums[n]["completed"]]
    never = [n for n in UNCONSTRAINED if n not in stopped and nums[n]["first_violation_time"] is None]
    crossed = [n for n in UNCONSTRAINED if n not in stopped and n not in never]
    loose = [n for n in crossed if nums[n]["final_window_max_abs_z1"] >= kb]
    settled = [n for n in crossed if n not in loose]
    parts = []
    if stopped:
        who, pl = _group(stopped, UNCONSTRAINED)
        parts.append(f"{who} {_verb(pl, 'stops', 'stop')} at "
                     f"{f.span([ctrl[n]['event']['time'] for n in stopped], extra=1)} s")
    if never:
        who, pl = _group(never, UNCONSTRAINED)
        subject = "neither reaches" if who == "both" else f"{who} never reaches"
        parts.append(f"{subject} kb (max abs z1 "
                     f"{f.span([nums[n]['max_abs_z1'] for n in never], 1e3)} mm)")
    for group, how in ((loose, ("but does not settle", "but do not settle")),
                       (settled, ("and settles", "and settle"))):
        if group:
            who, pl = _group(group, UNCONSTRAINED)
            parts.append(
                f"{who} {_verb(pl, 'exceeds', 'exceed')} kb from "
                f"{f.span([nums[n]['first_violation_time'] for n in group], extra=1)} s "
                f"{_verb(pl, *how)} (last-second max abs z1 "
                f"{f.span([nums[n]['final_window_max_abs_z1'] for n in group], 1e3)} mm)")
    return ("**held**: " if claim["held"] else "not held: ") + "; ".join(parts)


def claims_summary_table(comparison: dict, presets: Sequence[str] | None = None,
                         digits: int = DIGITS, num: NumberFormat | None = None) -> str:
    """Claims C1-C4 per preset, each cell held or not with the numbers that decide it.

    ``comparison`` is the summary's ``comparison`` (preset name to ``controllers``
    and ``claims``); ``presets`` selects and orders the columns (default: all).
    """
    f = _Fmt(digits, num)
    names = list(comparison) if presets is None else list(presets)
    rows = ["| claim | " + " | ".join(f"`{n}`" for n in names) + " |",
            "|---" * (len(names) + 1) + "|"]
    for cid in ("C1", "C2", "C3", "C4"):
        cells = []
        for n in names:
            ctrl, claims = comparison[n]["controllers"], comparison[n]["claims"]
            kb = ctrl["sf"]["kb"]
            claim = claims[cid]
            cells.append({"C1": lambda: _c1(ctrl, claim, kb, f),
                          "C2": lambda: _c2(ctrl, claim, f),
                          "C3": lambda: _c3(ctrl, claim, f),
                          "C4": lambda: _c4(ctrl, claim, kb, f)}[cid]())
        statement = _cell(comparison[names[0]]["claims"][cid]["statement"])
        rows.append(f"| {cid} {statement} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _presets(summary: dict) -> dict:
    """Preset name to ``{"controllers", "claims"}``: the comparison, or the run alone."""
    if summary.get("comparison"):
        return summary["comparison"]
    return {summary["preset"]: {"controllers": summary["controllers"],
                                "claims": summary["claims"]}}


def _ordered(studies: dict) -> dict:
    """The presets in the order of :data:`hydroknee.presets.PRESETS` (``metrics.json``
    sorts its keys), any other name after them."""
    from ..presets import PRESETS

    rank = {name: i for i, name in enumerate(PRESETS)}
    return {n: studies[n] for n in sorted(studies, key=lambda n: (rank.get(n, len(rank)), n))}


def doc_tables(summary: dict, digits: int = DIGITS,
               num: NumberFormat | None = None) -> dict[str, str]:
    """Every table the documentation pages may carry, by block name.

    ``claims`` (all presets side by side), ``claims:PRESET`` (one column) and
    ``metrics:PRESET`` (:func:`metrics_table`), for each preset of the summary.
    """
    presets = _ordered(_presets(summary))
    out = {"claims": claims_summary_table(presets, digits=digits, num=num)}
    if summary.get("sampled_rates"):
        out["sampled-rates"] = sampled_rates_table(summary["sampled_rates"], digits, num)
    for name, study in presets.items():
        out[f"claims:{name}"] = claims_summary_table(presets, [name], digits, num)
        out[f"metrics:{name}"] = metrics_table(study["controllers"], digits, num)
    return out


def _dt_text(dt) -> str:
    """The plant step as the report prints it (``"auto"``: chosen at the run's start)."""
    return f"{dt:g} s" if not isinstance(dt, str) else f"{dt} (chosen at the start of each run)"


def _initial_text(cfg: dict, initial: tuple[float, float]) -> str:
    """The initial rod state as the report prints it: ``initial`` (x1 [m], x2 [m/s], as
    the analysis resolved them), with ``"reference"`` (the rod starting on the
    reference) named where the configuration ``cfg`` says so."""
    x0, v0 = initial
    init = cfg["initial"]
    x_note = ' (x1d(0): initial.rod_position = "reference")' \
        if init["rod_position"] == "reference" else ""
    v_note = ' (dx1d/dt(0): initial.rod_velocity = "reference")' \
        if init["rod_velocity"] == "reference" else ""
    return f"x1 = {x0 * 1e3:g} mm{x_note}, x2 = {v0:g} m/s{v_note}"


def render_report(summary: dict, figures: list[str], initial: tuple[float, float]) -> str:
    """The whole ``report.md`` for a reproduction summary (``metrics.json`` content):
    formatting only, of the summary, the figure files and the initial rod state
    (x1 [m], x2 [m/s]) the analysis resolved
    (:attr:`hydroknee.paper.reproduce.Reproduction.initial`)."""
    cfg = summary["config"]
    bs = cfg["controller"]["backstepping"]  # the law of the study
    kb = cfg["controller"]["kb"]
    lines = [
        f"# Reproduction of the simulation study — `{summary['preset']}` preset",
        "",
        f"hydroknee {summary['hydroknee_version']}, seed {summary['seed']}, "
        f"{cfg['simulation']['duration']:g} s per controller at dt = {_dt_text(cfg['simulation']['dt'])} "
        f"(fixed-step RK4), kb = {kb * 1e3:g} mm.",
        "",
        *([reference_note(cfg["reference"]), ""] if reference_note(cfg["reference"]) else []),
        "## Metrics",
        "",
        metrics_table(summary["controllers"], review=True),
        "",
        "## Claims",
        "",
        f"C1 counts a controller as tracking when its RMS error after the first second is "
        f"below {TRACKING_FRACTION:g} kb = {TRACKING_FRACTION * kb * 1e3:g} mm; C3 calls an "
        f"error reduction of at least {DOB_REDUCTION:.0%} by the observer substantial "
        "(definitions in `hydroknee.paper.claims`).",
        "",
        claims_table(summary["claims"]),
        "",
        "## Figures",
        "",
    ]
    for name in figures:
        if name.endswith(".png"):
            lines += [f"![{name[:-4]}]({name})", ""]
    if summary.get("fig10", {}).get("drawn") is False:
        lines += [summary["fig10"]["why"] + ".", ""]
    if summary.get("sampled_rates"):
        from .fig10_sample_rate import DELAY

        lines += [
            "## Sampled-data control at lower rates",
            "",
            "The constrained controllers of the `retuned` preset (whatever the preset above), "
            f"the law sampled at 10, 2 and 1 kHz with {DELAY} sample of delay, "
            f"{cfg['simulation']['duration']:g} s, seed {summary['seed']}; the plant is sub-stepped "
            "at 1e-5 s. 'validation' is what `hydroknee simulate` would say of that sample "
            "period (these runs are not refused: they show where the laws stop working). "
            "Fig. 10 plots the settled error against the rate.",
            "",
            sampled_rates_table(summary["sampled_rates"]),
            "",
        ]
    lines += [
        "## Reconstruction choices of this configuration",
        "",
        "Quantities the paper does not give, as used in this run:",
        "",
        f"- valve gain kv = {cfg['plant']['valve_gain']:g} m³/(s·V)",
        f"- leakage Cli = {cfg['plant']['internal_leakage']:g}, "
        f"Cle = {cfg['plant']['external_leakage']:g} m³/(s·Pa)",
        f"- initial state {_initial_text(cfg, initial)}, Pb = {cfg['initial']['pressure_b']:g} Pa, "
        f"Ps = {cfg['initial']['pressure_s']:g} Pa",
        f"- RBF width c = {bs['rbf_width']:g}, observer β1 = "
        f"{bs['observer_beta1']:g}",
        f"- direction-aware input gain: {bs['direction_aware_gain']}",
        f"- gains k1 = {bs['k1']:g}, k2 = {bs['k2']:g}, "
        f"k3 = {bs['k3']:g}, kd = {bs['kd']:g}, "
        f"Φh = {bs['adaptation_gain']:g}, σh = {bs['sigma']:g}",
        "",
    ]
    if summary.get("comparison"):
        tables = doc_tables(summary)
        lines += [
            "## All presets side by side",
            "",
            "Every preset run for real with the same seed. These are the tables of the "
            "documentation (`python tools/reproduction_docs.py metrics.json PAGE.md` "
            "writes them into a page).",
            "",
            tables["claims"],
            "",
        ]
        for name in _ordered(summary["comparison"]):
            lines += [f"### `{name}`", "", tables[f"metrics:{name}"], ""]
    return "\n".join(lines)
