"""The markdown of a sweep report, ``report.md``
(:func:`hydroknee.sweep.report.write_report`): the headline, every table, the figures,
the commands that re-create the notable runs and the spec."""

from __future__ import annotations

import math

from ..tracking import LIMIT_CYCLE_FRACTION


def _fmt(v, scale: float = 1.0, digits: int = 4) -> str:
    """A table cell: ``-`` for ``None`` or a non-finite number, 4 significant digits."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, float):
        return f"{v * scale:.{digits}g}"
    return str(v)


def _review(rows: list[dict], keys: list[str]) -> list[str]:
    """The section of the reviewer's table (:func:`hydroknee.sweep.review.review_table`)."""
    if not rows:
        return []
    lines = ["", "## What a reviewer reads (completed runs)", "",
             "The chatter is the RMS of the rod velocity above "
             "`simulation.chatter_frequency` after the settle time; a run is in a limit "
             f"cycle when it exceeds {LIMIT_CYCLE_FRACTION:g} times the reference's velocity "
             "RMS. Cavitation episodes count the entries into the cavitation floor; the "
             "supply energy is the orifice valve's over the whole run.", "",
             "| controller | " + " | ".join(f"`{k}`" for k in keys) + (" | " if keys else "")
             + "completed | chatter RMS [mm/s]: 50 % / 95 % / max | largest chatter / "
             "reference velocity RMS | limit cycles | runs with cavitation | most cavitation "
             "episodes b / s | supply energy [J]: 5 % / 50 % / 95 % |",
             "|---" * (8 + len(keys)) + "|"]
    for r in rows:
        chatter = " / ".join(_fmt(r[f"chatter_velocity_rms_{q}"], 1e3)
                             for q in ("q50", "q95", "max"))
        supply = " / ".join(_fmt(r[f"supply_energy_{q}"]) for q in ("q05", "q50", "q95"))
        lines.append(f"| {r['controller']} | " + "".join(f"{_fmt(r[k])} | " for k in keys)
                     + f"{r['completed']} | {chatter} | {_fmt(r['chatter_ratio_max'])} | "
                     f"{_fmt(r['limit_cycle_runs'])} | {_fmt(r['cavitation_runs'])} | "
                     f"{_fmt(r['cavitation_episodes_b_max'])} / "
                     f"{_fmt(r['cavitation_episodes_s_max'])} | {supply} |")
    return lines


def report_markdown(ds, s: dict, figures: list[str], store: str) -> str:
    """``report.md`` of the sweep Dataset ``ds`` from :func:`~hydroknee.sweep.report.summarize`'s
    record ``s``, with the figures' file names and the store's path."""
    keys = [d for d in s["dimensions"] if d not in ("controller", "sample", "seed")]
    lines = ["# Sweep report", "",
             f"Store `{store}`: {s['runs']} runs over {' x '.join(f'{d} ({ds.sizes[d]})' for d in s['dimensions'])}; "
             f"sweep sha256 `{s['sweep_sha256']}`, hydroknee {ds.attrs.get('hydroknee_version')}.",
             "", "## Headline", ""] + [f"- {h}" for h in s["headline"]]
    lines += ["", "## P(|z1| >= kb) per controller and grid point", "",
              "Runs in which |z1| reached kb at some step, with the 95 % Wilson score interval "
              "(pooled over samples and seeds).", "",
              "| controller | " + " | ".join(f"`{k}`" for k in keys)
              + (" | " if keys else "") + "runs | violations | P | 95 % interval | stopped early |",
              "|---" * (6 + len(keys)) + "|"]
    for r in s["violation"]:
        lines.append(f"| {r['controller']} | " + "".join(f"{_fmt(r[k])} | " for k in keys)
                     + f"{r['runs']} | {r['violations']} | {_fmt(r['p'])} | "
                     f"[{_fmt(r['wilson_low'])}, {_fmt(r['wilson_high'])}] | {r['stopped_early']} |")
    lines += ["", f"## Quantiles of `{s['quantile_metric']}` [mm] (completed runs)", "",
              "| controller | " + " | ".join(f"`{k}`" for k in keys) + (" | " if keys else "")
              + "completed | 5 % | 25 % | 50 % | 75 % | 95 % | max |",
              "|---" * (8 + len(keys)) + "|"]
    for r in s["quantiles"]:
        lines.append(f"| {r['controller']} | " + "".join(f"{_fmt(r[k])} | " for k in keys)
                     + f"{r['completed']} | " + " | ".join(
                         _fmt(r[q], 1e3) for q in ("q05", "q25", "q50", "q75", "q95", "max"))
                     + " |")
    ev_names = [k for k in (s["events"][0] if s["events"] else {})
                if k not in ("controller", "runs", *keys)]
    lines += ["", "## Share of runs per event", "",
              "| controller | " + " | ".join(f"`{k}`" for k in keys) + (" | " if keys else "")
              + "runs | " + " | ".join(ev_names) + " |",
              "|---" * (2 + len(keys) + len(ev_names)) + "|"]
    for r in s["events"]:
        lines.append(f"| {r['controller']} | " + "".join(f"{_fmt(r[k])} | " for k in keys)
                     + f"{r['runs']} | " + " | ".join(_fmt(r[e]) for e in ev_names) + " |")
    if s["sensitivity"]:
        cs = [str(c) for c in ds["controller"].values]
        lines += ["", f"## Sensitivity: Spearman's rho with `{s['sensitivity_metric']}`", "",
                  "Rank correlation of each random key's draw with the error of the completed "
                  "runs (within each grid point, combined by Fisher's z), 95 % interval; "
                  "ranked by the mean |rho| over the controllers.", "",
                  "| rank | key | mean abs rho | " + " | ".join(cs) + " |",
                  "|---" * (3 + len(cs)) + "|"]
        for r in s["sensitivity"]:
            cells = [f"{_fmt(r['controllers'][c]['rho'], 1, 3)} "
                     f"[{_fmt(r['controllers'][c]['low'], 1, 3)}, "
                     f"{_fmt(r['controllers'][c]['high'], 1, 3)}]" for c in cs]
            lines.append(f"| {r['rank']} | `{r['key']}` | {_fmt(r['mean_abs_rho'], 1, 3)} | "
                         + " | ".join(cells) + " |")
    lines += _review(s.get("review", []), keys)
    lines += ["", "## Figures", ""] + [f"![{f}](figures/{f})" for f in figures]
    lines += ["", "## Re-creating a run", "",
              "Each command below reruns one run of the sweep exactly (its metrics equal the "
              "stored ones); `scenario.toml` is the sweep's base scenario.", ""]
    for c in s["commands"]:
        lines += [f"- {c['what']}:", "", "  ```bash", f"  {c['command']}", "  ```", ""]
    lines += ["## The spec", "", "```toml", ds.attrs.get("sweep_spec", "").rstrip(), "```", ""]
    return "\n".join(lines)


__all__ = ["report_markdown"]
