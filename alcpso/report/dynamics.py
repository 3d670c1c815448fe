"""Notebook 12_dynamics: the planned trajectory run in MuJoCo, its tables and figures.

The runs are ``alcpso.peers.simulation`` (``simulate`` for the tracking on the rigid model, ``vibration``
for the payload on springs at several weightings); here they become the tables the notebook writes and
the figures it saves. pandas and matplotlib are imported inside the functions.
"""

from __future__ import annotations

import numpy as np

from .figures import pyplot
from .tables import kt_label


def _joint_names(run) -> list[str]:
    return [f"q{j + 1}" for j in range(run.desired.shape[1])]


def tracking_table(run, inverse_gap):
    """How closely the PD loop plus feed-forward follows the plan, and how far MuJoCo's inverse dynamics
    is from ours: one row per joint, so a joint that the model gets wrong stands out.

    Parameters
    ----------
    run : alcpso.peers.simulation.Run
        The trajectory executed on the rigid model.
    inverse_gap : array (joints,)
        Max |mj_inverse - RNEA| per joint, N m (``alcpso.peers.simulation.inverse_gap``).

    Returns
    -------
    pandas.DataFrame
        Indexed by joint (``q1``, ``q2``, ...): tracking errors in degrees, torques in N m.

    Examples
    --------
    >>> import numpy as np
    >>> from alcpso.peers.simulation import Run
    >>> t = np.arange(3) * 1e-3
    >>> run = Run(t, np.zeros((3, 1)), np.full((3, 1), 0.5), np.ones((3, 1)), np.ones((3, 1)), 2e-3)
    >>> float(tracking_table(run, np.array([1e-9])).at["q1", "max |error| (deg)"])
    0.5
    """
    import pandas as pd

    track, gap = run.tracking(), run.torque_gap()
    return pd.DataFrame({"max |error| (deg)": track["max"], "rms error (deg)": track["rms"],
                         "peak |planned tau| (N m)": np.abs(run.planned).max(axis=0),
                         "max |applied - planned| (N m)": gap["max"],
                         "rms applied - planned (N m)": gap["rms"],
                         "max |mj_inverse - RNEA| (N m)": inverse_gap},
                        index=pd.Index(_joint_names(run), name="joint"))


def tracking_figure(run):
    """The tracking error and the applied torques against the planned ones over time, per joint: where
    along the motion the loop has work to do.

    Parameters
    ----------
    run : alcpso.peers.simulation.Run
        The trajectory executed on the rigid model.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5), constrained_layout=True)
    for j, name in enumerate(_joint_names(run)):
        axes[0].plot(run.times, run.error_deg[:, j], color=f"C{j}", lw=1, label=name)
        axes[1].plot(run.times, run.applied[:, j], color=f"C{j}", lw=1, label=f"{name} applied")
        axes[1].plot(run.times, run.planned[:, j], color=f"C{j}", lw=2.5, alpha=0.3)
    for ax in axes:
        ax.axvline(run.duration, color="k", ls=":", lw=0.8)
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("tracking error (deg)")
    axes[1].set_ylabel("torque (N m): applied (thin), planned (wide)")
    axes[0].legend(fontsize=7)
    return fig


def vibration_table(rows):
    """The residual vibration beside the jerk integral, one row per weighting: the paper's claim (less
    jerk, less vibration) as numbers.

    Parameters
    ----------
    rows : list of dict
        The rows of ``alcpso.peers.simulation.vibration``, each with its ``K_T``.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``weighting`` (``kt_1``, ``kt_0.5``, ...; a repeated K_T keeps its last row).

    Examples
    --------
    >>> t = vibration_table([{"K_T": 1.0, "residual rms (mm)": 0.3}, {"K_T": 0.0, "residual rms (mm)": 1e-4}])
    >>> list(t.index), t.index.name
    (['kt_1', 'kt_0'], 'weighting')
    """
    import pandas as pd

    by_label = {kt_label(row["K_T"]): row for row in rows}
    return pd.DataFrame.from_dict(by_label, orient="index").rename_axis("weighting")


def vibration_figure(runs, table):
    """The payload's deflection after the motion ends at each weighting, and its residual RMS against
    the jerk integral (log-log): what the smoother trajectories buy.

    Parameters
    ----------
    runs : dict
        K_T -> ``alcpso.peers.simulation.Run`` with the flexible payload.
    table : pandas.DataFrame
        ``vibration_table`` of the same runs.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5), constrained_layout=True)
    for k, (kt, sim) in enumerate(runs.items()):
        d = np.linalg.norm(sim.deflection, axis=1)
        axes[0].plot(sim.times - sim.duration, d, color=f"C{k}", lw=1, label=f"K_T = {kt:g}")
    axes[0].axvline(0.0, color="k", ls=":", lw=0.8)
    axes[0].set_xlabel("t - end of the motion (s)")
    axes[0].set_ylabel("payload deflection about equilibrium (mm)")
    axes[0].set_yscale("symlog", linthresh=1e-3)
    axes[0].legend(fontsize=8)
    x, y = table["jerk integral"].to_numpy(float), table["residual rms (mm)"].to_numpy(float)
    axes[1].loglog(np.maximum(x, 1e-12), np.maximum(y, 1e-12), "o-")
    for label, xi, yi in zip(table["K_T"], x, y):
        axes[1].annotate(f"K_T = {label:g}", (max(xi, 1e-12), max(yi, 1e-12)), fontsize=8)
    axes[1].set_xlabel("jerk integral (deg² s⁻⁵)")
    axes[1].set_ylabel("residual vibration rms (mm)")
    for ax in axes:
        ax.grid(alpha=0.3)
    return fig
