"""The tables docs/search.md shows for a recorded retune, rendered from its JSON record.

``docs/search.md`` carries them between ``<!-- hydroknee:search-top:NAME -->`` (and
``search-verified:NAME``, ``search-claims:NAME``) markers, ``NAME`` the record's file
stem; ``tests/paper/test_search.py`` checks that the page equals what
:func:`doc_tables` renders from ``data/search/NAME.jsonl``::

    python tools/search_tables.py data/search/retune_physical.jsonl docs/search.md
"""

from __future__ import annotations


from ...fmt import sig
from .record import RetuneResult

#: Short names of the searched keys, in the tables' column order.
_COLUMNS = {"controller.backstepping.k1": "k1", "controller.backstepping.k2": "k2", "controller.backstepping.k3": "k3",
            "controller.backstepping.kd": "kd", "controller.backstepping.adaptation_gain": "Phi_h",
            "controller.backstepping.sigma": "sigma_h", "controller.backstepping.observer_epsilon": "epsilon [s]"}


def _gain(v: float) -> str:
    return f"{v:.4g}"


def top_table(record: RetuneResult, n: int = 12) -> str:
    """The ``n`` best evaluations of the search: rank, evaluation number, cost [mm] and
    the gains (Markdown)."""
    keys = [k for k in _COLUMNS if k in record.bounds_log10]
    lines = ["| rank | eval # | cost [mm] | " + " | ".join(_COLUMNS[k] for k in keys) + " |",
             "|" + "---|" * (3 + len(keys))]
    for row in record.rows[:n]:
        mark = "**" if row["rank"] == 1 else ""
        lines.append(f"| {mark}{row['rank']}{mark} | {row['evaluation']} | "
                     f"{row['cost'] * 1e3:.3f} | "
                     + " | ".join(_gain(row["overrides"][k]) for k in keys) + " |")
    return "\n".join(lines)


def verified_table(record: RetuneResult) -> str:
    """The re-check of the best points on the long horizon: costs on both horizons, the
    settled RMS error of each controller on the first seed [mm], and the largest command
    of any run [V] (Markdown)."""
    seeds = [str(s) for s in record.settings["seeds"]]
    names = list(record.verified[0]["runs"][seeds[0]])
    lines = ["| search rank | cost {0:g} s [mm] | cost {1:g} s [mm] | ".format(
                 record.settings["duration_s"], record.settings["verify_duration_s"])
             + " | ".join(names) + " | max abs u [V] |",
             "|" + "---|" * (4 + len(names))]
    for v in record.verified:
        runs = v["runs"]
        first = runs[seeds[0]]
        u = max(r["max_abs_u_V"] for s in runs.values() for r in s.values())
        mark = "**" if v["search_rank"] == 1 else ""
        cost = "infeasible" if not v["feasible"] else f"{v['cost'] * 1e3:.3f}"
        lines.append(f"| {mark}{v['search_rank']}{mark} | {v['search_cost'] * 1e3:.3f} | "
                     f"{cost} | " + " | ".join(sig(first[n]["rms_settled_mm"])
                                               if first[n]["rms_settled_mm"] is not None
                                               else "–" for n in names)
                     + f" | {sig(u)} |")
    return "\n".join(lines)


def claims_table(record: RetuneResult) -> str:
    """The chosen setting on the claims' seed: per controller, the settled RMS error,
    the largest error and the largest command, and the claims held (Markdown)."""
    seed = str(record.settings["claims_seed"])
    runs = record.claims["runs"][seed]
    lines = ["| controller | settled RMS z1 [mm] | max abs z1 [mm] | max abs u [V] | event |",
             "|---|---|---|---|---|"]
    for name, r in runs.items():
        rms = "–" if r["rms_settled_mm"] is None else sig(r["rms_settled_mm"])
        lines.append(f"| {name} | {rms} | {sig(r['max_abs_z1_mm'])} | "
                     f"{sig(r['max_abs_u_V'])} | {r['event'] or '–'} |")
    held = ", ".join(record.claims["claims_held"]) or "none"
    lines.append("")
    lines.append(f"Claims held (seed {seed}, {record.settings['verify_duration_s']:g} s): "
                 f"{held}.")
    return "\n".join(lines)


def doc_tables(record: RetuneResult, name: str) -> dict[str, str]:
    """The record's tables by block name (``search-top:NAME``, ``search-verified:NAME``,
    ``search-claims:NAME``)."""
    return {f"search-top:{name}": top_table(record),
            f"search-verified:{name}": verified_table(record),
            f"search-claims:{name}": claims_table(record)}
