"""Notebook 15's tables and figures: a real arm's limits as its files state them, a sweep of K_T, and its
joint positions against their ranges."""

from __future__ import annotations

import math

import numpy as np

from ..schema import Environment


def robot_task(env: Environment, fallback: str | None = "panda_rectangle"):
    """``env`` when its arm is a URDF arm, else the shipped task ``fallback`` (None: None); and a line saying
    why ``env`` was not used (None when it was).

    Examples
    --------
    >>> import alcpso
    >>> task, why = robot_task(alcpso.load(), "ur5_polyline")     # the paper's planar arm has no URDF
    >>> task.robot.model, why.split(": ")[1].split(" (")[0]
    ('urdf', 'not a URDF arm')
    """
    if env.robot is not None and env.robot.model == "urdf":
        return env, None
    why = f"{env.source}: not a URDF arm ([robot] model = {env.robot.model if env.robot else 'none'})"
    if fallback is None:
        return None, why
    from ..task import problems

    return problems.task(fallback), f"{why}; the shipped task {fallback} (data/problems/{fallback}.toml) runs instead"


def limits_table(env: Environment, names):
    """A row per joint: its range and its velocity, acceleration, jerk, torque and torque-rate limits, in
    degrees and in the robot's own SI units."""
    import pandas as pd

    lim = env.limits
    rows = {}
    for j, name in enumerate(names):
        lo, hi = lim.position_deg[j] if lim.position_deg is not None else (-math.inf, math.inf)
        rows[name] = {"lower (deg)": lo, "upper (deg)": hi, "V (deg/s)": lim.velocity_deg_s[j],
                      "A (deg/s^2)": lim.acceleration_deg_s2[j], "J (deg/s^3)": lim.jerk_deg_s3[j],
                      "V (rad/s)": math.radians(lim.velocity_deg_s[j]),
                      "A (rad/s^2)": math.radians(lim.acceleration_deg_s2[j]),
                      "J (rad/s^3)": math.radians(lim.jerk_deg_s3[j]),
                      "torque (N m)": lim.torque_nm[j] if lim.torque_nm is not None else math.nan,
                      "torque rate (N m/s)": lim.torque_rate_nm_s[j] if lim.torque_rate_nm_s is not None else math.nan}
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("joint")


def sweep_table(runs, names, dynamics=None, rate_hz: float = 1000.0):
    """A row per K_T of ``runs`` ({K_T: (problem, result)}): alpha, total time, jerk integral, the verdict, and
    from samples at ``rate_hz``: the least margin to a joint range (deg, and which joint) and the peak torque
    over its limit."""
    import pandas as pd

    from ..models.dynamics import along
    from ..models.samples import check_samples

    rows = {}
    for k_t, (problem, result) in runs.items():
        t, s = problem.trajectory(result.h).sample(rate_hz)
        row = {"alpha": problem.alpha, "total time (s)": result.total_time, "jerk integral": result.jerk_integral,
               "max violation": result.max_violation, "plan points": problem.waypoints.shape[1]}
        if problem.limits.position_deg is not None:
            lo, hi = np.asarray(problem.limits.position_deg, float).T
            margin = np.minimum(hi - s["position"], s["position"] - lo).min(axis=0)
            j = int(np.argmin(margin))
            row["least range margin (deg)"], row["at joint"] = float(margin[j]), names[j]
        lim = problem.limits
        if dynamics is not None and (lim.torque_nm is not None or lim.torque_rate_nm_s is not None):
            check = check_samples(t, {**s, "torque": along(dynamics, s)}, lim)
            for kind in ("torque", "torque_rate"):
                if kind in check.ratio:
                    row[f"max {kind.replace('_', ' ')}/limit"] = float(check.ratio[kind].max())
        rows[f"{k_t:g}"] = row
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("K_T")


def ranges_figure(trajectories, env: Environment, names, samples: int = 2001):
    """Each joint's position over normalised time for every trajectory, inside its range (shaded outside)."""
    from .figures import pyplot

    plt = pyplot()
    N = len(names)
    cols = min(N, 4)
    rows = -(-N // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.4 * rows), squeeze=False, sharex=True)
    ranges = env.limits.position_deg
    for j, ax in enumerate(axes.flat):
        if j >= N:
            ax.set_visible(False)
            continue
        for label, traj in trajectories.items():
            t = np.linspace(0.0, traj.duration, samples)
            ax.plot(t / traj.duration, traj(t, 0)[:, j], label=label, lw=1.2)
        if ranges is not None and all(math.isfinite(x) for x in ranges[j]):
            lo, hi = ranges[j]
            span = hi - lo
            ax.axhspan(hi, hi + 0.05 * span, color="0.85")
            ax.axhspan(lo - 0.05 * span, lo, color="0.85")
            ax.axhline(hi, color="0.4", lw=0.8)
            ax.axhline(lo, color="0.4", lw=0.8)
        ax.set_title(names[j], fontsize=9)
        ax.set_xlabel("t / duration")
        ax.set_ylabel("deg")
    axes.flat[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def sweep_figure(table):
    """Total time against jerk integral along the sweep of K_T (log scale), each point labelled by K_T."""
    from .figures import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.0, 3.6))
    ax.plot(table["total time (s)"], table["jerk integral"], "o-")
    for k_t, row in table.iterrows():
        ax.annotate(f"K_T = {k_t}", (row["total time (s)"], row["jerk integral"]), textcoords="offset points",
                    xytext=(5, 5), fontsize=8)
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("total time (s)")
    ax.set_ylabel("jerk integral (deg^2/s^5)")
    fig.tight_layout()
    return fig
