"""``alcpso reproduce``: every notebook through papermill into DIR."""

from __future__ import annotations


def add_parser(sub) -> None:
    p = sub.add_parser("reproduce", help="run the notebooks (papermill) and write the paper's figures and "
                       "tables to --out; exit 1 naming the notebook and cell when one fails")
    p.add_argument("--out", default="reports", metavar="DIR", help="output folder (default: reports)")
    p.add_argument("--only", metavar="NAME", help="run one notebook (e.g. 01, 03_alcpso or 03_alcpso_kt_0.5; "
                   "03-05 and 07 rerun 06_summary too) and keep the other reports")
    p.add_argument("--budget", choices=("full", "quick"), default="full",
                   help="full: the solver settings of the environment; quick: a small budget for a first look")
    p.add_argument("--env", metavar="FILE", help="environment file (default: the repository's environment.toml)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..reproduce import main as reproduce

    return reproduce(args.out, only=args.only, budget=args.budget, env_path=args.env)
