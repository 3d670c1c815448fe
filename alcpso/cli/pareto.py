"""``alcpso pareto``: the time-jerk Pareto front into DIR/front.csv."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import pareto
from ..base.errors import InputError
from ..base.outputs import target
from ..study import processes
from .common import EXIT_OK, add_env, environment, note_tolerance, plain_int, table, to_json


def _method(text: str) -> str:
    """--method's value, checked by the library, so that a bad one reads as the library words it."""
    try:
        return pareto.check_method(text, "--method")
    except InputError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_parser(sub) -> None:
    """The ``pareto`` subcommand and its flags."""
    p = sub.add_parser("pareto", help="the time-jerk Pareto front (weighted sums and epsilon-constraints) "
                       "into DIR/front.csv")
    p.add_argument("--points", type=plain_int, default=pareto.DEFAULT_POINTS, metavar="N",
                   help="points of each scheme: N weightings K_T in [0, 1] and N time limits "
                        f"(default {pareto.DEFAULT_POINTS})")
    p.add_argument("--method", type=_method, choices=pareto.METHODS, default="sqp", metavar="M",
                   help=f"solver of each point: {', '.join(pareto.METHODS)} (default sqp: SLSQP from starts "
                        "built from the front's two ends)")
    p.add_argument("--out", default="pareto", metavar="DIR", help="output folder (default: pareto)")
    p.add_argument("--seed", type=plain_int, help="seed of every random choice (default: [seeds] default)")
    p.add_argument("--workers", type=plain_int, metavar="W", help="processes (default: one per core; 1: this one)")
    add_env(p, json_help="print a JSON summary instead of the table")
    p.set_defaults(func=run)


def run(args) -> int:
    """``alcpso pareto``: the time-jerk front of the task into ``--out``."""
    from ..base.folders import check_ours, folder_lock, write_ours
    from ..task.environment import check_seed

    env = environment(args)
    note_tolerance(env, "pareto")
    folder = Path(args.out)
    target(folder / "front.csv", "--out")                   # checked before the front is computed
    pareto.check_points(args.points, "--points")
    pareto.check_method(args.method, "--method")
    if args.seed is not None:
        check_seed(args.seed, "--seed")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    check_ours(folder, "front.csv", "--out", "alcpso pareto")   # a user's own front.csv is never replaced
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out {folder}: cannot create the folder ({e.strerror})") from None
    with folder_lock(folder, "--out", "alcpso pareto"):
        check_ours(folder, "front.csv", "--out", "alcpso pareto")   # again, now that it is ours to write
        with processes(args.workers) as pmap:
            df = pareto.front(env, points=args.points, method=args.method, map=pmap, seed=args.seed)
        written = write_ours(folder, "front.csv", lambda tmp: pareto.write_front(df, tmp), "--out",
                             "alcpso pareto")       # renamed into place only if front.csv is still ours
    front = pareto.nondominated(df)
    if args.json:
        print(to_json({"front": str(written), "points": len(front), "computed": len(df),
                       "infeasible": int((~df["feasible"]).sum()), "minimum_time": df.attrs["t_min"],
                       "nfev": int(df["nfev"].sum()) + df.attrs["anchor_nfev"]}))
    else:
        rows = [["scheme", "k_t", "tau", "total_time", "jerk_integral", "max_violation"]]
        rows += [[r.scheme, f"{r.k_t:g}", f"{r.tau:.4f}", f"{r.total_time:.4f}", f"{r.jerk_integral:.6g}",
                  f"{r.max_violation:.2g}"] for r in front.itertuples()]
        print(table(rows))
        print(f"{len(front)} non-dominated of {len(df)} points ({int((~df['feasible']).sum())} infeasible); "
              f"minimum time {df.attrs['t_min']:.6g} s; wrote {written}")
    return EXIT_OK
