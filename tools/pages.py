"""The one page writer of the documentation generators: the generated blocks of a page,
``<!-- hydroknee:NAME -->`` ... ``<!-- /hydroknee:NAME -->``, found and rewritten."""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable, Sequence
from pathlib import Path


_BLOCK = re.compile(r"(<!-- hydroknee:(?P<name>[\w:.-]+) -->\n)(?P<body>(?:.*?\n)??)"
                    r"(<!-- /hydroknee:(?P=name) -->)", re.S)


def doc_blocks(text: str) -> list[tuple[str, str]]:
    """``(name, body)`` of every generated block of a page, in order."""
    return [(m["name"], m["body"].removesuffix("\n")) for m in _BLOCK.finditer(text)]


def update_blocks(text: str, tables: dict[str, str], partial: bool = False) -> str:
    """``text`` with the body of every generated block replaced by its table; with
    ``partial``, a block without a table here is left as it is (it comes from another
    run)."""
    def repl(m):
        if m["name"] not in tables:
            if partial:
                return m.group(0)
            raise KeyError(f"no table named {m['name']!r}; known: {', '.join(tables)}")
        return m.group(1) + tables[m["name"]] + "\n" + m.group(4)
    return _BLOCK.sub(repl, text)


def rewrite_pages(pages, tables: dict[str, str], check: bool = False
                  ) -> tuple[list[str], list[Path]]:
    """Rewrite the generated blocks of ``pages`` that ``tables`` has (the others are left
    as they are; with ``check`` nothing is written): the one page writer of the
    documentation generators. Returns one line per page (its blocks, whether it was up to
    date, differs or was rewritten, and the blocks left alone) and the pages that
    differed."""
    lines, differ = [], []
    for page in pages:
        page = Path(page)
        text = page.read_text()
        names = [name for name, _ in doc_blocks(text) if name in tables]
        others = [name for name, _ in doc_blocks(text) if name not in tables]
        new = update_blocks(text, tables, partial=True)
        state = "up to date"
        if new != text:
            differ.append(page)
            state = "differs" if check else "rewritten"
            if not check:
                page.write_text(new)
        left = f"; left as they are: {', '.join(others)}" if others else ""
        lines.append(f"{page}: {len(names)} block(s) {', '.join(names) or '-'}: "
                     f"{state}{left}")
    return lines, differ


#: The repository's root: the records the documentation generators read
#: (``data/search``, ``docs/comparison``, ``docs/figures``) lie under it.
REPO_ROOT = Path(__file__).resolve().parents[1]


def pages_main(prog: str, description: str, tables: Callable[[], dict[str, str]],
               argv: Sequence[str] | None = None) -> int:
    """The command line of a documentation generator whose tables come from records in
    the repository: ``python tools/PROG.py PAGE...`` rewrites the blocks of ``tables()`` in the
    pages (:func:`rewrite_pages`) and prints a line per page."""
    ap = argparse.ArgumentParser(prog=prog, description=description)
    ap.add_argument("pages", type=Path, nargs="+")
    args = ap.parse_args(argv)
    lines, _ = rewrite_pages(args.pages, tables())
    print("\n".join(lines))
    return 0


__all__ = ["REPO_ROOT", "doc_blocks", "update_blocks", "rewrite_pages", "pages_main"]
