"""``alcpso study``: a grid of runs (task x method x K_T x seed) on Dask into DIR/runs.parquet."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from ..base.errors import InputError
from .common import EXIT_INTERRUPTED, EXIT_OK, note_tolerance, plain_float, plain_int


def add_parser(sub) -> None:
    """The ``study`` subcommand and its flags."""
    from ..solvers import METHODS

    p = sub.add_parser("study", help="a grid of runs (task x method x K_T x seed) on Dask into DIR/runs.parquet "
                       "and DIR/runs.csv; exit 1 when a run raised")
    p.add_argument("--env", action="append", required=True, metavar="FILE", help="a task's environment file "
                   "(repeat for several; the problem column is the file's stem)")
    p.add_argument("--methods", required=True, metavar="M[,M...]", help=f"solvers, from {', '.join(METHODS)}")
    p.add_argument("--kt", required=True, metavar="K[,K...]", help="weightings K_T, each in [0, 1]")
    p.add_argument("--alpha", type=plain_float, help="elastic coefficient of every run (default: each file's)")
    p.add_argument("--seeds", type=plain_int, required=True, metavar="N",
                   help="seeds [seeds] default, default + 1, ...")
    p.add_argument("--out", required=True, metavar="DIR", help="folder of the table")
    p.add_argument("--scheduler", default="local", metavar="local|tcp://HOST:PORT",
                   help="local: a LocalCluster of one process per core (default); or a running Dask scheduler")
    p.add_argument("--resume", action="store_true", help="keep DIR's table and run only the runs it lacks")
    p.set_defaults(func=run)


# What the library's checks call each parameter, on this command line.
FLAGS = {"tasks": "--env", "methods": "--methods", "k_ts": "--kt", "seeds": "--seeds", "alpha": "--alpha",
         "scheduler": "--scheduler", "out": "--out", "resume": "--resume"}


def run(args) -> int:
    """``alcpso study``: a grid of runs into ``--out``, resumable."""
    return command(args.env, args.methods, args.kt, args.seeds, args.out, alpha=args.alpha,
                   scheduler=args.scheduler, resume=args.resume)


def command(env_files: Sequence[str], methods: str, k_ts: str, seeds: int, out: str,
            alpha: float | None = None, scheduler: str | None = "local", resume: bool = False) -> int:
    """``alcpso study``: 0 when every run of the grid gave a result, 1 when one raised (its row says why).

    Every input is checked, every file loaded and the scheduler reached before the first run.
    """
    from ..study import CSV, TABLE, study
    from ..task import environment
    from ..task.waypoints import plan_points

    tasks = {}
    for f in env_files:
        env = environment.load(f)
        try:
            plan_points(env)              # each task's IK, before any run: a path out of reach is named now
        except InputError as e:
            raise InputError(f"--env {f}: {e}") from None
        name = Path(f).stem
        if name in tasks:
            raise InputError(f"--env {f}: another --env file has the stem {name!r} too (the problem column "
                             "names a task by its file's stem)")
        tasks[name] = env
        note_tolerance(env, "study")
    try:
        table = study(tasks, _names(methods, "--methods"), [_number(k, "--kt") for k in _names(k_ts, "--kt")],
                      seeds, alpha=alpha, out=out, scheduler=scheduler, resume=resume, names=FLAGS)
    except KeyboardInterrupt:
        print(f"study: interrupted; the finished runs are in {Path(out) / TABLE} (--resume runs the rest)",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    failed = table[table["error"] != ""]
    raised = f"; {len(failed)} raised (see their error column)" if len(failed) else ""
    print(f"study: {len(table)} run{'s' if len(table) != 1 else ''} in {Path(out) / TABLE} and "
          f"{Path(out) / CSV}{raised}", file=sys.stderr)
    return 1 if len(failed) else EXIT_OK


def _names(text: str, flag: str) -> list[str]:
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise InputError(f"{flag} needs at least one value")
    return items


def _number(text: str, flag: str) -> float:
    from .common import number

    return number(text, flag)
