"""Shared pieces of the benchmarks: progress lines, best-of-k timing, machine facts, Markdown tables.

Kept apart from the measurements so that every section times and reports the same way.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence

_T0 = time.perf_counter()


def log(msg: str) -> None:
    """A progress line on stderr (stdout stays free), stamped with the seconds since start."""
    print(f"[bench {time.perf_counter() - _T0:7.1f}s] {msg}", file=sys.stderr, flush=True)


def command_runs(args: Sequence[str], reps: int, cwd=None, timeout: float = 600.0) -> list[tuple[float, dict]]:
    """``alcpso ARGS --json`` in ``reps`` fresh processes, as a user's second run: Python's bytecode cache on
    (this machine sets PYTHONDONTWRITEBYTECODE, 0.1 s of compiling per run), and one first run left out,
    which fills it and the compiled casadi functions' cache. (wall s, the parsed JSON) per run; a failed
    run raises RuntimeError with its last stderr line."""
    alcpso = os.path.join(os.path.dirname(sys.executable), "alcpso")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    runs = []
    for k in range(reps + 1):
        t = time.perf_counter()
        out = subprocess.run([alcpso, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
        wall = time.perf_counter() - t
        if out.returncode != 0:
            raise RuntimeError((out.stderr.strip().splitlines() or ["no message"])[-1][:200])
        if k:
            runs.append((wall, json.loads(out.stdout)))
    return runs


@dataclasses.dataclass(frozen=True)
class Timing:
    """Seconds per call: best and median wall time over the repeats, and the best repeat's CPU time."""

    best: float
    median: float
    cpu: float


def best_of(fn: Callable[[], object], k: int = 5, min_repeat_s: float = 0.05) -> Timing:
    """Time fn with time.perf_counter over k repeats (and the process CPU time alongside).

    Each repeat calls fn often enough to last min_repeat_s, so the timer's resolution and one-off
    hiccups do not matter; the best repeat is the least disturbed by other load on the machine. The
    CPU time (time.process_time) is what other processes cannot take away: on a loaded machine it
    is the better guess of the idle machine's wall time, for single-threaded work.
    """
    fn()                                             # warm caches and allocator
    number = 1
    while True:
        t = time.perf_counter()
        for _ in range(number):
            fn()
        dt = time.perf_counter() - t
        if dt >= min_repeat_s or number >= 1 << 20:
            break
        number *= 2 if dt <= 0 else max(2, min(10, int(min_repeat_s / dt) + 1))
    walls, cpus = [], []
    for _ in range(k):
        c, t = time.process_time(), time.perf_counter()
        for _ in range(number):
            fn()
        walls.append((time.perf_counter() - t) / number)
        cpus.append((time.process_time() - c) / number)
    return Timing(min(walls), statistics.median(walls), min(cpus))


def _openblas_libs() -> list[tuple[str, ctypes.CDLL]]:
    """The OpenBLAS libraries loaded in this process (numpy's and scipy's wheels each bring one)."""
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401

    try:
        with open("/proc/self/maps") as f:
            paths = sorted({line.split()[-1] for line in f if "openblas" in line.lower() and ".so" in line})
    except OSError:
        return []
    out = []
    for path in paths:
        try:
            out.append((os.path.basename(path), ctypes.CDLL(path)))
        except OSError:
            pass
    return out


def _call_openblas(lib: ctypes.CDLL, what: str, *args):
    for prefix in ("scipy_openblas_", "openblas_"):
        for suffix in ("64_", ""):
            fn = getattr(lib, f"{prefix}{what}{suffix}", None)
            if fn is not None:
                return fn(*args)
    return None


def _openblas_threads() -> list[str]:
    """Thread counts of the loaded OpenBLAS libraries, asked through their own getter.

    threadpoolctl is not a dependency, and the environment variables only tell what was asked for.
    """
    return [f"{name}: {n} thread{'s' if n != 1 else ''}" for name, lib in _openblas_libs()
            if (n := _call_openblas(lib, "get_num_threads")) is not None]


def set_blas_threads(n: int) -> None:
    """Set every loaded OpenBLAS to n threads (at run time, so it works after numpy is imported)."""
    for _, lib in _openblas_libs():
        _call_openblas(lib, "set_num_threads", ctypes.c_int(n))


def machine() -> dict[str, str]:
    """The facts a reader needs to compare our timings with theirs."""
    from importlib import metadata

    import numpy as np
    import scipy
    import scipy.linalg

    try:                                             # not imported: pyswarms' import configures logging
        pyswarms_version = metadata.version("pyswarms")
    except metadata.PackageNotFoundError:
        pyswarms_version = "not installed"
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as f:
            names = [line.split(":", 1)[1].strip() for line in f if line.startswith("model name")]
        cpu = names[0] if names else cpu
    except OSError:
        pass

    def blas(mod) -> str:
        try:
            b = mod.show_config(mode="dicts")["Build Dependencies"]["blas"]
            return f"{b.get('name', '?')} {b.get('version', '')}".strip()
        except Exception:  # any error: best effort, the report says "?"
            return "?"

    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    env_threads = {k: os.environ[k] for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
                   if k in os.environ}
    return {
        "cpu": f"{cpu}; {os.cpu_count()} logical cores ({usable} usable by this process)",
        "os": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "numpy": f"{np.__version__} (BLAS: {blas(np)})",
        "scipy": f"{scipy.__version__} (BLAS: {blas(scipy)})",
        "pyswarms": pyswarms_version,
        "blas_threads": "; ".join(_openblas_threads()) or "unknown",
        "thread_env": ", ".join(f"{k}={v}" for k, v in env_threads.items()) or "none set",
    }


def load_average() -> str:
    try:
        return "{:.2f} / {:.2f} / {:.2f}".format(*os.getloadavg())
    except OSError:
        return "unknown"


def table(headers: Sequence[str], rows: Sequence[Sequence[object]], align: str | None = None) -> str:
    """A Markdown table; align is one letter per column, 'l' or 'r' (default: first left, rest right)."""
    align = align or "l" + "r" * (len(headers) - 1)
    rule = ["---:" if a == "r" else ":---" for a in align]
    lines = ["| " + " | ".join(headers) + " |", "| " + " | ".join(rule) + " |"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def fmt_s(seconds: float) -> str:
    """Seconds with a unit that keeps three significant figures readable."""
    if seconds != seconds:
        return "–"
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} µs"
    if seconds < 1.0:
        return f"{seconds * 1e3:.1f} ms"
    return f"{seconds:.2f} s"


def fmt_g(x: float, digits: int = 6) -> str:
    return "–" if x != x else f"{x:.{digits}g}"
