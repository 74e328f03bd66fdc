"""Writing results safely: staged directories and atomic files.

A result directory is assembled in a hidden staging directory beside it
(``.NAME.XXXXXXXX.partial``) and renamed into place only when every file is written; a
single file is written to a hidden ``.NAME.XXXX.part`` file and renamed. An interrupted
run (Ctrl-C, ``kill``) therefore never leaves a truncated file or directory under the
final name; ``kill -9`` can leave only the temporaries, whose names say they are
incomplete. An existing result directory is replaced only with ``force=True``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path


class OutputExistsError(FileExistsError):
    """The result directory exists and replacing it was not allowed (``force``)."""


class OutputPathError(ValueError):
    """A result path that would leave the chosen output directory."""


def check_writable(final: Path, force: bool) -> None:
    """Refuse, before any work is done, an existing ``final`` without ``force``, an
    existing ``final`` that is not a directory, and a place that cannot be written."""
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
    _check_parent(final)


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
    _check_parent(path)


def _check_parent(final: Path) -> None:
    parent = final.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputPathError(f"cannot create {final}: {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"cannot create {final}: no permission to write in {parent}")


@contextmanager
def staged_directory(final: str | os.PathLike, force: bool = False):
    """Yield a staging directory that becomes ``final`` when the block completes.

    On any exception (including ``KeyboardInterrupt``) the staging directory is
    removed and ``final`` is untouched.
    """
    final = Path(final)
    check_writable(final, force)
    final.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".partial",
                                  dir=final.parent))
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
    completes; on any exception the temporary file is removed and ``path`` untouched."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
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
