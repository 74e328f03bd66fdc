"""Write docs/parameter-vector.md, the table of the kernels' parameter vector ``p``, from
its one declaration: ``python tools/layout_docs.py`` (``--check``: exit 1 if the page
differs).

The shared slots are :data:`hydroknee.layout.KEYED` (a key's value as it is: the unit and
the meaning are the key's pydantic field's) and :data:`hydroknee.layout.DERIVED` (what
:func:`hydroknee.sim.packing.pack` computes there, with its unit); each law's own slots
are the names its module gives the positions from :data:`hydroknee.layout.LAW0` on, as
many as its declaration's :attr:`~hydroknee.control.declaration.Law.slots`.
``tests/test_layout.py`` checks the page was written from the current declarations.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

from tools._generated import generated_main
from tools._path import ROOT

#: The page this script writes.
TARGET = ROOT / "docs" / "parameter-vector.md"

_HEAD = """# The parameter vector

Written by `python tools/layout_docs.py` from `hydroknee.layout` and the laws'
declarations; do not edit it by hand.

The compiled kernels take one float64 vector `p`, built by `hydroknee.sim.packing.pack`
from a scenario. Its first {law0} slots are shared by every run (the plant, the linkage,
the reference, the disturbance, the sampler, the sensor, the valve, the open-loop input,
the controller's model of the plant, the leg); from `LAW0 = {law0}` on, {width} slots are
the running law's own. A table reference's spline, the human's torque spline and a
recorded open-loop command follow at `p[{n}:]`.

A slot either holds a scenario key's value as it is (the key's unit, range and meaning
are its field's: docs/scenarios.md) or a value `pack` derives from several keys, a code
of a key's choice, a flag, or where a table sits in `p`.

## Shared slots

| slot | name | holds | unit |
|---|---|---|---|
"""


def _names(module, lo: int, hi: int) -> dict[int, list[str]]:
    """Upper-case integer names of ``module`` with values in ``[lo, hi)``."""
    found: dict[int, list[str]] = {}
    for name, value in vars(module).items():
        if name.isupper() and type(value) is int and lo <= value < hi:
            found.setdefault(value, []).append(name)
    return found


def _shared_names() -> dict[int, str]:
    """The shared slots' names, in the order :func:`hydroknee.layout._take` numbers them:
    read from the layout's source, where each block is an assignment ``... = _take(n)``
    (other arrays' indices share the integers, so the values alone cannot tell)."""
    import ast

    from hydroknee import layout as L

    names: list[str] = []
    for node in ast.parse(Path(L.__file__).read_text()).body:
        if (isinstance(node, ast.Assign) and isinstance(node.value, ast.Call)
                and getattr(node.value.func, "id", None) == "_take"):
            target = node.targets[0]
            elts = target.elts if isinstance(target, ast.Tuple) else [target]
            names += [e.id for e in elts]
    return dict(enumerate(names))


def render() -> str:
    """The page's text from the current declarations."""
    from hydroknee import layout as L
    from hydroknee.control import registry
    from hydroknee.params import Config
    from hydroknee.scenario.keys import field_doc

    names = _shared_names()
    if sorted(names) != list(range(L.LAW0)):
        raise RuntimeError("hydroknee.layout: the _take blocks do not name slots 0 to LAW0 - 1")
    lines = [_HEAD.format(law0=L.LAW0, width=L.LAW_WIDTH, n=L.N_PARAMS).rstrip("\n")]
    for slot in range(L.LAW0):
        name = f"`{names[slot]}`"
        if slot in L.KEYED:
            key = L.KEYED[slot]
            section, field = key.split(".")
            record = type(getattr(Config(), section))
            _, unit = field_doc(record, field)
            lines.append(f"| {slot} | {name} | `{key}` | {unit or '-'} |")
        else:
            unit, what = L.DERIVED[slot]
            lines.append(f"| {slot} | {name} | {what} | {unit} |")
    lines += ["", "## Each law's own slots", "",
              f"From `LAW0 = {L.LAW0}`; only the running law's are filled "
              "(`hydroknee.control.declaration.Law.pack`).", "",
              "| law | slots | names, from LAW0 on |", "|---|---|---|"]
    for kind, law in sorted(registry.LAWS.items(), key=lambda kv: kv[1].code):
        module = importlib.import_module(law.module)
        own = _names(module, L.LAW0, L.LAW0 + law.slots)
        listed = ", ".join("/".join(f"`{n}`" for n in sorted(own[s])) if s in own else "?"
                           for s in range(L.LAW0, L.LAW0 + law.slots))
        lines.append(f"| {kind} (`{law.module}`) | {law.slots} | {listed or 'none'} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Write docs/parameter-vector.md from the layout's and the laws' declarations."""
    return generated_main(argv, prog="python tools/layout_docs.py", description=main.__doc__,
                          target=TARGET, render=render, source="the declarations'")


if __name__ == "__main__":
    raise SystemExit(main())
