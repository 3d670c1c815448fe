"""A study's grid: the Jobs (task x method x K_T x seed), checked before anything runs, and the one
run of a Job (or of a bare method, weighting and seed) as a flat row.

A run is a pure top-level function of picklable arguments, which is what lets any executor spread a
grid without changing the answer (everything but ``wall_s`` is the same, bit for bit).
"""

from __future__ import annotations

import json
import math
import numbers
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..base.errors import InputError
from ..base.memory import check_count
from ..schema import Environment
from ..task.environment import check_k_t
from ..task.problem import alpha_of

# A record's keys, in the order of the columns of robustness' frame.
RECORD = ("method", "k_t", "seed", "objective", "total_time", "jerk_integral", "max_violation", "feasible",
          "nit", "nfev", "wall_s", "h")
# A study of more runs is refused before its grid is built; each run holds about RUN_BYTES (its Job,
# its row, a Dask task) while the study runs.
MAX_RUNS = 1_000_000
RUN_BYTES = 8192
# What a check names each parameter by in its message (the CLI passes its flags instead).
NAMES = {"tasks": "tasks", "methods": "methods", "k_ts": "k_ts", "seeds": "seeds", "alpha": "alpha",
         "scheduler": "scheduler", "out": "out", "resume": "resume=True"}


def names(given: Mapping[str, str] | None = None) -> dict[str, str]:
    """NAMES with ``given`` on top: what a check names each parameter by."""
    return {**NAMES, **(given or {})}


def run(env: Environment, method: str, k_t: float, seed: int | None) -> dict[str, Any]:
    """One solver run as a flat record (keys RECORD; ``h`` a list of floats).

    Everything but ``wall_s`` is a pure function of the arguments (same seed, same bits), which is
    what lets a study run in any order, in any process.
    """
    from ..solvers import solve
    from ..task.problem import TimeJerkProblem

    record = solve(TimeJerkProblem.from_environment(env, k_t=k_t), method, env, seed=seed).record()
    # the run is named by what was asked: a deterministic solver's Result has no seed
    record.update(method=method, k_t=float(k_t), seed=None if seed is None else int(seed))
    return {key: record[key] for key in RECORD}


def seeds(env: Environment, n: int | Sequence[int] | None = None) -> list[int]:
    """The study's seeds: [seeds] default, default + 1, ... (``n`` of them, default [seeds] robustness);
    a list is taken as it is."""
    if n is not None and not isinstance(n, int):
        return [int(s) for s in n]
    count = env.seeds.robustness if n is None else int(n)
    return [env.seeds.default + i for i in range(count)]


_seeds_of = seeds          # ``grid`` takes an argument called seeds


@dataclass(frozen=True)
class Job:
    """One run of a study: which task (the environment file's stem), method, weighting, alpha, seed.

    Attributes
    ----------
    problem : str
        The task's name, the ``problem`` column of the study's table.
    method : str
        A name from ``alcpso.solvers.METHODS`` (or one a study's runner knows).
    k_t, alpha : float
        The weighting K_T and the elastic coefficient.
    seed : int
        The run's seed.
    """

    problem: str
    method: str
    k_t: float
    alpha: float
    seed: int

    @property
    def key(self) -> tuple:
        """What names the run in a table (``resume`` skips a key it has)."""
        return (self.problem, self.method, self.k_t, self.alpha, self.seed)


def grid(tasks: Mapping[str, Environment], methods: Sequence[str], k_ts: Sequence[float],
         seeds: int | Sequence[int], alpha: float | None = None, known: Sequence[str] | None = None,
         names: Mapping[str, str] | None = None) -> list[Job]:
    """Every (task, method, K_T, seed) of a study, in that order, checked before anything runs.

    Parameters
    ----------
    tasks : {name: Environment}, the name being the ``problem`` column (``alcpso study`` uses the
        file's stem).
    methods : names from ``alcpso.solvers.METHODS``.
    k_ts : weightings K_T, each in [0, 1].
    seeds : a count n >= 1 (each task's ``[seeds] default``, default + 1, ...) or a list of seeds.
    alpha : the elastic coefficient of every run; None: each task's ``[objective] alpha``.
    known : the method names a runner knows (default ``alcpso.solvers.METHODS``).
    names : what a bad value is reported under, per parameter (default NAMES, the parameters' own
        names; ``alcpso study`` passes its flags).

    Returns
    -------
    list of Job

    Examples
    --------
    >>> from alcpso import load, study
    >>> [j.seed for j in study.grid({"paper": load()}, ["sqp"], [1.0], 2)]
    [2017, 2018]
    """
    from ..solvers import METHODS

    n = _names(names)
    if not tasks:
        raise InputError(f"{n['tasks']}: a study needs at least one environment file")
    methods = [str(m) for m in methods]
    if not methods:
        raise InputError(f"{n['methods']} needs at least one method")
    known = METHODS if known is None else tuple(known)
    for m in methods:
        if m not in known:
            raise InputError(f"{n['methods']}: unknown method {m!r} (choose from {', '.join(known)})")
    k_ts = [float(k) for k in k_ts]
    if not k_ts:
        raise InputError(f"{n['k_ts']} needs at least one weighting")
    for k in k_ts:
        check_k_t(k, n["k_ts"])                     # NaN fails the range test too
    if alpha is not None and not (math.isfinite(alpha) and alpha >= 0):
        raise InputError(f"{n['alpha']} must be a finite number >= 0, got {alpha:g}")
    count = isinstance(seeds, numbers.Integral) and not isinstance(seeds, bool)
    if count and seeds < 1:
        raise InputError(f"{n['seeds']} must be at least 1, got {seeds}")
    if not count and not len(seeds):
        raise InputError(f"{n['seeds']} needs at least one seed")
    _once(methods, n["methods"])
    _once(k_ts, n["k_ts"])
    if not count:
        _once([int(s) for s in seeds], n["seeds"])
    total = len(tasks) * len(methods) * len(k_ts) * (int(seeds) if count else len(seeds))
    check_count(total, f"{n['seeds']} {seeds if count else len(seeds)}", RUN_BYTES, MAX_RUNS,
                "runs (tasks x methods x K_T x seeds)")
    jobs = []
    for name, env in tasks.items():
        a = float(alpha_of(env) if alpha is None else alpha)
        these = _seeds_of(env, int(seeds) if count else list(seeds))
        jobs += [Job(str(name), m, k, a, s) for m in methods for k in k_ts for s in these]
    return jobs


_names = names             # ``grid`` takes an argument called names


def _once(values: Sequence, name: str) -> None:
    """Each value of a grid's axis once: a repeat computes its runs again and keeps one row of them."""
    seen = set()
    for v in values:
        if v in seen:
            raise InputError(f"{name} gives {v!r} twice: a study runs each combination once")
        seen.add(v)


def execute(env: Environment, job: Job) -> dict[str, Any]:
    """One run of a study as a row (keys ``table.COLUMNS``, ``h`` a JSON list), on whichever process runs it.

    A run that raises is a row with its error (``Type: message``), not an exception, so that the
    other runs of the grid go on. Everything but ``wall_s`` is a pure function of the arguments.
    """
    t0 = time.perf_counter()
    try:
        from ..solvers import solve
        from ..task.problem import TimeJerkProblem

        r = solve(TimeJerkProblem.from_environment(env, k_t=job.k_t, alpha=job.alpha), job.method, env,
                  seed=job.seed)
    except Exception as e:  # any error: a run's failure is a result of the study, kept in its row
        return error_row(job, e, time.perf_counter() - t0)
    record = r.record()
    return {**_key_row(job), **{k: record[k] for k in _RESULT if k != "h"}, "h": json.dumps(record["h"]),
            "error": ""}


# The columns of a row that come from the Result (the rest name the run, and its error).
_RESULT = ("objective", "total_time", "jerk_integral", "max_violation", "feasible", "nit", "nfev", "wall_s",
           "h")


def _key_row(job: Job) -> dict[str, Any]:
    return {"problem": job.problem, "method": job.method, "k_t": float(job.k_t), "alpha": float(job.alpha),
            "seed": int(job.seed)}


def error_row(job: Job, error: BaseException, wall_s: float) -> dict[str, Any]:
    """The row of a run that raised (or was lost with its worker): no result, its error in one line."""
    return {**_key_row(job), "objective": math.nan, "total_time": math.nan, "jerk_integral": math.nan,
            "max_violation": math.nan, "feasible": False, "nit": None, "nfev": None, "wall_s": wall_s,
            "h": "[]", "error": one_line(error)}


def one_line(e: BaseException) -> str:
    """An exception as ``Type: message`` on one line, as a row's error column holds it."""
    text = " ".join(str(e).split())
    return f"{type(e).__name__}: {text}" if text else type(e).__name__


def fingerprint(env: Environment) -> str:
    """A hash of what a task's runs depend on: every resolved value of the environment (not the file's
    name or where it lies) and the bytes of its URDF file, if any. ``resume`` keeps a row only when
    its task's fingerprint is the same, so an edited file runs again.
    """
    import dataclasses
    import hashlib

    import numpy as np

    h = hashlib.sha256()

    def feed(v, top=False):
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            h.update(f"<{type(v).__name__}".encode())
            for f in dataclasses.fields(v):
                if top and f.name in ("file", "label", "overrides"):
                    continue
                h.update(f.name.encode() + b"=")
                feed(getattr(v, f.name))
            h.update(b">")
        elif isinstance(v, np.ndarray):
            h.update(f"<array {v.dtype.str} {v.shape}>".encode() + np.ascontiguousarray(v).tobytes())
        elif isinstance(v, (list, tuple)):
            h.update(b"[")
            for x in v:
                feed(x)
                h.update(b",")
            h.update(b"]")
        elif isinstance(v, dict):
            feed(sorted(v.items(), key=lambda kv: str(kv[0])))
        else:
            h.update(repr(v).encode() + b";")     # floats: repr round-trips, so equal repr is equal bits

    feed(env, top=True)
    if env.robot is not None and getattr(env.robot, "urdf", None):
        from ..base.inputs import read_bytes

        h.update(read_bytes(env.robot.urdf, "URDF file"))
    return h.hexdigest()[:16]
