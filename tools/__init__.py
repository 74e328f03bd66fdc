"""The repository's developer tools: the documentation generators, the page rewriter,
the writer of the presets' compact records, and the command lines of the searches and the held-out Monte Carlo.

They are not part of the installed package: each runs from the repository's root as a
script, ``python tools/NAME.py ...`` (CONTRIBUTING.md lists them), and reads or writes
the repository's files (``docs/``, ``src/hydroknee/data/``).
"""
