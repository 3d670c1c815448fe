"""Reading an input file: regular files only, with a size cap, so that a device or a FIFO given as a
task file neither exhausts memory nor blocks."""

from __future__ import annotations

import os
import stat

from .errors import InputError

MAX_INPUT_BYTES = 16 * 2**20     # an environment or URDF file larger than this is refused before it is read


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
