"""The one memory check: a user's count, or a solver's estimate, against the memory at hand before any
work is spent on it."""

from __future__ import annotations

import os

from .errors import InputError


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


def check_bytes(need: float, what: str) -> None:
    """Refuse, before any work, what would need more than half the memory at hand (InputError: ``what``
    names it); the other half is left to the rest of the run and to the machine."""
    have = available_memory() // 2
    if need > have:
        raise InputError(f"{what} would need about {need / 2**30:.3g} GiB of memory, more than the "
                         f"{have / 2**30:.3g} GiB at hand")


def check_count(count: int, name: str, bytes_each: int, cap: int, what: str = "items") -> int:
    """``count`` if at most ``cap`` and its ``bytes_each`` bytes apiece fit (``check_bytes``).

    Raises InputError naming ``name`` before any work (or allocation) is spent on a count that
    would exhaust the machine.
    """
    if count > cap:
        raise InputError(f"{name}: {count} {what} is more than the {cap} allowed")
    check_bytes(count * bytes_each, f"{name}: {count} {what}")
    return count
