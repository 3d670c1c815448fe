"""``alcpso evaluate``: the objective and every constraint at one interval vector h."""

from __future__ import annotations

from .common import (
    EXIT_OK,
    add_env,
    add_objective,
    environment,
    floats,
    note_tolerance,
    problem,
    table,
    to_json,
    units,
)


def add_parser(sub) -> None:
    """The ``evaluate`` subcommand and its flags."""
    p = sub.add_parser("evaluate", help="objective and constraints for one interval vector h")
    p.add_argument("--h", required=True, help="comma-separated interval durations in seconds")
    add_env(p)
    add_objective(p)
    p.set_defaults(func=run)


def constraint_rows(problem, g) -> list[list[str]]:
    """One row per constraint value g: its name, value, unit and whether it holds."""
    rows = [["constraint", "g", "unit", "status"]]
    for name, unit, value in zip(problem.constraint_names, problem.constraint_units, g):
        rows.append([name, f"{value:+.6f}", unit, "ok" if value <= 0 else "VIOLATED"])
    return rows


def run(args) -> int:
    """``alcpso evaluate``: the objective and every constraint of a given h."""
    env = environment(args)
    note_tolerance(env, "evaluate")
    prob = problem(env, args)
    e = prob.evaluate(prob.check_h(floats(args.h, "--h")))
    out = {"total_time": float(e.total_time[0]), "jerk_integral": float(e.jerk_integral[0]),
           "objective": float(e.objective[0]), "constraints": e.g[0].tolist(),
           "max_violation": float(e.max_violation[0])}
    if e.energy is not None:                       # the objective holds k_e E: show E beside it
        out["energy"] = float(e.energy[0])
    if args.json:
        print(to_json({**out, "units": units(env)}))
    else:
        print(f"K_T = {prob.k_t:g}, alpha = {prob.alpha:g}")
        print(f"total time     {out['total_time']:.6f} s")
        print(f"jerk integral  {out['jerk_integral']:.6f}")
        if "energy" in out:
            print(f"energy         {out['energy']:.6g} N^2 m^2 s (k_e = {prob.k_e:g})")
        print(f"objective      {out['objective']:.6f}")
        print(f"max violation  {out['max_violation']:.3g}")
        print(table(constraint_rows(prob, e.g[0])))
    return EXIT_OK
