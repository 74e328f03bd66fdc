"""The hand-written headline of the comparison (docs/comparison.md's opening answer and
the README's paragraph) quotes the recorded results.

Each number is computed here from the records (docs/figures/comparison/*/metrics.json,
docs/comparison/heldout-*.json) and looked up in the prose, formatted as the prose
formats it: lengths in µm to 3 significant digits, "N times lower" to 2, shares of runs
in whole percent. The winners are the records' lowest means. A change of the records
that moves a quoted number, a winner or the count of runs reaching kb, or an edit of the
prose that misquotes them, fails here.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hydroknee.fmt import sig

ROOT = Path(__file__).resolve().parents[2]
PLANTS = ("retuned", "physical-2026a")

#: How the prose names each controller.
NAMES = {"pid": "PID", "ladrc": "LADRC", "smc": "sliding mode", "sf": "`sf`",
         "of": "`of`", "sf-noblf": "`sf-noblf`", "sf-dbi": "`sf-dbi`"}
#: The entries that are no fair-tuned controller (a plant preset's gains).
PRESET_GAINS = ("sf@retuned", "sf@physical-2026a", "sf-dbi@physical-2026a")


def _flat(text: str) -> str:
    """``text`` with every run of whitespace one space (the prose wraps its lines)."""
    return " ".join(text.split())


def _between(text: str, start: str, end: str) -> str:
    i = text.index(start)
    return _flat(text[i:text.index(end, i)])


def um(metres: float) -> str:
    """A length as the prose prints it: µm, 3 significant digits."""
    return sig(metres * 1e6, 3)


def times(ratio: float) -> str:
    """A factor as the prose prints it ("14 times lower"): 2 significant digits."""
    return sig(ratio, 2)


def percent(share: float) -> str:
    return f"{100.0 * share:.0f} %"


def _nominal(plant: str) -> dict[str, dict]:
    d = json.loads((ROOT / "docs" / "figures" / "comparison" / plant
                    / "metrics.json").read_text())
    return {r["controller"]: r for r in d["table"]}


def _heldout(plant: str) -> dict:
    return json.loads((ROOT / "docs" / "comparison" / f"heldout-{plant}.json").read_text())


def _rows(plant: str) -> dict[str, dict]:
    return {r["controller"]: r for r in _heldout(plant)["rows"]}


def _ranked(rows: dict[str, dict], key: str) -> list[str]:
    """The fair-tuned controllers, lowest ``key`` first."""
    return sorted((c for c in rows if c not in PRESET_GAINS), key=lambda c: rows[c][key])


@pytest.fixture(scope="module")
def answer() -> dict[str, str]:
    """The opening answer's bullets of docs/comparison.md, by their bold lead."""
    page = (ROOT / "docs" / "comparison.md").read_text()
    block = page[page.index("**The answer"):page.index("## The controllers")]
    bullets = {}
    for item in block.split("\n- ")[1:]:
        if not item.startswith("**"):
            continue
        lead = item.split("**")[1]
        bullets[lead] = _flat(item)
    bullets["head"] = _flat(block.split("\n- ")[0])
    return bullets


@pytest.fixture(scope="module")
def readme() -> str:
    text = (ROOT / "README.md").read_text()
    return _between(text, "### Against the controllers engineers already use",
                    "<!-- hydroknee:comparison:comparison-summary -->")


def test_the_answer_says_the_paper_law_loses_where_the_records_say_it_does(answer, readme):
    """The headline's "a standard controller has a lower error" holds only if on the paper's
    model and the physical-2026a plant, nominal and held-out, the lowest mean is a standard
    controller's; its "the paper's law has the lowest error" on the physical plant only if
    there the lowest is one of the paper's laws, both ways."""
    for plant in PLANTS:
        assert _ranked(_nominal(plant), "rms_z1_settled_mean")[0] in ("pid", "ladrc", "smc")
        assert _ranked(_rows(plant), "rms_mean")[0] in ("pid", "ladrc", "smc")
    assert _ranked(_nominal("physical"), "rms_z1_settled_mean")[0] in ("sf", "sf-dbi")
    assert _ranked(_rows("physical"), "rms_mean")[0] in ("sf", "sf-dbi")
    assert answer["head"].startswith("**The answer depends on the plant. On the sized "
                                     "exoskeleton plant (`physical`, the hardware default) "
                                     "the paper's law has the lowest error**")
    assert ("**On the paper's model and on the `physical-2026a` plant a standard controller "
            "has a lower settled error than the paper's law**") in answer["head"]
    assert "**The paper's law loses on the paper's model and on the physical-2026a plant.**" \
        in readme
    assert "**On the sized exoskeleton plant (`physical`: 1 % air, one sample of delay) the " \
        "paper's law wins**" in readme


def test_exo_plant_bullet_and_readme_quote_the_records(answer, readme):
    """The physical plant's numbers in the opening answer and the README, from the records:
    ``sf`` against the best standard controller (the PID), nominal and held-out."""
    nom, mc = _nominal("physical"), _rows("physical")
    standard = [c for c in _ranked(nom, "rms_z1_settled_mean") if c in ("pid", "ladrc", "smc")]
    assert standard[0] == "pid"
    assert [c for c in _ranked(mc, "rms_mean") if c in ("pid", "ladrc", "smc")][0] == "pid"
    sf, pid, sfm, pidm = nom["sf"], nom["pid"], mc["sf"], mc["pid"]
    nominal = (f"{um(sf['rms_z1_settled_mean'])} µm settled RMS against "
               f"{um(pid['rms_z1_settled_mean'])} µm for the PID, "
               f"{times(pid['rms_z1_settled_mean'] / sf['rms_z1_settled_mean'])} times lower")
    uncertain = (f"{um(sfm['rms_mean'])} against {um(pidm['rms_mean'])} µm, "
                 f"{times(pidm['rms_mean'] / sfm['rms_mean'])} times lower on the means")
    paired = (f"the PID's paired ratio to `sf` {sig(pidm['ratio'])} "
              f"[{sig(pidm['ratio_low'])}, {sig(pidm['ratio_high'])}]")
    assert pidm["lower_than_first"] == 0.0 and pidm["paired_runs"] == pidm["runs"]
    bullet = answer["Sized exoskeleton plant (`physical`):"]
    for quote in (nominal, uncertain, paired, f"better in every one of the {sfm['runs']} runs",
                  f"up to {sig(sf['max_abs_u'])} V (the PID {sig(pid['max_abs_u'])} V)",
                  f"clips it for {sig(sf['saturation_time'])} s per 10 s run on average "
                  f"(the PID {sig(pid['saturation_time'])} s)"):
        assert quote in bullet, quote
    # none reaches kb, stops or is in a limit cycle; no chamber cavitates
    assert all(r["events"] == 0 and r["p_violation"] == 0 and r["limit_cycle_runs"] == 0
               and r["cavitation_episodes_b"] == 0 and r["cavitation_episodes_s"] == 0
               for r in nom.values())
    assert all(r["violations"] == 0 and r["stopped"] == 0 for r in mc.values())
    for quote in (f"`sf` has {um(sf['rms_z1_settled_mean'])} against "
                  f"{um(pid['rms_z1_settled_mean'])} µm for the PID nominally, "
                  f"{times(pid['rms_z1_settled_mean'] / sf['rms_z1_settled_mean'])} times lower",
                  f"{um(sfm['rms_mean'])} against {um(pidm['rms_mean'])} µm under "
                  f"uncertainty, {times(pidm['rms_mean'] / sfm['rms_mean'])} times lower on "
                  "the means, better in every run"):
        assert quote in readme, quote


def test_physical_plant_bullet_and_readme_quote_the_records(answer, readme):
    nom, mc = _nominal("physical-2026a"), _rows("physical-2026a")
    win = _ranked(nom, "rms_z1_settled_mean")
    assert _ranked(mc, "rms_mean")[0] == win[0]          # the same winner both ways
    w, sf = nom[win[0]], nom["sf"]
    wm, sfm = mc[win[0]], mc["sf"]
    nominal = (f"{um(w['rms_z1_settled_mean'])} µm settled RMS against "
               f"{um(sf['rms_z1_settled_mean'])} µm for the fair-tuned `sf`, "
               f"{times(sf['rms_z1_settled_mean'] / w['rms_z1_settled_mean'])} times lower")
    uncertain = (f"{um(wm['rms_mean'])} against {um(sfm['rms_mean'])} µm, "
                 f"{times(sfm['rms_mean'] / wm['rms_mean'])} times lower")
    paired = (f"paired ratio {sig(wm['ratio'])} [{sig(wm['ratio_low'])}, "
              f"{sig(wm['ratio_high'])}]")
    assert wm["lower_than_first"] == 1.0 and wm["paired_runs"] == wm["runs"]
    bullet = answer["`physical-2026a` plant:"]
    assert f"the **{NAMES[win[0]]}**" in bullet
    for quote in (nominal, uncertain, paired, f"better in every one of the {wm['runs']} runs"):
        assert quote in bullet, quote
    # the next two, nominally (in the order of their means) and under uncertainty
    second, third = win[1], win[2]
    assert (f"{NAMES[second]} and the {NAMES[third]} follow, level nominally "
            f"({um(nom[second]['rms_z1_settled_mean'])} and "
            f"{um(nom[third]['rms_z1_settled_mean'])} µm)") in bullet
    m2, m3 = _ranked(mc, "rms_mean")[1:3]
    assert (f"(the {NAMES[m2]} {um(mc[m2]['rms_mean'])} µm, the {NAMES[m3]} "
            f"{um(mc[m3]['rms_mean'])} µm, their intervals overlapping)") in bullet
    assert mc[m2]["rms_high"] > mc[m3]["rms_low"]        # they do overlap

    assert f"**On the physical-2026a plant the {NAMES[win[0]]} wins**" in readme
    for quote in (f"{um(w['rms_z1_settled_mean'])} against {um(sf['rms_z1_settled_mean'])} "
                  f"µm for `sf`, "
                  f"{times(sf['rms_z1_settled_mean'] / w['rms_z1_settled_mean'])} times lower",
                  f"{uncertain} on the means, better in every run"):
        assert quote in readme, quote


def test_retuned_nominal_bullet_and_readme_quote_the_records(answer, readme):
    nom = _nominal("retuned")
    win = _ranked(nom, "rms_z1_settled_mean")
    w, sf = (nom[c]["rms_z1_settled_mean"] for c in (win[0], "sf"))
    second, third = (nom[c]["rms_z1_settled_mean"] for c in win[1:3])
    factors = [times(sf / x) for x in sorted((second, third), reverse=True)]
    bullet = answer["Paper's model (`retuned`), nominal:"]
    assert (f"the **{NAMES[win[0]]}** wins, {um(w)} µm, {times(sf / w)} times below `sf` "
            f"({um(sf)} µm)") in bullet
    assert (f"the {NAMES[win[1]]} and the {NAMES[win[2]]} ({um(second)} and {um(third)} µm) "
            f"are {factors[0]}-{factors[1]} times below `sf`") in bullet
    assert f"**On the paper's model the {NAMES[win[0]]} wins**" in readme
    assert (f"nominally ({um(w)} against {um(sf)} µm, {times(sf / w)} times lower; the "
            f"{NAMES[win[1]]} and the {NAMES[win[2]]} {factors[0]}-{factors[1]} times)"
            ) in readme


def test_retuned_uncertainty_bullet_and_readme_quote_the_records(answer, readme):
    mc = _rows("retuned")
    win = _ranked(mc, "rms_mean")[0]
    w, sf, noblf = mc[win], mc["sf"], mc["sf-noblf"]
    bullet = answer["Paper's model under uncertainty:"]
    quotes = [
        f"**the {NAMES[win]} has the lowest mean error**, {um(w['rms_mean'])} µm "
        f"[{um(w['rms_low'])}, {um(w['rms_high'])}] against {um(sf['rms_mean'])} µm "
        f"[{um(sf['rms_low'])}, {um(sf['rms_high'])}] for `sf` "
        f"({times(sf['rms_mean'] / w['rms_mean'])} times lower; `sf-noblf` "
        f"{um(noblf['rms_mean'])} µm)",
        f"the lowest median ({um(w['rms_q50'])} against {um(sf['rms_q50'])} µm)",
        f"its paired ratio to `sf` is {sig(w['ratio'])} [{sig(w['ratio_low'])}, "
        f"{sig(w['ratio_high'])}]",
        f"better than `sf` in {percent(w['lower_than_first'])} of the {w['runs']} runs",
        f"the lower error in {percent(1.0 - w['lower_than_first'])}",
        f"The PID ({um(mc['pid']['rms_mean'])} µm), `sf-dbi` ({um(mc['sf-dbi']['rms_mean'])} "
        f"µm) and the sliding mode ({um(mc['smc']['rms_mean'])} µm) lose their nominal lead",
        f"`of` reaches `kb` in {percent(mc['of']['p_violation'])} of the runs",
    ]
    for quote in quotes:
        assert quote in bullet, quote
    assert min(r["rms_q50"] for r in mc.values()) == w["rms_q50"]   # "the lowest median"
    assert w["rms_high"] < sf["rms_low"]                              # "lower", not a tie
    above = [mc[c]["rms_mean"] / sf["rms_mean"] for c in ("pid", "sf-dbi", "smc")]
    assert (f"under uncertainty on the mean ({um(w['rms_mean'])} against "
            f"{um(sf['rms_mean'])} µm for `sf`, {times(sf['rms_mean'] / w['rms_mean'])} "
            f"times lower, better in {percent(w['lower_than_first'])} of the runs)") in readme
    assert (f"end {min(above):.0f}-{max(above):.0f} times above `sf` (means "
            f"{um(mc['pid']['rms_mean'])}, {um(mc['sf-dbi']['rms_mean'])} and "
            f"{um(mc['smc']['rms_mean'])} µm)") in readme


def test_only_of_reaches_kb_and_the_count_is_quoted(answer, readme):
    """At the plants' own sample rates: the nominal tables and the held-out Monte Carlo
    (the error-against-rate runs are another grid)."""
    reaching = {(plant, c): r["violations"] for plant in PLANTS
                for c, r in _rows(plant).items() if r["violations"]}
    for plant in PLANTS:
        assert all(r["p_violation"] == 0.0 for r in _nominal(plant).values())
    assert list(reaching) == [("retuned", "of")]
    of = _rows("retuned")["of"]
    quote = f"({of['violations']} of its {of['runs']} runs)"
    bullet = answer["The BLF changes little once the gains are fixed"]
    assert f"reaches `kb` except `of`'s under uncertainty {quote}" in bullet
    assert (f"only `of` reaches `kb` ({of['violations']} of its {of['runs']} uncertain runs "
            f"on the paper's model)") in readme


def test_the_barrier_and_deadband_factors_are_the_records(answer, readme):
    """"less than 1 %" with the same gains; sf-dbi's factors over sf."""
    changes = []
    for plant in PLANTS:
        rows = _nominal(f"blf-{plant}")
        sf_gains = rows[f"sf-noblf@{plant}-sf"]["ratio_to_first"]
        noblf_gains = (rows[f"sf@{plant}-sf-noblf"]["ratio_to_first"]
                       / rows["sf-noblf"]["ratio_to_first"])
        changes += [abs(sf_gains - 1.0), abs(noblf_gains - 1.0)]
    assert max(changes) < 0.01
    assert "less than 1 % with the same gains" in answer[
        "The BLF changes little once the gains are fixed"]
    assert "The BLF changes the error by less than 1 % once the gains are fixed" in readme
    dbi = answer["Much of the paper's nominal problem is the deadband"]
    retuned = _nominal("retuned")["sf-dbi"]["ratio_to_first"]
    physical = _nominal("physical-2026a")["sf-dbi@physical-2026a"]["ratio_to_first"]
    assert f"is {times(1.0 / retuned)} times better than `sf` on the nominal" in dbi
    assert f"it is {sig(1.0 / physical)} times better than `sf` nominally" in dbi


def _section(start: str, end: str) -> str:
    return _between((ROOT / "docs" / "comparison.md").read_text(), start, end)


def test_exo_sections_quote_the_records():
    """The physical plant's nominal, held-out and barrier paragraphs, number by number."""
    nom, mc = _nominal("physical"), _rows("physical")
    nominal = _section("### The `physical` plant (the sized leg plant", "#### Holding still")
    sf = nom["sf"]["rms_z1_settled_mean"]
    for quote in (
            f"**`sf` wins: {um(sf)} µm**, {times(nom['pid']['rms_z1_settled_mean'] / sf)} "
            f"times below the PID ({um(nom['pid']['rms_z1_settled_mean'])} µm) and "
            f"{times(nom['sf@physical']['rms_z1_settled_mean'] / sf)} times below `sf` with the "
            f"`physical` preset's own gains ({um(nom['sf@physical']['rms_z1_settled_mean'])} µm)",
            f"`sf-noblf` ({um(nom['sf-noblf']['rms_z1_settled_mean'])} µm)",
            *(f"({um(nom[c]['rms_z1_settled_mean'])} µm)" for c in ("of", "ladrc", "smc",
                                                                   "pid@physical")),
            f"an RMS command of {sig(nom['sf']['rms_u'])} V before the limit (the PID "
            f"{sig(nom['pid']['rms_u'])} V, the LADRC {sig(nom['ladrc']['rms_u'])} V), up to "
            f"{sig(nom['sf']['max_abs_u'])} V, clipped at ±10 V for "
            f"{sig(nom['sf']['saturation_time'])} s per 10 s run",
            f"{sig(min(r['supply_energy'] for r in nom.values()))}-"
            f"{sig(max(r['supply_energy'] for r in nom.values()))} J in 10 s",
            f"is {sig(100 * min(r['efficiency'] for r in nom.values()), 2)}-"
            f"{sig(100 * max(r['efficiency'] for r in nom.values()), 2)} %",
            f"chatter RMS at most "
            f"{sig(1e3 * max(r['chatter_velocity_rms'] for r in nom.values()))} mm/s"):
        assert quote in nominal, quote
    # "equal to `sf` to six digits"
    assert nom["sf-dbi"]["rms_z1_settled_mean"] == pytest.approx(sf, rel=1e-6)
    # the sample rates (first seed): the error at each rate per controller
    rates = {}
    for e in json.loads((ROOT / "docs" / "figures" / "comparison" / "physical"
                         / "metrics.json").read_text())["sample_rate"]:
        rates.setdefault(e["controller"], {})[round(1 / e["sample_period"])] = e["rms_z1_settled"]
    fast = [r[f] / r[1000] for r in rates.values() for f in (10000, 5000, 2000)]
    assert all(0.91 <= x <= 1.0 for x in fast)          # "lower ... by at most 9 %"
    slow = {c: r[500] / r[1000] for c, r in rates.items()}
    assert (f"`sf` loses a factor {times(slow['sf'])} ({sig(rates['sf'][1000] * 1e3)} to "
            f"{sig(rates['sf'][500] * 1e3)} mm), `sf-noblf` {times(slow['sf-noblf'])}, the "
            f"PID {times(slow['pid'])}, the sliding mode {times(slow['smc'])}, `of` "
            f"{times(slow['of'])} and the LADRC {times(slow['ladrc'])}") in nominal
    assert (f"({sig(rates['sf@physical'][1000] * 1e3)} to {sig(rates['sf@physical'][500] * 1e3)} mm)"
            in nominal)
    assert all(200 not in r for r in rates.values()) or all(
        r.get(200) is None for r in rates.values())

    heldout = _section("### The `physical` plant (3 s, 200 runs per controller)", "## Who wins")
    s = mc["sf"]
    for quote in (
            f"**`sf` wins: {um(s['rms_mean'])} µm** mean [{um(s['rms_low'])}, "
            f"{um(s['rms_high'])}] (median {um(s['rms_q50'])} µm), "
            f"{times(mc['pid']['rms_mean'] / s['rms_mean'])} times below the PID's mean "
            f"({um(mc['pid']['rms_mean'])} µm; the PID's paired ratio to `sf` "
            f"{sig(mc['pid']['ratio'])} [{sig(mc['pid']['ratio_low'])}, "
            f"{sig(mc['pid']['ratio_high'])}])",
            f"`sf-noblf` ({um(mc['sf-noblf']['rms_mean'])} µm, paired ratio "
            f"{sig(mc['sf-noblf']['ratio'])}, below `sf` in "
            f"{sig(100 * mc['sf-noblf']['lower_than_first'])} % of the runs)",
            f"`of` ({um(mc['of']['rms_mean'])} µm), `sf` with the preset's gains "
            f"({um(mc['sf@physical']['rms_mean'])} µm), the PID, the LADRC "
            f"({um(mc['ladrc']['rms_mean'])} µm) and the sliding mode "
            f"({sig(mc['smc']['rms_mean'] * 1e3)} mm, median {sig(mc['smc']['rms_q50'] * 1e3)} mm)",
            f"at most {sig(mc['sf']['max_u_settled'])} V for `sf`, "
            f"{sig(mc['pid']['max_u_settled'])} V for the PID, "
            f"{sig(mc['sf-noblf']['max_u_settled'])} V for `sf-noblf`",
            f"stays inside ({sig(mc['sf@physical']['max_u_settled'])} V)"):
        assert quote in heldout, quote
    assert all(mc[c]["lower_than_first"] == 0.0 for c in ("pid", "ladrc", "smc"))
    assert all(mc[c]["max_u_settled"] > 10.0 for c in mc if "@" not in c)
    assert mc["sf@physical"]["max_u_settled"] < 10.0
    order = sorted((c for c in mc if c not in ("sf", "sf-dbi")), key=lambda c: mc[c]["rms_mean"])
    assert order == ["sf-noblf", "of", "sf@physical", "pid", "ladrc", "smc"]
    assert mc["sf-dbi"]["rms_mean"] == pytest.approx(s["rms_mean"], rel=1e-3)

    blf = _d = json.loads((ROOT / "docs" / "figures" / "comparison" / "blf-physical"
                           / "metrics.json").read_text())
    rows = {r["controller"]: r for r in blf["table"]}
    r = rows["sf-noblf@physical-sf"]
    page = _flat((ROOT / "docs" / "comparison.md").read_text())
    assert (f"with `sf`'s gains removing it gives {um(r['rms_z1_settled_mean'])} µm both ways "
            f"(paired ratio {sig(r['ratio_to_first'])} [{sig(r['ratio_lo'])}, "
            f"{sig(r['ratio_hi'])}])") in page
    assert um(rows["sf"]["rms_z1_settled_mean"]) == um(r["rms_z1_settled_mean"])
    assert (f"is {sig(mc['sf-noblf']['ratio'])} times `sf`'s error "
            f"({um(mc['sf-noblf']['rms_mean'])} against {um(s['rms_mean'])} µm)") in page


def test_on_the_exo_plant_sf_dbi_searches_sfs_points():
    """The zero-lapped valve makes the deadband inverse a no-op: the two searches visit the
    same points, their costs equal within the relative 4e-14 the pages quote."""
    from hydroknee.search_records import read_record

    searches = read_record(ROOT / "data" / "search" / "fair-physical.jsonl")["searches"]
    a, b = searches["sf"]["rows"], searches["sf-dbi"]["rows"]
    assert len(a) == len(b) == 798 and all(x["gains"] == y["gains"] for x, y in zip(a, b))
    rel = max(abs(x["cost"] - y["cost"]) / abs(x["cost"]) for x, y in zip(a, b))
    assert 0.0 < rel < 5e-14
    for page in ("comparison.md", "search.md"):
        text = _flat((ROOT / "docs" / page).read_text())
        assert ("`sf-dbi`'s search visits `sf`'s points, evaluation for evaluation, their "
                "costs equal within a relative 4e-14.") in text, page


def test_the_exo_searches_wall_times_are_the_records():
    from hydroknee.search_records import read_record

    walls = [s["wall_s"] for s in read_record(
        ROOT / "data" / "search" / "fair-physical.jsonl")["searches"].values()]
    total = f"{sig(sum(walls) / 60.0, 2)} min"
    search = _flat((ROOT / "docs" / "search.md").read_text())
    assert (f"took {min(walls):.0f}-{max(walls):.0f} s each, {total} in all") in search
    exo = _flat((ROOT / "docs" / "exoskeleton.md").read_text())
    assert f"tuned all seven controllers on this plant in {total}" in exo
