"""Folders of outputs (``study``, ``pareto``, ``reproduce``): one writer at a time (``folder_lock``), and
files of ours only, renamed into place and never written through a link (``own_file``; ``check_ours``
with the ledger ``record_ours`` keeps of what alcpso wrote there)."""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Iterator
from pathlib import Path

from .errors import InputError
from .inputs import read_bytes
from .outputs import current_umask, not_a_folder, write_text

LOCK = ".alcpso.lock"            # in an output folder: held (flock) by the run writing there


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike, what: str = "out", command: str = "alcpso") -> Iterator[Path]:
    """Hold ``folder/.alcpso.lock`` for the block: a second writer into the folder refuses at once.

    Two runs writing one folder would each write the files from their own rows or list, and the last
    one to finish would silently drop the other's work; so the second is refused with one line naming
    the folder (InputError naming ``what``). The lock is the kernel's (``flock``), so a run killed
    outright releases it (its empty file stays until the next run); a run that ends removes the file,
    while it still holds it. The folder must exist.
    """
    import fcntl

    folder = Path(folder)
    path = folder / LOCK
    while True:
        try:
            st = os.lstat(path)
        except FileNotFoundError:
            st = None
        if st is not None and not stat.S_ISREG(st.st_mode):
            raise InputError(f"{what} {folder}: {LOCK} is not a plain file (a symlink?); move it away")
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0),
                         0o644)
        except OSError as e:
            raise InputError(f"{what} {folder}: cannot make the lock file {LOCK} ({e.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise InputError(f"{what} {folder}: another {command} run is writing into this folder (it holds "
                             f"{LOCK}); wait for it to finish or choose another folder") from None
        try:                          # the holder before us removes the file on its way out: lock the one there
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        yield folder
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)           # still held: a run that opened it meanwhile sees it gone and retries
        os.close(fd)                  # releases the lock


def own_file(folder: Path, name: str, what: str = "out", owner: str = "alcpso") -> Path:
    """``folder/name``, refused unless it is absent or a plain file of its own (not a symlink, not hard-linked).

    A folder output is replaced by renaming, never written through, so a symlink there (which would
    lead the write outside the folder) or a file with other names is refused (InputError naming ``what``).
    """
    path = Path(folder) / name
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return path
    except NotADirectoryError:
        raise not_a_folder(what, folder) from None
    if stat.S_ISLNK(st.st_mode):
        raise InputError(f"{what} {folder}: {name} is a symlink; {owner} writes only plain files of its own "
                         "there (move the link away or choose another folder)")
    if not stat.S_ISREG(st.st_mode) or st.st_nlink > 1:
        raise InputError(f"{what} {folder}: {name} is not a plain file of its own (a folder, device or hard "
                         "link); move it away or choose another folder")
    return path


OWNED = ".alcpso-owned.json"     # in an output folder: the files alcpso wrote there, with their SHA-256


def _digest(path: Path) -> str:
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _ledger(folder: Path) -> dict[str, str]:
    import json

    if not os.path.lexists(folder / OWNED):
        return {}
    try:
        data = json.loads(read_bytes(folder / OWNED, "ledger", 1 << 20))
        return {str(k): str(v) for k, v in data["files"].items()}
    except (InputError, ValueError, KeyError, TypeError, AttributeError):
        return {}                      # unreadable: nothing is known to be ours, so nothing is replaced


def check_ours(folder: str | os.PathLike, name: str, what: str = "out", command: str = "alcpso") -> Path:
    """``folder/name`` may be replaced: absent, or a plain file that ``command`` wrote and nobody changed.

    The folder's ledger (OWNED) holds the SHA-256 of every file written there by ``record_ours``; a file
    that is not listed, or whose bytes differ (a user's own, or one a user edited), is refused with an
    InputError naming ``what``, and so is a symlink or hard link (see ``own_file``).
    """
    folder = Path(folder)
    path = own_file(folder, name, what, command)
    if path.exists() and _ledger(folder).get(name) != _digest(path):
        raise InputError(f"{what} {folder}: {name} is not a file that {command} wrote (or it was edited since); "
                         "move it away or choose another folder (a run never replaces a file it did not write)")
    return path


def record_ours(folder: str | os.PathLike, name: str) -> None:
    """Add ``folder/name``, just written, to the folder's ledger, so that the next run may replace it."""
    import json

    folder = Path(folder)
    own_file(folder, OWNED, "ledger", "alcpso")        # never written through a symlink
    ledger = _ledger(folder)
    ledger[name] = _digest(folder / name)
    write_text(folder / OWNED, json.dumps({"written_by": "alcpso", "files": dict(sorted(ledger.items()))},
                                          indent=1) + "\n")


def write_ours(folder: str | os.PathLike, name: str, write, what: str = "out", command: str = "alcpso") -> Path:
    """Write ``folder/name`` whole with ``write(tmp_path)`` and put it in place only if it is still ours.

    The file is written to a temporary file in the folder; the check that the target is absent or a
    file ``command`` wrote (``check_ours``) runs again just before the rename, so a user's file or a
    symlink put there while the work ran is never replaced (InputError naming ``what``; the temporary
    file is removed). Then the ledger records it.
    """
    import tempfile

    folder = Path(folder)
    check_ours(folder, name, what, command)
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~current_umask())
        check_ours(folder, name, what, command)          # still ours, now: a file put there meanwhile stays
        os.replace(tmp, folder / name)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    record_ours(folder, name)
    return folder / name
