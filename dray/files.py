"""Writing output files safely (shared by the commands that write them)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from dray.physics.errors import DrayUsageError


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Write through a temporary file in the same folder, then rename: no half-written output,
    and an existing file stays as it was when ``write`` fails."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise DrayUsageError(f"output folder does not exist: {folder}")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=folder)
    except OSError as exc:  # name the file the user asked for, not the temporary one
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    os.close(fd)
    try:
        write(Path(tmp))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the usual file mode
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def check_writable(path: Path, *, folder: bool = False) -> None:
    """Before any work: ``path`` can be written -- a file in an existing, writable folder, or
    (``folder``) an existing writable folder or one that can be made in a writable parent.
    The probe is a temporary file created and removed in the folder that will hold the output;
    a failure is the :class:`OSError` writing would give, naming ``path``."""
    path = Path(path)
    if folder and path.exists() and not path.is_dir():
        raise DrayUsageError(f"output folder {path} exists and is not a folder")
    if not folder and path.is_dir():
        raise DrayUsageError(f"output file {path} is a folder")
    where = path if folder and path.is_dir() else path.parent
    if folder:  # a new folder is made with its parents: the nearest existing one holds it
        while not where.is_dir() and where != where.parent:
            where = where.parent
    elif not where.is_dir():
        raise DrayUsageError(f"output folder does not exist: {where}")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".dray-probe.", dir=where)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    os.close(fd)
    Path(tmp).unlink(missing_ok=True)
