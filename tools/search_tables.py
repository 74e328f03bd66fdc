"""Rewrite the search blocks of documentation pages from a search record:
``python tools/search_tables.py data/search/retune_physical.jsonl docs/search.md``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):
    import _path  # noqa: F401  (run as a script: the repository's root on sys.path)

from hydroknee.paper.search.io import load_record
from hydroknee.paper.search.tables import doc_tables
from tools.pages import rewrite_pages


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite the search blocks of pages from a record:
    ``python tools/search_tables.py RECORD.jsonl PAGE...``."""
    ap = argparse.ArgumentParser(prog="python tools/search_tables.py",
                                 description=main.__doc__.splitlines()[0])
    ap.add_argument("record", type=Path)
    ap.add_argument("pages", type=Path, nargs="+")
    args = ap.parse_args(argv)
    try:
        record = load_record(args.record)
    except (OSError, ValueError) as e:  # the reader names the file and line
        ap.error(str(e))
    lines, _ = rewrite_pages(args.pages, doc_tables(record, args.record.stem))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
