"""``report.md`` of a reproduction: metrics, claims, figures and the preset comparison."""

from __future__ import annotations

from .claims import CONSTRAINED, DOB_REDUCTION, TRACKING_FRACTION, UNCONSTRAINED

_CONTROLLERS = CONSTRAINED + UNCONSTRAINED


def _mm(x) -> str:
    return "–" if x is None else f"{x * 1e3:.3g}"


def _num(x, fmt="{:.3g}") -> str:
    return "–" if x is None else fmt.format(x)


def _event(m) -> str:
    ev = m["event"]
    return "completed" if ev is None else f"{ev['type']} at {ev['time']:.4g} s"


def metrics_table(controllers: dict) -> str:
    """Markdown table of the per-controller metrics (lengths in mm, u in V)."""
    rows = ["| controller | RMS z1 [mm] | max abs z1 [mm] | RMS z1 after 1 s [mm] | "
            "max abs z1 after 1 s [mm] | first abs z1 >= kb [s] | RMS u [V] | max abs u [V] | run |",
            "|---|---|---|---|---|---|---|---|---|"]
    for name in _CONTROLLERS:
        if name not in controllers:
            continue
        m = controllers[name]
        rows.append(
            f"| `{name}` | {_mm(m['rms_z1'])} | {_mm(m['max_abs_z1'])} | "
            f"{_mm(m['rms_z1_settled'])} | {_mm(m['max_abs_z1_settled'])} | "
            f"{_num(m['first_violation_time'], '{:.4g}')} | {_num(m['rms_u'])} | "
            f"{_num(m['max_abs_u'])} | {_event(m)} |")
    return "\n".join(rows)


def _cell(text: str) -> str:
    """Text for a markdown table cell (a ``|`` would end the cell)."""
    return text.replace("|", "\\|")


def claims_table(claims: dict) -> str:
    """Markdown table of claims C1-C4: held or not, and why."""
    rows = ["| claim | statement | held | numbers |", "|---|---|---|---|"]
    for cid in ("C1", "C2", "C3", "C4"):
        c = claims[cid]
        rows.append(f"| {cid} | {_cell(c['statement'])} | "
                    f"{'**held**' if c['held'] else 'not held'} | {_cell(c['why'])} |")
    return "\n".join(rows)


def comparison_table(comparison: dict) -> str:
    """Side-by-side table of the claims and the settled RMS errors of every preset."""
    names = list(comparison)
    head = "| | " + " | ".join(f"`{n}`" for n in names) + " |"
    rows = [head, "|---" * (len(names) + 1) + "|"]
    for cid in ("C1", "C2", "C3", "C4"):
        rows.append(f"| {cid} | " + " | ".join(
            "held" if comparison[n]["claims"][cid]["held"] else "not held" for n in names) + " |")
    for ctrl in _CONTROLLERS:
        cells = []
        for n in names:
            m = comparison[n]["controllers"][ctrl]
            cell = f"{_mm(m['rms_z1_settled'])} / {_mm(m['max_abs_z1'])}"
            if m["event"] is not None:
                cell += f" ({m['event']['type']} at {m['event']['time']:.3g} s)"
            cells.append(cell)
        rows.append(f"| `{ctrl}` RMS after 1 s / max abs z1 [mm] | " + " | ".join(cells) + " |")
    for ctrl in _CONTROLLERS:
        rows.append(f"| `{ctrl}` RMS u [V] | " + " | ".join(
            _num(comparison[n]["controllers"][ctrl]["rms_u"]) for n in names) + " |")
    return "\n".join(rows)


def render_report(summary: dict, figures: list[str]) -> str:
    """The whole ``report.md`` for a reproduction summary (``metrics.json`` content)."""
    cfg = summary["config"]
    kb = cfg["controller"]["kb"]
    lines = [
        f"# Reproduction of the simulation study — `{summary['preset']}` preset",
        "",
        f"hydroknee {summary['hydroknee_version']}, seed {summary['seed']}, "
        f"{cfg['sim']['duration']:g} s per controller at dt = {cfg['sim']['dt']:g} s "
        f"(fixed-step RK4), kb = {kb * 1e3:g} mm.",
        "",
        "## Metrics",
        "",
        metrics_table(summary["controllers"]),
        "",
        "## Claims",
        "",
        f"C1 counts a controller as tracking when its RMS error after the first second is "
        f"below {TRACKING_FRACTION:g} kb = {TRACKING_FRACTION * kb * 1e3:g} mm; C3 calls an "
        f"error reduction of at least {DOB_REDUCTION:.0%} by the observer substantial "
        "(definitions in `hydroknee.experiments.claims`).",
        "",
        claims_table(summary["claims"]),
        "",
        "## Figures",
        "",
    ]
    for name in figures:
        if name.endswith(".png"):
            lines += [f"![{name[:-4]}]({name})", ""]
    lines += [
        "## Reconstruction choices of this configuration",
        "",
        "Quantities the paper does not give, as used in this run:",
        "",
        f"- valve gain kv = {cfg['plant']['valve_gain']:g} m³/(s·V)",
        f"- leakage Cli = {cfg['plant']['internal_leakage']:g}, "
        f"Cle = {cfg['plant']['external_leakage']:g} m³/(s·Pa)",
        f"- initial state x1 = {cfg['initial']['rod_position'] * 1e3:g} mm, "
        f"x2 = {cfg['initial']['rod_velocity']:g} m/s, Pb = {cfg['initial']['pressure_b']:g} Pa, "
        f"Ps = {cfg['initial']['pressure_s']:g} Pa",
        f"- RBF width c = {cfg['controller']['rbf_width']:g}, observer β1 = "
        f"{cfg['controller']['observer_beta1']:g}",
        f"- direction-aware input gain: {cfg['controller']['direction_aware_gain']}",
        f"- gains k1 = {cfg['controller']['k1']:g}, k2 = {cfg['controller']['k2']:g}, "
        f"k3 = {cfg['controller']['k3']:g}, kd = {cfg['controller']['kd']:g}, "
        f"Φh = {cfg['controller']['adaptation_gain']:g}, σh = {cfg['controller']['sigma']:g}",
        "",
    ]
    if summary.get("comparison"):
        lines += [
            "## All presets side by side",
            "",
            "Every preset run for real with the same seed.",
            "",
            comparison_table(summary["comparison"]),
            "",
        ]
    return "\n".join(lines)
