"""``alcpso solve``: optimise h, and write the sampled trajectory (``--csv``) and a recording (``--rrd``)."""

from __future__ import annotations

import math
import sys

from ..base.errors import InputError
from .common import (
    EXIT_INFEASIBLE,
    EXIT_OK,
    add_env,
    add_objective,
    environment,
    heartbeat,
    plain_float,
    plain_int,
    problem,
    to_json,
    units,
)

# What a sampled output may hold: beyond this many values the samples, their text and rerun's copy
# would not fit in memory on an ordinary machine; the message says how to stay below it.
MAX_SAMPLE_VALUES = 50_000_000


def add_parser(sub) -> None:
    """The ``solve`` subcommand and its flags."""
    from ..solvers import DEFAULT_METHOD, METHODS

    p = sub.add_parser("solve", help="optimise h; exit 0 when feasible, 3 when not")
    p.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD,
                   help=f"default: {DEFAULT_METHOD} (this package's choice for any task); "
                   "alcpso: the paper's algorithm")
    p.add_argument("--seed", type=plain_int, help="seed of every random choice (default: [seeds] default)")
    p.add_argument("--csv", metavar="OUT", help="write the sampled trajectory: t, q1, v1, a1, jerk1, ... "
                   "(a URDF arm's columns named by its joints: q_<joint>, v_<joint>, ...; '-': standard output)")
    p.add_argument("--rrd", metavar="OUT", help="write a rerun recording of the trajectory and the arm "
                   "(open it with: rerun OUT)")
    p.add_argument("--trajectory-out", metavar="OUT.yaml|OUT.mcap",
                   help="write the plan as a ROS 2 trajectory_msgs/JointTrajectory: YAML as ros2 topic echo prints "
                   "it, or a ROS 2 bag (.mcap) for ros2 bag play; SI units; a point at every knot, exact under "
                   "quintic interpolation")
    p.add_argument("--rate", type=plain_float, metavar="HZ", help="sampling rate of --csv and --rrd (default 100 Hz)")
    p.add_argument("--deviation-mm", type=plain_float, metavar="D",
                   help="add plan points until the tool stays within D mm of the path (overrides [path] "
                   "deviation_mm; exit 3 if max_plan_points is reached first)")
    add_env(p)
    add_objective(p)
    p.set_defaults(func=run)


def check_samples(problem, rate_hz: float) -> None:
    """Estimate the size of --csv/--rrd from the longest allowed trajectory (T_m) before allocating."""
    tm = problem.limits.total_time_s
    samples = math.floor(tm * rate_hz) + 2
    values = samples * (1 + 4 * problem.joints)
    if values > MAX_SAMPLE_VALUES:
        most = MAX_SAMPLE_VALUES / (1 + 4 * problem.joints) / tm
        raise InputError(f"--rate {rate_hz:g} Hz over up to T_m = {tm:g} s gives {samples:.3g} samples of "
                         f"{1 + 4 * problem.joints} values, too many to hold in memory; use --rate <= {most:.3g}")


def write_csv(out, trajectory, rate_hz: float, limits, dynamics=None, names=None):
    """Write the controller's file, its columns named by ``names`` (None: by number), and check every sample
    written against every limit."""
    from ..models.samples import check_samples, write_csv

    t, samples = write_csv(out, trajectory, rate_hz, dynamics, names)
    return check_samples(t, samples, limits)


def csv_names(env, joints: int) -> list[str] | None:
    """The URDF's joint names for --csv's columns (None for an arm without names: q1, v1, ...), checked
    before the solve so that a name the header cannot hold costs no solve."""
    from ..models.robot import joint_names
    from ..models.samples import check_joint_names

    names = joint_names(env.robot)
    if names is not None:
        try:
            check_joint_names(names, joints)
        except InputError as e:
            raise InputError(f"--csv: the URDF's {e}") from None
    return names


def peak_torques(dynamics, trajectory):
    """Peak |τ| (N m) and peak |Δτ| / Δt (N m/s) per joint over the trajectory sampled at 1 kHz."""
    import numpy as np

    from ..models.dynamics import along
    from ..models.samples import change_rate

    t, samples = trajectory.sample(1000.0)
    tau = along(dynamics, samples)
    return np.abs(tau).max(axis=0), change_rate(t, tau)


def joint_names(env, problem) -> list[str]:
    """The URDF's names of the chain's joints; q1, q2, ... for an arm without them."""
    from ..models.robot import joint_names

    return joint_names(env.robot) or [f"q{j + 1}" for j in range(problem.joints)]


def range_verdict(problem, result, names) -> dict | None:
    """The joint ranges' verdict of a result, from the position family's columns of its g: met, the worst
    joint's name and range, how far outside (deg, 0 within); None for a task without ranges."""
    from ..solvers.result import STRICT

    cols = [i for i, name in enumerate(problem.constraint_names) if name.startswith("position[q")]
    if not cols:
        return None
    k = max(cols, key=lambda i: result.g[i])
    j = int(problem.constraint_names[k][len("position[q"):-1]) - 1
    return {"met": bool(result.g[k] <= STRICT), "worst_joint": names[j], "outside_deg": max(float(result.g[k]), 0.0),
            "range_deg": problem.limits.position_deg[j]}


def _refining(env) -> bool:
    return env.path is not None and (env.path.deviation_mm is not None or
                                     env.path.orientation_deviation_deg is not None)


def run(args, env=None) -> int:
    """``alcpso solve``: one solve of the task (``--env``, or ``env`` as ``retime`` builds it), with its
    checks and the outputs asked for."""
    from types import SimpleNamespace

    from ..base.outputs import STDOUT, target
    from ..solvers import solve
    from ..task.environment import check_alpha, check_budget_used, check_k_t, check_seed, with_deviation
    from ..task.torques import check_static

    env = environment(args) if env is None else env
    if args.deviation_mm is not None:
        env = with_deviation(env, args.deviation_mm, "--deviation-mm")
    check_budget_used(env)
    refining = _refining(env)
    if refining:         # the plan points come from the refinement: check the flags, solve nothing yet
        k_t = None if args.kt is None else check_k_t(args.kt, "--kt")
        alpha = None if args.alpha is None else check_alpha(args.alpha, "--alpha")
        prob = SimpleNamespace(limits=env.limits, joints=env.joints)
    else:
        prob = problem(env, args)
    if args.seed is not None:
        check_seed(args.seed, "--seed")
    if args.rate is not None and not (math.isfinite(args.rate) and args.rate > 0):
        raise InputError(f"--rate must be a positive number of samples per second, got {args.rate:g}")
    if args.rate is not None and args.csv is None and args.rrd is None:
        raise InputError("--rate goes with --csv or --rrd")
    rate = args.rate or 100.0
    files = (("--csv", args.csv), ("--rrd", args.rrd), ("--trajectory-out", args.trajectory_out))
    outputs = {name: target(path, name) for name, path in files if path is not None}  # before the solve
    if sum(path == STDOUT for _, path in files) + bool(args.json and any(path == STDOUT for _, path in files)) > 1:
        raise InputError("only one of --json, --csv -, --rrd -, --trajectory-out - can write to standard output")
    named = [(name, t) for name, t in outputs.items() if t.path is not None]
    for i, (a, ta) in enumerate(named):
        for b, tb in named[i + 1:]:
            if ta == tb:
                raise InputError(f"{a} and {b} name the same file")
    bag_out = args.trajectory_out is not None and args.trajectory_out.lower().endswith(".mcap")
    if args.trajectory_out not in (None, STDOUT):
        from ..ros.joint_trajectory import SUFFIXES

        if not (bag_out or args.trajectory_out.lower().endswith(SUFFIXES)):
            raise InputError(f"--trajectory-out {args.trajectory_out}: a JointTrajectory is written as YAML or as "
                             "a ROS 2 bag; give a name ending in .yaml or .mcap")
        if bag_out:
            from ..ros import bag

            if not bag.available():      # before the solve, not after it
                raise InputError('--trajectory-out .mcap needs the extra "ros": pip install "alcpso[ros]" '
                                 "(mcap-ros2-support); a .yaml needs nothing")
    if outputs:
        check_samples(prob, rate)
    csv_joints = csv_names(env, prob.joints) if args.csv is not None else None
    report = sys.stderr if STDOUT in (args.csv, args.rrd, args.trajectory_out) else sys.stdout
    from ..models.dynamics import maybe

    if not refining:
        check_static(prob)
    refined = None
    with heartbeat(f"solve ({args.method or 'default'})"):
        if refining:
            from ..solvers.tolerance import refine

            refined = refine(env, k_t=k_t, alpha=alpha, method=args.method, seed=args.seed)
            env, prob, result = refined.env, refined.problem, refined.result
        else:
            result = solve(prob, args.method, env, seed=args.seed)
    dyn = maybe(env.robot, prob.dynamics)           # torques in every output, when the arm has inertias
    csv_check = None
    if args.csv is not None:
        csv_check = write_csv(outputs["--csv"], prob.trajectory(result.h), rate, env.limits, dyn,   # names --csv
                              csv_joints)
    if args.rrd is not None:          # rerun is imported only here
        from ..recording import record_result

        record_result(outputs["--rrd"], prob, result, env, rate_hz=rate)     # names --rrd
    names = joint_names(env, prob)
    if args.trajectory_out is not None:
        from ..ros import bag, joint_trajectory

        writer = bag.write if bag_out else joint_trajectory.write
        writer(outputs["--trajectory-out"], prob.trajectory(result.h), names, dyn)
    ranges = range_verdict(prob, result, names)          # the joint ranges, as held exactly
    deviation = orientation = None
    if refined is not None:
        deviation, orientation = refined.deviation, refined.orientation
    elif env.robot is not None and env.path is not None:     # how far the tip strays from the path
        from ..task.accuracy import from_environment as path_deviation
        from ..task.accuracy import orientation_from_environment

        deviation = path_deviation(env, prob.trajectory(result.h))
        orientation = orientation_from_environment(env, prob, result.h)
    if args.json:
        out = result.record()
        out["plan_points_deg"] = prob.waypoints.tolist()          # (joints, plan points), the final ones
        out["units"] = units(env)
        if deviation is not None:
            out["path_deviation_mm"] = deviation.summary()
        if orientation is not None:
            out["orientation_deviation_deg"] = orientation.summary()
        if refined is not None:
            out["wall_s"] = refined.wall_s                   # the whole refinement, every round
            out["plan_points"] = refined.plan_points
            out["plan_times_s"] = refined.plan_times_s.tolist()
            out["deviation_met"] = refined.met
            out["refinement"] = [r.record() for r in refined.rounds]
        if dyn is not None:
            peak, peak_rate = peak_torques(dyn, prob.trajectory(result.h))
            out["peak_torque_nm"], out["peak_torque_rate_nm_s"] = peak.tolist(), peak_rate.tolist()
        if ranges is not None:
            out["joint_ranges"] = {k: ranges[k] for k in ("met", "worst_joint", "outside_deg")}
        if csv_check is not None:
            out["csv_check"] = {"samples": csv_check.samples, "rate_hz": rate,
                                "worst": csv_check.worst, "worst_ratio": csv_check.worst_ratio}
        print(to_json(out))
    else:
        print(f"{result.method}: K_T = {result.k_t:g}, alpha = {result.alpha:g}, seed = {result.seed}", file=report)
        print("h = " + ", ".join(f"{v:.4f}" for v in result.h), file=report)
        print(f"objective {result.objective:.6f}, total time {result.total_time:.6f} s, "
              f"jerk integral {result.jerk_integral:.6f}", file=report)
        print(f"max violation {result.max_violation:.3g}, {result.nit} iterations, {result.nfev} evaluations, "
              f"{result.wall_s:.3f} s", file=report)
        print(result.message, file=report)
        if dyn is not None:
            peak, peak_rate = peak_torques(dyn, prob.trajectory(result.h))
            print("peak torque " + ", ".join(f"{v:.4g}" for v in peak) + " N m, its rate "
                  + ", ".join(f"{v:.4g}" for v in peak_rate) + " N m/s (1 kHz samples)"
                  + (f", energy {result.energy:.6g} N^2 m^2 s" if result.energy is not None else ""), file=report)
        if deviation is not None:
            print(f"path deviation max {deviation.max_mm:.4g} mm (t = {deviation.t_max_s:.4g} s, between plan "
                  f"points {deviation.between[0]} and {deviation.between[1]}), RMS {deviation.rms_mm:.4g} mm",
                  file=report)
        if orientation is not None:
            print(f"orientation deviation max {orientation.max_deg:.4g} deg (t = {orientation.t_max_s:.4g} s), "
                  f"RMS {orientation.rms_deg:.4g} deg", file=report)
        if refined is not None:
            print(f"plan points {refined.plan_points} after {len(refined.rounds)} rounds, "
                  f"{refined.wall_s:.2f} s in all", file=report)
        if csv_check is not None:
            print(f"csv {args.csv}: {csv_check.samples} samples at {rate:g} Hz, worst sample "
                  f"{csv_check.worst} at {csv_check.worst_ratio:.6f} of its limit", file=report)
        if args.trajectory_out is not None:
            print(f"trajectory_msgs/JointTrajectory {args.trajectory_out}: a point at each of the "
                  f"{prob.intervals + 1} knots, SI units" + (", efforts in N m" if dyn is not None else "")
                  + (f"; a ROS 2 bag, topic {bag.TOPIC}" if bag_out else ""), file=report)
    if refined is not None and not refined.met:
        goal = " and ".join(f"{k} = {v:g}" for k, v in (("deviation_mm", env.path.deviation_mm),
                            ("orientation_deviation_deg", env.path.orientation_deviation_deg)) if v is not None)
        print(f"alcpso: {goal} not met within [path] max_plan_points = {env.path.max_plan_points}: the tool "
              f"strays {refined.worst()}", file=sys.stderr)
    if not result.feasible:
        print(f"alcpso: no feasible point found: max violation {result.max_violation:.3g} on "
              f"{result.worst_constraint}", file=sys.stderr)
    outside = ranges is not None and not ranges["met"]
    if outside:
        lo, hi = ranges["range_deg"]
        print(f"alcpso: joint {ranges['worst_joint']!r} leaves its range [{lo:.4g}, {hi:.4g}] deg by "
              f"{ranges['outside_deg']:.3g} deg ([limits] position_deg)", file=sys.stderr)
    if not result.feasible or (refined is not None and not refined.met) or outside:
        return EXIT_INFEASIBLE
    return EXIT_OK
