"""``alcpso reproduce``: every notebook through papermill into DIR."""

from __future__ import annotations

import sys

from ..base.errors import NotebookFailed
from .common import EXIT_OK

EXIT_FAILED = 1               # a notebook failed (the message names it and its cell)
# What the library's checks call each parameter, on this command line.
FLAGS = {"out": "--out", "only": "--only", "budget": "--budget"}


def add_parser(sub) -> None:
    """The ``reproduce`` subcommand and its flags."""
    from ..reproduce import BUDGETS

    p = sub.add_parser("reproduce", help="run the notebooks (papermill) and write the paper's figures and "
                       "tables to --out; a notebook that fails stops no other: exit 1 naming each and its cell")
    p.add_argument("--out", default="reports", metavar="DIR", help="output folder (default: reports)")
    p.add_argument("--only", metavar="NAME", help="run one notebook (e.g. 01, 03_alcpso or 03_alcpso_kt_0.5; "
                   "03-05 and 07 rerun 06_summary too) and keep the other reports")
    p.add_argument("--budget", choices=tuple(BUDGETS), default="full",
                   help="full: the solver settings of the environment; quick: a small budget for a first look")
    p.add_argument("--env", metavar="FILE", help="environment file (default: the repository's environment.toml)")
    p.set_defaults(func=run)


def run(args) -> int:
    """0 when every notebook ran, 1 when any failed (one line each says which, and why)."""
    from .. import reproduce

    try:
        reproduce.run(args.out, only=args.only, budget=args.budget, env_path=args.env, names=FLAGS)
    except NotebookFailed as e:
        for line in str(e).splitlines():                # one line per failed notebook, then the count
            print(f"alcpso: reproduce: {line}", file=sys.stderr)
        return EXIT_FAILED
    except SystemExit as e:            # SIGTERM or SIGHUP: the staging folder is gone already
        print("alcpso: reproduce: stopped by a signal; the earlier reports are as they were", file=sys.stderr)
        return int(e.code or 1)
    return EXIT_OK
