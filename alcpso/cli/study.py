"""``alcpso study``: a grid of runs (task x method x K_T x seed) on Dask into DIR/runs.parquet."""

from __future__ import annotations


def add_parser(sub) -> None:
    from ..solvers import METHODS

    p = sub.add_parser("study", help="a grid of runs (task x method x K_T x seed) on Dask into DIR/runs.parquet "
                       "and DIR/runs.csv; exit 1 when a run raised")
    p.add_argument("--env", action="append", required=True, metavar="FILE", help="a task's environment file "
                   "(repeat for several; the problem column is the file's stem)")
    p.add_argument("--methods", required=True, metavar="M[,M...]", help=f"solvers, from {', '.join(METHODS)}")
    p.add_argument("--kt", required=True, metavar="K[,K...]", help="weightings K_T, each in [0, 1]")
    p.add_argument("--alpha", type=float, help="elastic coefficient of every run (default: each file's)")
    p.add_argument("--seeds", type=int, required=True, metavar="N", help="seeds [seeds] default, default + 1, ...")
    p.add_argument("--out", required=True, metavar="DIR", help="folder of the table")
    p.add_argument("--scheduler", default="local", metavar="local|tcp://HOST:PORT",
                   help="local: a LocalCluster of one process per core (default); or a running Dask scheduler")
    p.add_argument("--resume", action="store_true", help="keep DIR's table and run only the runs it lacks")
    p.set_defaults(func=run)


def run(args) -> int:
    from .. import study

    return study.command(args.env, args.methods, args.kt, args.seeds, args.out, alpha=args.alpha,
                         scheduler=args.scheduler, resume=args.resume)
