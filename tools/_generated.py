"""The command line of a tool that writes one generated file from the code
(``tools/dispatch.py``, ``tools/layout_docs.py``): write it, or with ``--check`` write
nothing and exit 1 when it differs."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path

from tools._path import ROOT


def generated_main(argv: Sequence[str] | None, *, prog: str, description: str,
                   target: Path, render: Callable[[], str], source: str) -> int:
    """Write ``target`` from ``render()``; ``--check``: exit 1 if it differs.

    Parameters
    ----------
    argv : sequence of str or None
        The command line (``None``: ``sys.argv[1:]``).
    prog, description : str
        The tool's name and its one-line description.
    target : Path
        The file written.
    render : callable
        ``render() -> str``: its text from the current code.
    source : str
        What it is written from, for ``--check``'s help (``"the registry's"``).
    """
    ap = argparse.ArgumentParser(prog=prog, description=description)
    ap.add_argument("--check", action="store_true",
                    help=f"write nothing; exit 1 if the file differs from {source}")
    args = ap.parse_args(argv)
    text = render()
    current = target.read_text() if target.exists() else ""
    name = target.relative_to(ROOT)
    if args.check:
        print(f"{name}: {'up to date' if current == text else 'differs'}")
        return 0 if current == text else 1
    if current != text:
        target.write_text(text)
    print(f"{name}: {'written' if current != text else 'up to date'}")
    return 0
