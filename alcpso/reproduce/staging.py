"""The output folder of ``alcpso reproduce``: its check, the manifest of what earlier runs wrote there,
the staging folder a run writes into, and the move of its files into place."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path, PurePosixPath

from ..base import resources
from ..base.errors import InputError
from ..base.outputs import check_folder, not_a_folder

MANIFEST = ".alcpso-reproduce.json"   # what earlier runs wrote into the output folder (relative paths)
STAGING_PREFIX = ".staging-"
PID = ".pid"                           # in a staging folder: the process that made it


def check_out(out: str | Path, name: str = "out") -> Path:
    """The output folder, created if missing; refused where it would mix with the package's sources.

    ``name`` is what the messages call it (``alcpso reproduce`` passes ``--out``).
    """
    text = os.fspath(out)
    if not text.strip():
        raise InputError(f"{name}: the output folder is empty")
    out = Path(text)
    real = Path(os.path.realpath(out))
    for part, source in (("package", resources.path()), ("notebooks", resources.notebooks()),
                         ("data", resources.data())):
        source = Path(os.path.realpath(source))
        if real == source or source in real.parents:
            raise InputError(f"{name} {out}: is inside the {part} sources ({source}); choose a folder of "
                             "your own, such as reports")
    if os.path.realpath(real / "notebooks") == os.path.realpath(resources.notebooks()):
        raise InputError(f"{name} {out}: its notebooks/ folder holds the source notebooks; "
                         "choose another folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise not_a_folder(name, out) from None
    except OSError as e:
        raise InputError(f"{name} {out}: cannot create the folder ({e.strerror})") from None
    check_folder(out, name)
    return out


def _read_manifest(out: Path, name: str = "out") -> dict[str, list[str]]:
    from ..base.folders import own_file
    from ..base.inputs import read_bytes

    path = own_file(out, MANIFEST, name, "alcpso reproduce")     # a symlink or hard link: refused
    if not path.exists():
        return {"files": [], "failed": []}
    try:
        data = json.loads(read_bytes(path, "manifest", 1 << 24).decode("utf-8"))
        owned = {"files": [str(f) for f in data["files"]], "failed": [str(f) for f in data.get("failed", [])]}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise InputError(f"{name} {out}: its manifest {MANIFEST} is unreadable; move it away (the files it "
                         "listed are then left alone) or choose another folder") from None
    for rel in owned["files"] + owned["failed"]:
        if not _inside(rel):
            raise InputError(f"{name} {out}: its manifest {MANIFEST} lists {rel!r}, which is not a file inside "
                             "the folder; move the manifest away (the files it listed are then left alone)")
    return owned


def _inside(rel: str) -> bool:
    """``rel`` names a file below the output folder: relative, in normal form, no ``..``, no manifest."""
    pure = PurePosixPath(rel)
    return (bool(rel) and not pure.is_absolute() and str(pure) == rel and ".." not in pure.parts
            and "\0" not in rel and rel != MANIFEST)


def _write_manifest(out: Path, owned: dict[str, list[str]]) -> None:
    from ..base.folders import own_file
    from ..base.outputs import write_text

    path = own_file(out, MANIFEST, "manifest", "alcpso reproduce")       # never written through a link
    write_text(path, json.dumps({"written_by": "alcpso reproduce", "files": sorted(owned["files"]),
                                 "failed": sorted(owned["failed"])}, indent=1) + "\n")


def _ours(out: Path, rel: str, owned: dict[str, list[str]]) -> bool:
    """A file is ours when an earlier run wrote it and it is still a plain file (not since replaced
    by a symlink or something else)."""
    if not _inside(rel) or any((out / parent).is_symlink() for parent in Path(rel).parents[:-1]):
        return False                     # a folder on the way replaced by a link would lead outside
    try:
        st = os.lstat(out / rel)
    except FileNotFoundError:
        return False
    return stat.S_ISREG(st.st_mode) and (rel in owned["files"] or rel in owned["failed"])


def _check_free(out: Path, rel: str, owned: dict[str, list[str]], name: str = "out") -> None:
    """``rel`` may be written: nothing is there, or what is there is ours; its folders are folders."""
    path = out / rel
    for parent in reversed(Path(rel).parents[:-1]):
        p = out / parent
        if p.is_symlink() or (p.exists() and not p.is_dir()):
            raise InputError(f"{name} {out}: {parent} is in the way (not a folder this command made); "
                             "move it away or choose another folder")
    if (path.exists() or path.is_symlink()) and not _ours(out, rel, owned):
        raise InputError(f"{name} {out}: {rel} is not a file that alcpso reproduce wrote; move it away or "
                         "choose another folder (a run never replaces a file it did not write)")


def _files(folder: Path) -> list[str]:
    return sorted(rel for p in folder.rglob("*") if p.is_file() and (rel := str(p.relative_to(folder))) != PID)


@contextlib.contextmanager
def _staging(out: Path) -> Iterator[Path]:
    """A fresh staging folder in ``out``, removed on the way out, also on SIGTERM, SIGHUP and Ctrl-C."""
    staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out)).resolve()   # the kernels run elsewhere
    (staging / PID).write_text(str(os.getpid()))
    previous = {}

    def stop(signum, frame):
        raise SystemExit(128 + signum)

    for sig in (signal.SIGTERM, signal.SIGHUP):
        with contextlib.suppress(ValueError):           # not in the main thread: leave the handlers
            previous[sig] = signal.signal(sig, stop)
    try:
        yield staging
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _remove_stale_staging(out: Path) -> None:
    """Staging folders of runs that were killed (their process is gone)."""
    for folder in out.glob(f"{STAGING_PREFIX}*"):
        try:
            pid = int((folder / PID).read_text())
        except (OSError, ValueError):
            continue                                      # not one of ours, or still being made
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(folder, ignore_errors=True)
        except PermissionError:
            pass


def _copy(src: Path, dst: Path) -> None:
    if src.is_file() and not src.is_symlink():
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)


def _swap(staging: Path, out: Path, owned: dict[str, list[str]], name: str = "out", prune: bool = True) -> None:
    """Move the staged files into ``out``, replacing only files of earlier runs; then (``prune``) drop the
    earlier files that this run did not write again, and an earlier failure's copy. A run in which a
    notebook failed does not prune: the failed notebooks' earlier reports, and their ``failed/``, stay."""
    new = _files(staging)
    for rel in new:
        _check_free(out, rel, owned, name)           # nothing has moved yet: a refusal loses nothing
    old = Path(tempfile.mkdtemp(prefix=".old-", dir=out))
    try:
        for rel in new:
            (out / rel).parent.mkdir(parents=True, exist_ok=True)
            if _ours(out, rel, owned):
                (old / rel).parent.mkdir(parents=True, exist_ok=True)
                os.replace(out / rel, old / rel)
            os.replace(staging / rel, out / rel)
        stale = [rel for rel in owned["files"] + owned["failed"] if rel not in new and _ours(out, rel, owned)]
        stale = stale if prune else []
        for rel in stale:
            (out / rel).unlink()
            _prune(out, (out / rel).parent)
        # merged, not replaced: a file that the manifest lists now (read again, under the lock) and that
        # this run neither wrote nor removed stays listed, so it stays ours
        now = _read_manifest(out, name)
        kept = [rel for rel in now["files"] if rel not in new and rel not in stale and _ours(out, rel, now)]
        failed = [] if prune else [rel for rel in now["failed"] if rel not in new and _ours(out, rel, now)]
        _write_manifest(out, {"files": new + kept, "failed": failed})
    finally:
        shutil.rmtree(old, ignore_errors=True)


def _prune(out: Path, folder: Path) -> None:
    """Remove folders left empty by removing our files, up to ``out`` (a non-empty one stays)."""
    while folder != out and out in folder.parents:
        try:
            folder.rmdir()
        except OSError:
            return
        folder = folder.parent


def _keep_failed(staging: Path, out: Path, owned: dict[str, list[str]]) -> Path:
    """The failed run's files go to ``out/failed/`` (replacing an earlier failure's, nothing else)."""
    kept = out / "failed"
    for rel in owned["failed"]:
        if _ours(out, rel, owned):
            (out / rel).unlink()
            _prune(out, (out / rel).parent)
    failed = []
    for rel in _files(staging):
        dest = f"failed/{rel}"
        try:
            _check_free(out, dest, owned)
        except InputError:
            continue                                  # a user's file there: keep it, skip ours
        (out / dest).parent.mkdir(parents=True, exist_ok=True)
        os.replace(staging / rel, out / dest)
        failed.append(dest)
    _write_manifest(out, {"files": owned["files"], "failed": failed})
    return kept

