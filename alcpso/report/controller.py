"""Notebook 10_controller: our minimum-time trajectory beside what a user would otherwise run.

The peers (``alcpso.peers.controllers``): ruckig, jerk-limited and stopping at each plan point, and toppra,
the time-optimal parameterisation of a spline through the plan points under velocity and acceleration
limits. Every trajectory is sampled at the same rate and checked against every limit, so the table
compares like with like: total time, the worst sample against each kind of limit, the peak jerk of
every joint and, when the task has a robot and a path, how far the tip strays from the path.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from ..models.samples import KINDS, check_samples, check_trajectory, read_csv
from ..peers import controllers
from ..schema import Environment

# label -> (library, how it is called); the order is the table's
PEERS: dict[str, tuple[str, Callable]] = {
    "ruckig": ("ruckig", lambda W, lim, grid: controllers.ruckig_trajectory(W, lim)),
    "ruckig, phase sync": ("ruckig", lambda W, lim, grid: controllers.ruckig_trajectory(W, lim, "phase")),
    "toppra": ("toppra", lambda W, lim, grid: controllers.toppra_trajectory(W, lim, "spline", grid)),
    "toppra, const. accel": ("toppra", lambda W, lim, grid: controllers.toppra_trajectory(W, lim, "const_accel", grid)),
}
STOPS = {"ruckig": True, "ruckig, phase sync": True, "toppra": False, "toppra, const. accel": False}
SHORT = {"velocity": "v", "acceleration": "a", "jerk": "jerk"}


def peer_trajectories(plan_points_deg, limits, grid: int = 1000,
                      log: Callable[[str], None] = print) -> dict[str, object]:
    """Every peer's trajectory through the plan points; a peer whose library is missing is one line.

    Parameters
    ----------
    plan_points_deg : array (joints, points)
    limits : alcpso.schema.Limits
    grid : int
        toppra's grid segments.
    log : callable
        Where the line about a missing library goes.

    Returns
    -------
    dict
        label -> trajectory (``alcpso.peers.controllers.Timed``), in the order of PEERS.

    Examples
    --------
    >>> from alcpso import load
    >>> from alcpso.task.waypoints import plan_points
    >>> env = load()
    >>> sorted(peer_trajectories(plan_points(env), env.limits, grid=100, log=lambda s: None))[0]
    'ruckig'
    """
    have = controllers.available()
    out, missing = {}, []
    for label, (library, make) in PEERS.items():
        if not have[library]:
            if library not in missing:
                missing.append(library)
                log(f"{library} is not installed, so its rows are left out: "
                    f"pip install \"alcpso[{controllers.EXTRA}]\"")
            continue
        out[label] = make(plan_points_deg, limits, grid)
    return out


def comparison_table(trajectories: Mapping[str, object], env: Environment, rate_hz: float = 1000.0):
    """A row per trajectory: total time, the worst sample against each limit, peak jerk per joint,
    path deviation (max, RMS, between which plan points) when the environment has a robot and a path.

    Ratios are the largest sampled |value| over its limit, for the joint where it is largest; the jerk
    also counts the acceleration's change between consecutive samples (``alcpso.models.samples.check_samples``).
    The first row is the reference of the ``time vs first %`` column.

    Parameters
    ----------
    trajectories : mapping
        label -> anything sampleable (Trajectory, controllers.Timed).
    env : Environment
        Its limits, and its robot and path for the deviation.
    rate_hz : float
        The sampling rate of every check.

    Returns
    -------
    pandas.DataFrame
        Indexed by label.

    Examples
    --------
    >>> from alcpso import load, TimeJerkProblem
    >>> env = load()
    >>> p = TimeJerkProblem.from_environment(env)
    >>> t = comparison_table({"initial": p.trajectory(p.uniform_start())}, env, rate_hz=100)
    >>> float(t.at["initial", "total time (s)"])
    60.0
    """
    import pandas as pd

    from ..task import accuracy

    rows = {}
    first = None
    for label, traj in trajectories.items():
        check = check_trajectory(traj, env.limits, rate_hz)
        first = traj.duration if first is None else first
        row = {"total time (s)": traj.duration, "time vs first %": 100.0 * (traj.duration - first) / first,
               "stops at plan points": STOPS.get(label, False)}
        for kind in KINDS:
            row[f"max {SHORT[kind]}/limit"] = float(check.ratio[kind].max())
        if "position" in check.ratio:            # |q - middle| over half the range: above 1 leaves it
            row["max |q - mid|/half range"] = float(check.ratio["position"].max())
        for j, value in enumerate(check.peak["jerk"]):
            row[f"peak jerk q{j + 1} (deg/s^3)"] = float(value)
        row["worst"] = check.worst
        deviation = accuracy.from_environment(env, traj, rate_hz=rate_hz)
        if deviation is not None:
            row["deviation max (mm)"] = deviation.max_mm
            row["deviation rms (mm)"] = deviation.rms_mm
            row["worst between plan points"] = f"{deviation.between[0]}-{deviation.between[1]}"
        rows[label] = row
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("trajectory")


def deviation_note(env: Environment) -> str | None:
    """The one line that says the path-deviation columns do not apply (joint-space only task)."""
    if env.robot is None or env.path is None:
        return (f"{env.source}: no [robot] and [path], a joint-space task: the path-deviation columns do "
                "not apply")
    return None


def comparison_figure(trajectories: Mapping[str, object], limits, samples: int = 4001, jerk_span: float = 4.0):
    """A row per trajectory, columns velocity, acceleration and jerk of every joint against time, with
    the limits dashed; jerk axes stop at ``jerk_span`` times the largest jerk limit (toppra's jerk is
    far beyond: the clipped peaks are written in the panel)."""
    from .figures import pyplot

    plt = pyplot()
    names = list(trajectories)
    fig, axes = plt.subplots(len(names), 3, figsize=(13, 2.3 * len(names) + 0.6), sharex=True,
                             squeeze=False, constrained_layout=True)
    t_end = max(traj.duration for traj in trajectories.values())
    bounds = (limits.velocity_deg_s, limits.acceleration_deg_s2, limits.jerk_deg_s3)
    labels = ("velocity (deg/s)", "acceleration (deg/s²)", "jerk (deg/s³)")
    for r, name in enumerate(names):
        traj = trajectories[name]
        t = np.linspace(0.0, traj.duration, samples)
        for c in range(3):
            ax = axes[r, c]
            y = traj(t, c + 1)
            for j in range(y.shape[1]):
                ax.plot(t, y[:, j], color=f"C{j}", lw=1.0, label=f"joint {j + 1}")
            b = float(np.max(bounds[c]))
            for j, bj in enumerate(bounds[c]):
                ax.axhline(bj, color="k" if np.allclose(bounds[c], b) else f"C{j}", ls="--", lw=0.8)
                ax.axhline(-bj, color="k" if np.allclose(bounds[c], b) else f"C{j}", ls="--", lw=0.8)
            if c == 2:
                peak = float(np.abs(y).max())
                if peak > jerk_span * b:
                    ax.set_ylim(-jerk_span * b, jerk_span * b)
                    ax.text(0.99, 0.95, f"clipped: peak {peak:.3g}", transform=ax.transAxes, ha="right",
                            va="top", fontsize=8)
                if isinstance(getattr(traj, "trajectory", None), controllers.RetimedPath):
                    ax.text(0.99, 0.05, "+ steps of acceleration at every gridpoint (jerk unbounded there)",
                            transform=ax.transAxes, ha="right", va="bottom", fontsize=8)
            ax.set_xlim(0.0, t_end)
            ax.grid(alpha=0.3)
            if r == 0:
                ax.set_title(labels[c])
            if r == len(names) - 1:
                ax.set_xlabel("t (s)")
        axes[r, 0].set_ylabel(f"{name}\n{traj.duration:.2f} s", fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="lower left")
    return fig


def tip_figure(trajectories: Mapping[str, object], env: Environment, rate_hz: float = 200.0):
    """The desired path and every trajectory's tip (the first two coordinates), and the tip's distance
    from the path against the fraction of each trajectory's duration; None without a robot and a path."""
    from ..task import accuracy
    from .figures import pyplot

    if env.robot is None or env.path is None:
        return None
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5), constrained_layout=True)
    first = True
    for k, (name, traj) in enumerate(trajectories.items()):
        d = accuracy.from_environment(env, traj, rate_hz=rate_hz)
        if first:
            from ..models import paths, robot

            arm = robot.from_environment(env.robot)
            start_tip = arm.forward(np.deg2rad(np.asarray(env.robot.start_deg)))
            curve = paths.from_environment(env.path, start_tip).dense(721)
            ax1.plot(curve[:, 0], curve[:, 1], color="0.6", lw=5, alpha=0.5, label="desired path")
            first = False
        ax1.plot(d.tip_mm[:, 0], d.tip_mm[:, 1], color=f"C{k}", lw=1.1, label=name)
        ax2.plot(d.times / traj.duration, d.distance_mm, color=f"C{k}", lw=1.1,
                 label=f"{name}: max {d.max_mm:.1f} mm")
    ax1.set_aspect("equal")
    ax1.set_xlabel("x (mm)")
    ax1.set_ylabel("y (mm)")
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8)
    ax2.set_xlabel("fraction of the trajectory's duration")
    ax2.set_ylabel("distance of the tip from the path (mm)")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    return fig


def csv_line(path, limits) -> str:
    """One line on a controller file: how many samples at what rate, and the worst against its limit."""
    t, samples = read_csv(path)
    check = check_samples(t, samples, limits)
    verdict = "no sample exceeds a limit" if not check.exceeded() else (
        f"over by {100 * (check.worst_ratio - 1):.2g} %")
    return (f"{path}: {check.samples} samples at {check.rate_hz:.0f} Hz over {t[-1]:.3f} s; worst sample "
            f"{check.worst} at {check.worst_ratio:.6f} of its limit ({verdict})")


def torque_note(env: Environment, dynamics) -> str | None:
    """The one line that says why the torque comparison does not apply to this task, else None."""
    if dynamics is None:
        return (f"{env.source}: the arm has no inertias (a URDF arm with <inertial> data is needed), so the "
                "torque comparison with toppra does not apply")
    if env.limits.torque_nm is None:
        return f"{env.source}: no [limits] torque_nm, so the torque comparison with toppra does not apply"
    return None


def torque_trajectories(ours: Mapping[str, object], plan_points_deg, env: Environment, dynamics,
                        grid: int = 1000, log: Callable[[str], None] = print) -> dict[str, object]:
    """Ours, toppra under velocity and acceleration limits, and toppra with its ``JointTorqueConstraint``
    at the task's ``torque_nm`` as well; toppra's rows are left out (one line) when it is missing."""
    out = dict(ours)
    if not controllers.available()["toppra"]:
        log(f"toppra is not installed, so its rows are left out: pip install \"alcpso[{controllers.EXTRA}]\"")
        return out
    out["toppra (v, a)"] = controllers.toppra_trajectory(plan_points_deg, env.limits, "spline", grid)
    out["toppra (v, a, torque)"] = controllers.toppra_trajectory(
        plan_points_deg, env.limits, "spline", grid, dynamics=dynamics, torque_nm=env.limits.torque_nm)
    return out


def torque_table(trajectories: Mapping[str, object], env: Environment, dynamics, rate_hz: float = 1000.0):
    """A row per trajectory, every number from its samples at ``rate_hz``: total time, peak jerk, peak
    torque (N m) and the largest |τ| over its limit with its joint, the worst v, a and jerk ratios, and
    the torque rate's where the task limits it.

    Examples
    --------
    >>> from alcpso import TimeJerkProblem
    >>> from alcpso.task import problems
    >>> env = problems.task("ur5_torque")                               # doctest: +SKIP
    >>> p = TimeJerkProblem.from_environment(env)                       # doctest: +SKIP
    >>> torque_table({"initial": p.trajectory(p.uniform_start())}, env, p.dynamics, 100)  # doctest: +SKIP
    """
    import pandas as pd

    from ..models.dynamics import along

    rows = {}
    for label, traj in trajectories.items():
        t, s = traj.sample(rate_hz)
        check = check_samples(t, {**s, "torque": along(dynamics, s)}, env.limits)
        peak, ratio = check.peak["torque"], check.ratio["torque"]
        j = int(np.argmax(ratio))
        row = {"total time (s)": traj.duration, "peak jerk (deg/s^3)": float(check.peak["jerk"].max()),
               "max jerk/limit": float(check.ratio["jerk"].max()),
               "max v/limit": float(check.ratio["velocity"].max()),
               "max a/limit": float(check.ratio["acceleration"].max()),
               "peak torque (N m)": float(peak.max()), "max torque/limit": float(ratio[j]),
               "worst torque joint": f"q{j + 1}"}
        if "torque_rate" in check.ratio:
            row["max torque rate/limit"] = float(check.ratio["torque_rate"].max())
        for k, value in enumerate(peak):
            row[f"peak |tau| q{k + 1} (N m)"] = float(value)
        rows[label] = row
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("trajectory")
