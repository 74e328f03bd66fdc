"""Writing results safely: staged directories, sets of files and atomic files.

Every command that writes goes through this module:

- a result directory (:func:`staged_directory`) is assembled in a hidden staging
  directory beside it (``.NAME.XXXXXXXX.partial``) and renamed into place only when
  every file is written;
- a set of sibling files, such as ``NAME.csv`` with its ``NAME.metrics.json``,
  ``NAME.scenario.toml`` and ``NAME.provenance.json`` (:func:`staged_files`), is written
  into a hidden staging directory and moved into place with its primary file last, after
  an old primary file has been removed: whenever the primary file exists, the files
  beside it are the ones written with it;
- a single file (:func:`atomic_file`) is written to a hidden ``.NAME.XXXX.part`` file
  and renamed.

An interrupted run (Ctrl-C, ``kill``) therefore never leaves a truncated file or
directory under the final name; ``kill -9`` can leave only the temporaries, whose names
say they are incomplete (and, for a set of files, sidecars without their primary file).
An existing output is replaced only with ``force=True``, and the checks
(:func:`check_writable`, :func:`check_file_writable`) run before any work is done.

Only the output itself is created: the directory an output goes into must exist, so a
mistyped path (``--out /nonexistent/x.csv``) is refused, naming the missing directory,
instead of creating a tree of directories nobody asked for. A result directory may lie
inside the directory the user named (``--out DIR`` with a scenario's
``output.directory = "sub/run"``): ``root`` is then ``DIR``, the part of the path the user
chose; its parent must exist and the directories from ``root`` down to the result are
part of the output (created, and removed again if the output is not completed).
"""

from __future__ import annotations

import csv
import io
import math
import os
import shutil
import tempfile
from collections.abc import Mapping
from contextlib import contextmanager
from pathlib import Path


class OutputExistsError(FileExistsError):
    """The result directory exists and replacing it was not allowed (``force``)."""


class OutputPathError(ValueError):
    """A result path that would leave the chosen output directory."""


def check_writable(final: Path, force: bool, root: Path | None = None) -> None:
    """Refuse, before any work is done, an existing ``final`` without ``force``, an
    existing ``final`` that is not a directory, a directory to put it in that does not
    exist, and a place that cannot be written.

    Parameters
    ----------
    final : path
        The result directory.
    force : bool
        Allow replacing an existing ``final``.
    root : path, optional
        The outermost directory of the output, ``final`` itself or one of its ancestors
        (default ``final``): its parent must exist; the directories between ``root`` and
        ``final`` may be created.

    Raises
    ------
    OutputExistsError, OutputPathError
    """
    final = Path(final)
    if final.exists() or final.is_symlink():
        if not final.is_dir():
            raise OutputExistsError(
                f"{final} exists and is not a directory; a result directory is written "
                "there (choose another --out)")
        if not force:
            raise OutputExistsError(
                f"output directory {final} exists; choose another --out or pass --force "
                "to replace it")
    _check_parent(final, final if root is None else Path(root))


def check_file_writable(path: Path, force: bool) -> None:
    """Refuse, before any work is done, an existing file ``path`` without ``force``, a
    directory in its place, and a place that cannot be written."""
    path = Path(path)
    if path.is_dir():
        raise OutputExistsError(f"{path} is a directory; a file is written there "
                                "(choose another --out)")
    if (path.exists() or path.is_symlink()) and not force:
        raise OutputExistsError(f"{path} exists; choose another --out or pass --force to "
                                "replace it")
    _check_parent(path, path)


def _check_parent(final: Path, root: Path) -> None:
    """``root``'s parent exists and is a writable directory; every existing directory
    between it and ``final`` is a directory."""
    if root != final and root not in final.parents:
        raise ValueError(f"{root} is not {final} or one of its ancestors")
    outer = root.parent
    if not outer.exists():
        missing = outer
        while not missing.parent.exists():
            missing = missing.parent
        raise OutputPathError(
            f"cannot create {final}: the directory {outer} does not exist"
            + ("" if missing == outer else f" ({missing} does not exist)")
            + "; only the output itself is created: correct the path or create the "
            "directory first")
    parent = final.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputPathError(f"cannot create {final}: {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"cannot create {final}: no permission to write in {parent}")


def _make_parents(final: Path, root: Path) -> list[Path]:
    """Create the missing directories from ``root`` down to ``final``'s parent (never
    above ``root``); return those created, outermost first."""
    created = []
    for directory in reversed([final.parent, *final.parent.parents]):
        if directory != root and root not in directory.parents:
            continue  # above root: must exist (checked)
        if not directory.exists():
            directory.mkdir()
            created.append(directory)
    return created


def _remove_empty(created: list[Path]) -> None:
    for directory in reversed(created):
        try:
            directory.rmdir()
        except OSError:
            break


@contextmanager
def staged_directory(final: str | os.PathLike, force: bool = False,
                     root: str | os.PathLike | None = None):
    """Yield a staging directory that becomes ``final`` when the block completes.

    On any exception (including ``KeyboardInterrupt``) the staging directory is
    removed and ``final`` is untouched. ``root`` is as for :func:`check_writable`: the
    directories between it and ``final`` are created, and removed again if the block
    fails while they are still empty.
    """
    final = Path(final)
    root = final if root is None else Path(root)
    check_writable(final, force, root)
    created = _make_parents(final, root)
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".partial",
                                      dir=final.parent))
    except BaseException:
        _remove_empty(created)
        raise
    try:
        yield stage
        default_permissions(stage)
        if final.exists() or final.is_symlink():
            if not force:
                raise OutputExistsError(
                    f"output directory {final} appeared during the run; the results are "
                    f"kept in {stage}")
            old = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".old",
                                        dir=final.parent))
            os.replace(final, old / final.name)
            os.replace(stage, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(stage, final)
    except OutputExistsError:
        raise
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        _remove_empty(created)
        raise


@contextmanager
def staged_files(paths: Mapping[str, str | os.PathLike], primary: str, force: bool = False):
    """Yield staging paths for a set of sibling files that appear together.

    Parameters
    ----------
    paths : mapping
        ``{name: final path}``; every path in the same directory.
    primary : str
        The name of the file that marks the set as complete (the time series): it is
        moved into place last, and an existing one is removed before any other file of
        the set is replaced.
    force : bool
        Replace existing files; otherwise an existing file is refused (before the block
        runs, :class:`OutputExistsError`).

    Yields
    ------
    dict
        ``{name: staging path}``; write each file there.
    """
    final = {name: Path(p) for name, p in paths.items()}
    if primary not in final:
        raise ValueError(f"primary {primary!r} is not one of {', '.join(final)}")
    parents = {p.parent.resolve() for p in final.values()}
    if len(parents) != 1:
        raise ValueError("the files of a set must be in one directory")
    for path in final.values():
        check_file_writable(path, force)
    head = final[primary]
    stage = Path(tempfile.mkdtemp(prefix=f".{head.name}.", suffix=".partial",
                                  dir=head.parent))
    try:
        staged = {name: stage / p.name for name, p in final.items()}
        yield staged
        default_permissions(stage)
        if not force:
            for path in final.values():
                if path.exists() or path.is_symlink():
                    raise OutputExistsError(
                        f"{path} appeared during the run; the results are kept in {stage}")
        if head.exists() or head.is_symlink():
            os.unlink(head)  # first: no primary beside a half-replaced set
        for name, path in final.items():
            if name != primary:
                os.replace(staged[name], path)
        os.replace(staged[primary], head)
        shutil.rmtree(stage, ignore_errors=True)
    except OutputExistsError:
        raise
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def default_permissions(root: Path) -> None:
    """Give a staged tree the permissions of files created normally (temporary files
    and directories are created private)."""
    mask = _umask()
    for path in [root, *root.rglob("*")]:
        if path.is_symlink():
            continue
        os.chmod(path, (0o777 if path.is_dir() else 0o666) & ~mask)


@contextmanager
def atomic_file(path: str | os.PathLike, mode: str = "w"):
    """Yield a file object whose content appears at ``path`` only when the block
    completes; on any exception the temporary file is removed and ``path`` untouched.

    The directory of ``path`` must exist (:class:`OutputPathError` otherwise): only the
    file is created."""
    path = Path(path)
    if not path.parent.is_dir():
        _check_parent(path, path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, mode, newline="" if "b" not in mode else None) as fh:
            yield fh
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def csv_text(rows) -> str:
    """CSV text of ``rows`` (sequences, the first the header), ``\n`` line ends (a
    batch's table)."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def csv_table(rows, columns) -> str:
    """CSV text of ``rows`` (dicts) with the header ``columns``; ``None`` is an empty
    cell (the ``table.csv`` of ``ladder`` and ``compare``)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: "" if v is None else v for k, v in row.items()})
    return buf.getvalue()


def jsonable(obj):
    """``obj`` with what JSON cannot hold made plain: numpy scalars as Python numbers,
    non-finite floats as ``None``, tuples as lists, keys as strings."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    return obj
