"""Writing outputs whole, and only where a user meant them to go.

Every output is written to a temporary file first and put in place only when it is complete, so an
interrupted run never leaves half a file and never destroys the previous one. Where the target is
not a plain file of its own, renaming over it would change what the user had, so it is written
through instead: a symlink is followed (the link stays a link), a hard-linked file is rewritten in
place (its other names see the new content), a device or FIFO (``/dev/stdout``) is opened and
written, and ``-`` means standard output. An existing file keeps its mode.

A folder of outputs (``study``, ``pareto``, ``reproduce``) is different: it holds files of ours only,
renamed into place and never written through a link (``own_file``, ``check_ours`` and the ledger
``record_ours`` keeps), and one run writes it at a time (``folder_lock``). Inputs are read by
``read_bytes``: regular files only, with a size cap. ``check_count`` checks a user's count against a
cap and the memory at hand before any work.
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
        raise InputError(f"{what} {text}: a part of the path is a file, not a folder") from None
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
                os.chmod(tmp, t.mode if t.mode is not None else 0o666 & ~_umask())
                os.replace(tmp, t.path)
        except BrokenPipeError:
            raise
        except OSError as e:
            raise InputError(f"{what} {t.path or STDOUT}: cannot be written ({e.strerror})") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


_FULL = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO}   # a write that failed for room


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path: str | os.PathLike | Target, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path.path if isinstance(path, Target) else path)


# ---------------------------------------------------------------------------------------------
# inputs: regular files only, read with a cap; and one writer per output folder

MAX_INPUT_BYTES = 16 * 2**20     # an environment or URDF file larger than this is refused before it is read
LOCK = ".alcpso.lock"            # in an output folder: held (flock) by the run writing there


def read_bytes(path: str | os.PathLike, what: str = "input file", cap: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of an input file that is a regular file of at most ``cap`` bytes, else InputError.

    A device (``/dev/zero``) would be read until memory runs out and a FIFO would block until a
    writer comes, so anything but a regular file is refused before it is opened for reading (and
    again after, in case it was swapped meanwhile). ``what`` names the file in the messages.
    """
    text = os.fspath(path)
    try:
        st = os.stat(text)
    except FileNotFoundError:
        raise InputError(f"{what} not found: {text}") from None
    except NotADirectoryError:
        raise InputError(f"{what} not found: {text} (a part of the path is a file, not a folder)") from None
    except OSError as e:
        raise InputError(f"{what} cannot be read ({e.strerror}): {text}") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{what} is a directory: {text}")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{what} {text}: not a regular file (a device, FIFO or socket); give a file")
    if st.st_size > cap:
        raise InputError(f"{what} {text}: {st.st_size} bytes, more than the {cap} bytes an input file may have")
    try:
        fd = os.open(text, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except PermissionError:
        raise InputError(f"{what} cannot be read (permission denied): {text}") from None
    except OSError as e:
        raise InputError(f"{what} cannot be read ({e.strerror}): {text}") from None
    with os.fdopen(fd, "rb") as f:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise InputError(f"{what} {text}: not a regular file (a device, FIFO or socket); give a file")
        data = f.read(cap + 1)
    if len(data) > cap:
        raise InputError(f"{what} {text}: more than the {cap} bytes an input file may have")
    return data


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
        raise InputError(f"{what} {folder}: exists and is not a folder") from None
    if stat.S_ISLNK(st.st_mode):
        raise InputError(f"{what} {folder}: {name} is a symlink; {owner} writes only plain files of its own "
                         "there (move the link away or choose another folder)")
    if not stat.S_ISREG(st.st_mode) or st.st_nlink > 1:
        raise InputError(f"{what} {folder}: {name} is not a plain file of its own (a folder, device or hard "
                         "link); move it away or choose another folder")
    return path


def available_memory() -> int:
    """Bytes the machine can give now (Linux's MemAvailable; elsewhere the free physical pages)."""
    try:
        with open("/proc/meminfo", "rb") as f:
            for line in f.read(65536).splitlines():
                if line.startswith(b"MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return 2**63


def check_count(count: int, name: str, bytes_each: int, cap: int, what: str = "items") -> int:
    """``count`` if at most ``cap`` and its ``bytes_each`` bytes apiece fit in half the available memory.

    Raises InputError naming ``name`` before any work (or allocation) is spent on a count that
    would exhaust the machine.
    """
    if count > cap:
        raise InputError(f"{name}: {count} {what} is more than the {cap} allowed")
    need, have = count * bytes_each, available_memory() // 2
    if need > have:
        raise InputError(f"{name}: {count} {what} would need about {need / 2**30:.3g} GiB of memory, more than "
                         f"the {have / 2**30:.3g} GiB at hand")
    return count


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
