"""A study: a grid of runs, on any executor, into one table written as the runs finish; and
``robustness``, the one-task study of 07_robustness."""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..base.errors import InputError
from ..base.folders import folder_lock
from ..base.progress import reporter
from ..schema import Environment
from . import table as _table
from .executors import check_scheduler, executor
from .jobs import RECORD, Job, execute, fingerprint, grid
from .jobs import names as _names

# The table is rewritten at most this often (and after the last run): a write costs O(rows).
WRITE_EVERY_S = 0.5


def study(tasks: Mapping[str, Environment], methods: Sequence[str], k_ts: Sequence[float],
          seeds: int | Sequence[int], alpha: float | None = None, out: str | Path | None = None,
          scheduler: Any = None, workers: int | None = None, resume: bool = False,
          progress: Callable[[str], None] | None = None, every: int = 1,
          runner: Callable[[Environment, Job], dict] | None = None, known: Sequence[str] | None = None,
          names: Mapping[str, str] | None = None):
    """Run a grid (task x method x K_T x seed) and return its table, one row per run (COLUMNS).

    Rows come in grid order (then rows of an earlier table that are not in this grid), so the table
    is the same on every executor except ``wall_s``. With ``out`` the table is written to
    ``out/runs.parquet`` and ``out/runs.csv`` as runs finish (at most every WRITE_EVERY_S seconds,
    after the last run, and when interrupted), each file whole (temporary file, then rename): a
    killed study keeps its finished rows, all but the last half second's if the process is killed.
    Nothing else in ``out`` is touched but the lock ``.alcpso.lock``, held while the study runs: a
    second study into the same ``out`` raises InputError at once. ``resume`` keeps a row only when
    its ``task_hash`` (``jobs.fingerprint`` of its task) is the task's now.

    Parameters
    ----------
    tasks, methods, k_ts, seeds, alpha : the grid, as for ``grid``.
    out : folder of the table; None: not written. A folder that already holds a table needs ``resume``.
    scheduler : where the runs go. None: this process (the builtin map); "local": a ``LocalCluster``
        of ``workers`` processes (None: one per core); an address such as "tcp://host:8786": an
        existing Dask cluster (its workers need alcpso installed); a ``distributed.Client``; or any
        ``map(fn, *iterables)`` returning results or futures in order (``ProcessPoolExecutor().map``).
    workers : size of the "local" cluster.
    resume : keep the rows of ``out``'s table and run only the rest (rows with an error run again).
    progress : a line per finished run (done/total, elapsed, time left); default stderr.
    every : a progress line every ``every`` runs only (and after the last).
    runner, known : what runs a Job (default ``execute``; a picklable top-level function, or a
        ``functools.partial`` of one), returning a row with the keys COLUMNS and maybe more (kept as
        extra columns), and the method names it knows (default ``alcpso.solvers.METHODS``).
    names : what a bad value is reported under, per parameter (default ``NAMES``, the
        parameters' own names; ``alcpso study`` passes its flags).

    Returns
    -------
    pandas.DataFrame with the columns COLUMNS.

    Examples
    --------
    >>> from alcpso import load, study
    >>> df = study.study({"paper": load()}, ["sqp"], [1.0], 1, progress=lambda line: None)
    >>> list(df["problem"]), bool(df["feasible"][0]), df["error"][0]
    (['paper'], True, '')
    """
    n = _names(names)
    say = reporter(progress, __name__)
    jobs = grid(tasks, methods, k_ts, seeds, alpha, known, n)
    runner = execute if runner is None else runner
    check_scheduler(scheduler, n["scheduler"])
    folder = _table.check_out(out, resume, n["out"], n["resume"])
    hashes = {name: fingerprint(env) for name, env in tasks.items()}
    with contextlib.ExitStack() as stack:
        if folder is not None:       # one study at a time per folder: a second one is refused, not merged
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise InputError(f"{n['out']} {folder}: cannot create the folder ({e.strerror})") from None
            stack.enter_context(folder_lock(folder, n["out"], "study"))
            _table.check_out(out, resume, n["out"], n["resume"])   # again, now that no other study writes
        rows: dict[tuple, dict] = {}
        if folder is not None and resume and (folder / _table.TABLE).exists():
            for r in _table.read_table(folder / _table.TABLE, n["resume"]).to_dict("records"):
                rows[tuple(r[c] for c in _table.KEY)] = r
        order = [j.key for j in jobs]
        todo = [j for j in jobs if not (j.key in rows and rows[j.key]["error"] == ""
                                        and rows[j.key]["task_hash"] == hashes[j.problem])]
        changed = sum(1 for j in jobs if j.key in rows and rows[j.key]["error"] == ""
                      and rows[j.key]["task_hash"] != hashes[j.problem])
        # a scheduler that does not answer fails here, before any run; with nothing to run, none is asked
        with executor(scheduler if todo else None, workers, n["scheduler"]) as (each, where):
            kept = len(jobs) - len(todo)
            say(f"study: {len(todo)} run{'s' if len(todo) != 1 else ''} on {where}"
                + (f" ({kept} already in {folder / _table.TABLE})" if kept else "")
                + (f" ({changed} again: their task file has changed since)" if changed else ""))
            t0, written = time.perf_counter(), -math.inf     # the first finished run is written at once
            pending = False
            try:
                for done, row in enumerate(each(runner, [tasks[j.problem] for j in todo], todo), 1):
                    row["task_hash"] = hashes[row["problem"]]
                    rows[tuple(row[c] for c in _table.KEY)] = row
                    pending = folder is not None
                    if pending and (time.perf_counter() - written >= WRITE_EVERY_S or done == len(todo)):
                        _table.write(folder, _table.frame(rows, order), n["out"])
                        written, pending = time.perf_counter(), False
                    _progress(say, row, done, len(todo), time.perf_counter() - t0, every)
            finally:                                    # interrupted: what finished is kept
                if pending:
                    _table.write(folder, _table.frame(rows, order), n["out"])
        return _table.frame(rows, order)


def _progress(say, row, done: int, total: int, elapsed: float, every: int) -> None:
    if done % every and done != total:
        return
    left = elapsed / done * (total - done)
    status = (f"ERROR {row['error']}" if row["error"] else
              f"f = {row['objective']:.8g}" + ("" if row["feasible"] else " (infeasible)"))
    say(f"study [{done}/{total}] {row['problem']} {row['method']} K_T = {row['k_t']:g} "
        f"seed {row['seed']}: {status}  elapsed {elapsed:.1f} s, ~{left:.0f} s left")


def robustness(env: Environment, methods: Iterable[str], k_ts: Iterable[float], seeds: Sequence[int],
               map: Any = None, progress: Callable[[str], None] | None = None, workers: int | None = None):
    """Every method at every weighting over every seed of one environment: a DataFrame with a row per
    run (columns RECORD), in grid order (method, K_T, seed); a progress line every len(seeds) runs.

    A ``study`` of one task: ``map`` is its ``scheduler`` (None: this process; "local": a
    ``LocalCluster`` of ``workers``; an address; a ``ProcessPoolExecutor().map`` or any map of the
    same contract), and the frame is the same whichever runs it, except for ``wall_s``. A run that
    raises fails the whole call (RuntimeError naming it): robustness figures need every run.
    """
    seeds = [int(s) for s in seeds]
    methods, k_ts = list(methods), [float(k) for k in k_ts]
    if not (seeds and methods and k_ts):
        import pandas as pd

        return pd.DataFrame(columns=list(RECORD))
    table = study({"environment": env}, methods, k_ts, seeds, scheduler=map, workers=workers,
                  progress=progress, every=len(seeds), names={"scheduler": "map"})
    failed = table[table["error"] != ""]
    if len(failed):
        r = failed.iloc[0]
        raise RuntimeError(f"{len(failed)} of {len(table)} runs raised; first: {r['method']} "
                           f"K_T = {r['k_t']:g} seed {r['seed']}: {r['error']}")
    return _table.records(table)
