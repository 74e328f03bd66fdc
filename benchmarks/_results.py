"""The one writer and reader of ``benchmarks/RESULTS.md``: each benchmark's ``--write``
replaces its own section (from its ``## `` heading to the next one) in place, or appends
it; the tests that pin documented figures read a section and its table rows back."""

from __future__ import annotations

from pathlib import Path

#: The file every benchmark writes its section into.
RESULTS = Path(__file__).resolve().parent / "RESULTS.md"


def write_section(heading: str, text: str, path: Path = RESULTS) -> Path:
    """Put ``text`` (which starts with ``heading``, a ``## `` line) in ``path`` in place of
    the section that starts with ``heading``, or at the end when there is none."""
    if not text.startswith(heading):
        raise ValueError(f"the section must start with its heading {heading!r}")
    doc = path.read_text() if path.exists() else "# Benchmark results\n"
    section = text.rstrip("\n") + "\n"
    if heading in doc:
        start = doc.index(heading)
        nxt = doc.find("\n## ", start + len(heading))
        rest = doc[nxt + 1:] if nxt >= 0 else ""
        doc = doc[:start] + section + ("\n" + rest if rest else "")
    else:
        doc = doc.rstrip("\n") + "\n\n" + section
    path.write_text(doc)
    return path


def read_section(title: str, path: Path = RESULTS) -> str:
    """The section of ``path`` whose heading is ``## TITLE...``, up to the next ``## ``."""
    text = path.read_text()
    start = text.index(f"## {title}")
    end = text.find("\n## ", start + 3)
    return text[start:end if end > 0 else None]


def table_row(section: str, first_cell: str) -> list[str]:
    """The cells of the Markdown table row of ``section`` whose first cell is
    ``first_cell``; AssertionError when there is none."""
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells and cells[0] == first_cell:
            return cells
    raise AssertionError(f"no row {first_cell!r}")
