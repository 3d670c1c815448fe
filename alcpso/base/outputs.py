"""Writing outputs whole, and only where a user meant them to go.

Every output is written to a temporary file first and put in place only when it is complete, so an
interrupted run never leaves half a file and never destroys the previous one. Where the target is
not a plain file of its own, renaming over it would change what the user had, so it is written
through instead: a symlink is followed (the link stays a link), a hard-linked file is rewritten in
place (its other names see the new content), a device or FIFO (``/dev/stdout``) is opened and
written, and ``-`` means standard output. An existing file keeps its mode.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import stat
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError

STDOUT = "-"


@dataclass(frozen=True)
class Target:
    """Where an output's bytes go, decided before the work starts (see ``target``)."""

    path: Path | None        # None: standard output
    in_place: bool = False   # written through (device, FIFO, hard link) instead of renamed over
    mode: int | None = None  # an existing file's permission bits, kept
    what: str = field(default="output", compare=False)   # the option it came from, for messages


def not_a_folder(what: str, folder: str | os.PathLike) -> InputError:
    """The error for an output folder that cannot be one: it is a file, or a part of its path is."""
    folder = Path(folder)
    blocker = next((p for p in (folder, *folder.parents) if p.exists() and not p.is_dir()), None)
    if blocker is None or blocker == folder:
        return InputError(f"{what} {folder}: exists and is not a folder")
    return InputError(f"{what} {folder}: {blocker} is not a folder")


def target(path: str | os.PathLike, what: str = "output") -> Target:
    """Check that ``path`` can be written and say how, before any work is spent on its content.

    Raises InputError naming ``what`` (the option, e.g. ``--csv``) when the path is empty, is a
    folder, lies under something that is not a folder, or is in a place that cannot be written.
    """
    text = os.fspath(path)
    if text == STDOUT:
        return Target(None, what=what)
    if not text.strip():
        raise InputError(f"{what}: the output path is empty")
    try:
        st = os.stat(text)                       # follows symlinks
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        raise not_a_folder(what, text) from None
    except OSError as e:
        raise InputError(f"{what} {text}: cannot be written ({e.strerror})") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise InputError(f"{what} {text}: is a folder; give a file name")
    if st is not None and not stat.S_ISREG(st.st_mode):          # a device or FIFO: write through it
        if not os.access(text, os.W_OK):
            raise InputError(f"{what} {text}: cannot be written (permission denied)")
        return Target(Path(text), in_place=True, what=what)
    real = Path(os.path.realpath(text))
    if st is not None:
        if not os.access(real, os.W_OK):
            raise InputError(f"{what} {text}: the file is read-only")
        check_folder(real.parent, what, text)
        return Target(real, in_place=st.st_nlink > 1, mode=stat.S_IMODE(st.st_mode), what=what)
    if os.path.islink(text) and not real.parent.is_dir():
        raise InputError(f"{what} {text}: is a symlink to {real}, whose folder does not exist; fix the link "
                         "or give another path (folders are not made along a link's target)")
    folder = real.parent
    while not folder.exists():                 # the folders that writing will create
        if folder.is_symlink():
            raise InputError(f"{what} {text}: {folder} is a broken symlink")
        folder = folder.parent
    if not folder.is_dir():
        raise InputError(f"{what} {text}: {folder} is a file, not a folder")
    check_folder(folder, what, text)
    return Target(real, what=what)


def check_folder(folder: Path, what: str, text: str | None = None) -> None:
    """Raise InputError unless a file can be made in ``folder``. Permission bits do not tell (root
    writes anywhere but on a read-only file system), so this makes one and removes it."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".alcpso-probe-", dir=folder)
    except OSError as e:
        raise InputError(f"{what} {text or folder}: cannot write in {folder} ({e.strerror})") from None
    os.close(fd)
    os.unlink(probe)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike | Target, what: str = "output") -> Iterator[Path]:
    """Yield a temporary path to write the whole output to; on success it goes to the target.

    A plain file is replaced by an atomic rename (keeping its mode); a symlink's target, a
    hard-linked file, a device and standard output are written through (see the module's note).
    On an error the temporary file vanishes and the target is untouched.
    """
    t = path if isinstance(path, Target) else target(path, what)
    renamed = t.path is not None and not t.in_place
    folder = t.path.parent if renamed else None
    if folder is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InputError(f"{what} {t.path}: cannot create {folder} ({e.strerror})") from None
    what = t.what if isinstance(path, Target) else what
    fd, tmp = tempfile.mkstemp(prefix=f".{t.path.name if t.path else 'stdout'}.", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        try:
            yield Path(tmp)
        except OSError as e:
            if e.errno in _FULL:         # the temporary file could not be written whole: say which output
                raise InputError(f"{what} {t.path or STDOUT}: cannot be written ({e.strerror})") from None
            raise
        try:
            if t.path is None:
                with open(tmp, "rb") as src:
                    sys.stdout.flush()
                    shutil.copyfileobj(src, sys.stdout.buffer)
                    sys.stdout.buffer.flush()
            elif t.in_place:
                with open(tmp, "rb") as src, open(t.path, "wb") as dst:
                    shutil.copyfileobj(src, dst)
            else:
                os.chmod(tmp, t.mode if t.mode is not None else 0o666 & ~current_umask())
                os.replace(tmp, t.path)
        except BrokenPipeError:
            raise
        except OSError as e:
            raise InputError(f"{what} {t.path or STDOUT}: cannot be written ({e.strerror})") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


_FULL = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO}   # a write that failed for room


def current_umask() -> int:
    """The process's umask (read without changing it for longer than a call)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path: str | os.PathLike | Target, text: str) -> Path | None:
    """Write ``text`` (UTF-8) whole to ``path``, as ``atomic_path`` writes any output; the file written,
    or None for standard output."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    where = path.path if isinstance(path, Target) else path
    return None if where is None or os.fspath(where) == STDOUT else Path(where)
