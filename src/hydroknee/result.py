"""An experiment's result, and the one function that writes it.

Every command that produces results (``simulate``, ``reproduce``, ``batch``, ``ladder``,
``compare``, ``bode``, ``reference show``, ``kinematics --out``, ``sweep report``)
describes what it found as an :class:`ExperimentResult`: its rows (tables and series),
its summary (``metrics.json``), its figures, its report (``report.md``), the scenario it
ran and what its provenance adds. :func:`write_result` writes any such result, and
nothing else in the package writes one:

- as a directory: assembled in a staging directory beside it and renamed into place
  when every file is written (:func:`hydroknee.outputs.staged_directory`); an existing
  directory is refused without ``force`` and, with it, replaced only once the new one
  is complete;
- or as a set of sibling files (``NAME.csv`` with ``NAME.metrics.json`` ...; the
  result's ``primary`` names the one moved into place last,
  :func:`hydroknee.outputs.staged_files`).

An exception or an interrupt while the result is written leaves nothing under the final
name and an old result untouched. The result's figures are drawn by the callables it
holds and saved here (:func:`save_figure`, deterministic bytes); ``scenario.toml`` and
``provenance.json`` come from :mod:`hydroknee.provenance`, the one provenance writer.

The content of a result is computed by its analysis before it is written: the functions
that build the report and the figures only format what the result holds.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

from . import provenance as prov
from .outputs import staged_directory, staged_files
from .scenario import PROVENANCE_FILE, SCENARIO_FILE, Scenario

#: What a file of a result holds: its text, its bytes, or a function writing it to a path.
Content = Union[str, bytes, Callable[[Path], Any]]

#: Resolution of the PNG figures [dots per inch].
DPI = 150


def save_figure(fig, out_dir: Path, stem: str, formats=("png", "pdf")) -> list[Path]:
    """Save ``fig`` as ``stem.<format>`` for each of ``formats`` in ``out_dir`` (which
    exists), with deterministic bytes (no creation date, no software version); close it.

    Returns
    -------
    list of Path
        The files written, in the order of ``formats``.
    """
    import matplotlib.pyplot as plt

    paths = []
    try:
        for ext in formats:
            path = Path(out_dir) / f"{stem}.{ext}"
            meta = {"CreationDate": None} if ext == "pdf" else {"Software": None}
            fig.savefig(path, dpi=DPI, metadata=meta)
            paths.append(path)
    finally:
        plt.close(fig)
    return paths


@dataclass(frozen=True)
class ExperimentResult:
    """What an experiment found, as it is written (:func:`write_result`).

    Attributes
    ----------
    command : str
        The command, as ``provenance.json`` records it (``simulate``, ``ladder``, ...).
    scenario : Scenario or None
        The scenario written as ``scenario.toml``, whose hash ``provenance.json``
        records; ``None`` only for a result without either (a batch's traces).
    controllers : tuple of str
        The controllers that ran.
    rows : mapping
        The tables and series, relative name to :data:`Content`, written in order.
    metrics : object, optional
        The summary, written as JSON to ``metrics_file`` (``None``: no summary).
    report : str, optional
        ``report.md``'s text (``None``: no report).
    figures : mapping
        Stem to a function drawing the figure (a matplotlib figure), saved in each of
        ``formats`` (:func:`save_figure`).
    formats : tuple of str
        The figures' formats.
    files : mapping
        Further files (the rungs' or the controllers' scenarios), as ``rows``.
    scenario_note : str
        A line for ``scenario.toml``'s header.
    scenario_text : str, optional
        ``scenario.toml``'s text when it is recorded already (a sweep store's record of
        its base scenario); default: written from ``scenario``
        (:func:`hydroknee.provenance.scenario_text`).
    provenance : mapping
        The fields the command adds to ``provenance.json`` (:func:`hydroknee.provenance.record`).
    repeat : str, optional
        How to repeat the result (provenance's default when ``None``).
    sort_keys : bool
        Write ``metrics_file`` with sorted keys.
    metrics_file, report_file, scenario_file, provenance_file : str
        The files' names.
    primary : str, optional
        ``None``: the result is a directory. Otherwise it is a set of sibling files in
        the directory given to :func:`write_result`, every name above a file name there,
        and ``primary`` is the one moved into place last (the time series, the table).
    """

    command: str
    scenario: Scenario | None
    controllers: tuple[str, ...] = ()
    rows: Mapping[str, Content] = field(default_factory=dict)
    metrics: Any = None
    report: str | None = None
    figures: Mapping[str, Callable[[], Any]] = field(default_factory=dict)
    formats: tuple[str, ...] = ("png", "pdf")
    files: Mapping[str, Content] = field(default_factory=dict)
    scenario_note: str = ""
    scenario_text: str | None = None
    provenance: Mapping[str, Any] = field(default_factory=dict)
    repeat: str | None = None
    sort_keys: bool = False
    metrics_file: str = "metrics.json"
    report_file: str = "report.md"
    scenario_file: str = SCENARIO_FILE
    provenance_file: str = PROVENANCE_FILE
    primary: str | None = None

    def figure_files(self) -> list[str]:
        """The figures' file names, in the order they are written."""
        return [f"{stem}.{ext}" for stem in self.figures for ext in self.formats]

    def names(self) -> list[str]:
        """Every file the result writes (relative names)."""
        out = [*self.rows, *self.files, *self.figure_files()]
        if self.metrics is not None:
            out.append(self.metrics_file)
        if self.report is not None:
            out.append(self.report_file)
        if self.scenario is not None:
            out += [self.scenario_file, self.provenance_file]
        return out


def _put(path: Path, content: Content) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)  # inside the staged output
    if isinstance(content, str):
        path.write_text(content)
    elif isinstance(content, bytes):
        path.write_bytes(content)
    else:
        content(path)


def metrics_text(metrics, sort_keys: bool = False) -> str:
    """JSON text of a result's summary, as every result writes it."""
    return json.dumps(metrics, indent=2, sort_keys=sort_keys) + "\n"


def _write_files(result: ExperimentResult, place: Callable[[str], Path],
                 directory: Path) -> None:
    """Write every file of ``result``; ``place(name)`` is where a file goes in the
    staging area, ``directory`` the staging directory the figures are saved in."""
    for name, content in (*result.rows.items(), *result.files.items()):
        _put(place(name), content)
    if result.metrics is not None:
        _put(place(result.metrics_file), metrics_text(result.metrics, result.sort_keys))
    if result.report is not None:
        _put(place(result.report_file), result.report)
    for stem, draw in result.figures.items():
        save_figure(draw(), directory, stem, result.formats)
    if result.scenario is not None:
        _put(place(result.scenario_file), result.scenario_text
             if result.scenario_text is not None
             else prov.scenario_text(result.scenario, result.scenario_note))
        extra = dict(result.provenance)
        record = prov.record(result.scenario, result.command, list(result.controllers),
                             scenario_file=result.scenario_file, repeat=result.repeat,
                             **extra)
        _put(place(result.provenance_file), prov.to_json(record))


def write_result(result: ExperimentResult, out: str | os.PathLike, *, force: bool = False,
                 root: str | os.PathLike | None = None, html: bool = False) -> Path:
    """Write ``result`` to ``out`` and commit it atomically.

    Parameters
    ----------
    result : ExperimentResult
        What to write.
    out : path
        The result directory; for a set of files (``result.primary``), the existing
        directory they go into.
    force : bool
        Replace an existing result (only once the new one is complete); without it an
        existing one is refused (:class:`~hydroknee.outputs.OutputExistsError`).
    root : path, optional
        As for :func:`hydroknee.outputs.staged_directory`: the directory the user named,
        ``out`` or an ancestor of it (a scenario's ``output.directory`` below ``--out``).
    html : bool
        Also write the interactive page ``report.html`` (:mod:`hydroknee.report_html`),
        built from the staged files once they are all written (a directory only).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    OutputExistsError, OutputPathError
        Before anything is written, when ``out`` may not be written.
    """
    out = Path(out)
    if result.primary is None:
        with staged_directory(out, force, root) as stage:
            _write_files(result, lambda name: stage / name, stage)
            if html:
                from .report_html import write_page

                write_page(stage)
        return out
    if html:
        raise ValueError("html: the page is written into a result directory, not beside "
                         "a set of files")
    names = result.names()
    if any(Path(n).name != n for n in names):
        raise ValueError(f"a set of files has no subdirectories: {names}")
    with staged_files({n: out / n for n in names}, result.primary, force) as stage:
        _write_files(result, stage.__getitem__, stage[result.primary].parent)
    return out


__all__ = ["Content", "DPI", "ExperimentResult", "metrics_text", "save_figure",
           "write_result"]
