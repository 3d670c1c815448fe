"""The benchmark suite of time-jerk tasks, and random tasks of any size.

The suite's tasks are ordinary environment files under the shipped ``data/problems/`` (each says at
its top where it comes from; ``data/problems/README.md`` lists them). ``random_task`` builds a task of
any size from a seed: smooth random plan points and per-joint limits that the uniform start satisfies
but the optimum presses against.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import schema
from ..base import resources
from ..base.errors import InputError
from ..models import spline
from . import environment

# Random tasks: the nominal duration per interval (s), the range of the per-joint limit factors
# (limit = factor x the uniform nominal trajectory's peak), and T_m as a multiple of the nominal time.
NOMINAL_INTERVAL_S = 1.0
LIMIT_FACTORS = (0.55, 0.9)
TIME_FACTOR = 2.0


# Dense tasks (hundreds to a thousand intervals): the large-scale path's, certified by IPOPT
# (benchmarks/best_known.py --dense). suite() leaves them out unless asked, so that what loops over the
# suite (tests, 08_benchmark_suite, SLSQP's best-known) stays fast.
DENSE = ("circle_193", "circle_385", "circle_999", "random_6x200")
# Real arms whose tasks take seconds (a 7-joint Panda refining its plan to a path tolerance): left out of
# suite() too unless asked; benchmarks/robot_tasks.py and tests/test_robot_tasks.py run them.
ROBOTS = ("panda_rectangle",)


def suite(dense: bool = False, robots: bool = False) -> list[Path]:
    """The suite's task files, sorted by name.

    Parameters
    ----------
    dense : bool
        Include the DENSE tasks (hundreds of intervals).
    robots : bool
        Include the ROBOTS tasks (real arms, seconds each).

    Returns
    -------
    list of pathlib.Path
        Every ``*.toml`` under the shipped ``data/problems/`` (the DENSE and ROBOTS ones only if asked).

    Examples
    --------
    >>> from alcpso.task import problems
    >>> "paper" in [p.stem for p in problems.suite()]
    True
    """
    skip = (() if dense else DENSE) + (() if robots else ROBOTS)
    return sorted(p for p in resources.data("problems").glob("*.toml") if p.stem not in skip)


def task(name: str) -> schema.Environment:
    """One suite task by its file stem (``"paper"``, ``"circle_25"``, ...), loaded and validated.

    Parameters
    ----------
    name : str
        The file's stem, as listed by ``suite()``.

    Returns
    -------
    alcpso.schema.Environment

    Examples
    --------
    >>> from alcpso.task import problems
    >>> problems.task("five_joint").joints
    5
    """
    files = {p.stem: p for p in suite(dense=True, robots=True)}
    if name not in files:
        raise InputError(f"unknown suite task {name!r} (known: {', '.join(files)})")
    return environment.load(files[name])


def random_raw(joints: int, points: int, seed: int) -> dict:
    """The TOML document (as a dict) of ``random_task``; ``to_toml`` writes it as a file."""
    if isinstance(joints, bool) or not isinstance(joints, (int, np.integer)) or joints < 1:
        raise InputError(f"joints must be a whole number >= 1, got {joints!r}")
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise InputError(f"points must be a whole number >= 2 (plan points, ends included), got {points!r}")
    rng = np.random.default_rng(seed)
    joints, points = int(joints), int(points)
    # Smooth rows: a few low harmonics of the path parameter with 1/k amplitudes, plus an offset.
    s = np.linspace(0.0, 1.0, points)
    harmonics = 3
    k = np.arange(1, harmonics + 1)
    amp = rng.uniform(10.0, 60.0, size=(joints, 1)) * rng.uniform(0.3, 1.0, size=(joints, harmonics)) / k
    phase = rng.uniform(0.0, 2.0 * np.pi, size=(joints, harmonics))
    offset = rng.uniform(-90.0, 90.0, size=(joints, 1))
    wave = (amp[:, :, None] * np.sin(np.pi * k[None, :, None] * s[None, None, :] + phase[:, :, None])).sum(axis=1)
    W = np.round(offset + wave, 2)
    # Limits: a fraction of the peaks of the uniform trajectory of nominal duration; the uniform start
    # h_i = T_m / n (TIME_FACTOR times slower: peaks / 2, / 4, / 8) then satisfies them.
    n = points + 1
    k_nom = spline.solve(np.full((1, n), NOMINAL_INTERVAL_S), W)
    v, a, j, _ = k_nom.extrema()
    factors = rng.uniform(*LIMIT_FACTORS, size=(3, joints))
    limits = [_round_sig(peak[0] * f) for peak, f in zip((v, a, j), factors)]
    # alpha: the two terms of f equal at the uniform start (N T_m = alpha * jerk integral), so that
    # K_T = 0.5 weighs a real trade-off rather than one term alone.
    t_m = TIME_FACTOR * NOMINAL_INTERVAL_S * n
    jerk_integral = spline.solve(np.full((1, n), t_m / n), W).extrema()[3][0]
    alpha = _round_sig(np.array([joints * t_m / jerk_integral]))[0]
    return {
        "waypoints": {"source": "table", "joints_deg": W.tolist()},
        "limits": {"velocity_deg_s": limits[0], "acceleration_deg_s2": limits[1], "jerk_deg_s3": limits[2],
                   "total_time_s": float(t_m)},
        "objective": {"alpha": alpha, "k_t": [1.0, 0.5, 0.0]},
    }


def random_task(joints: int, points: int, seed: int) -> schema.Environment:
    """A feasible but tight task of any size, a pure function of (joints, points, seed).

    Each joint's plan points are a sum of three low harmonics with random amplitudes and phases
    (rounded to 0.01 degree). Each per-joint limit is a random fraction (0.55 to 0.9) of the peak of
    the uniform trajectory with 1 s per interval, and T_m is twice that duration: the paper's uniform
    start h_i = T_m / n is feasible, while the time-optimal trajectory is held by the limits.

    Parameters
    ----------
    joints : int
        Number of joints (rows of plan points), >= 1.
    points : int
        Plan points per joint, ends included, >= 2 (the spline has points + 1 intervals).
    seed : int
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    alcpso.schema.Environment
        With K_T weightings 1, 0.5 and 0.

    Examples
    --------
    >>> from alcpso.task import problems
    >>> from alcpso.task.problem import TimeJerkProblem
    >>> env = problems.random_task(6, 10, seed=1)
    >>> p = TimeJerkProblem.from_environment(env)
    >>> bool(p.evaluate(p.uniform_start()).max_violation[0] == 0.0)
    True
    """
    raw = random_raw(joints, points, seed)
    return environment.from_dict(raw, source=f"alcpso.task.problems.random_task({joints}, {points}, seed={seed})")


def to_toml(raw: dict, header: str = "") -> str:
    """A task document as TOML text (sections and keys in order), with ``header`` as a comment."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()] + ([""] if header else [])
    for section, table in raw.items():
        lines.append(f"[{section}]")
        for key, value in table.items():
            if isinstance(value, list) and value and isinstance(value[0], list):
                lines.append(f"{key} = [")
                lines += [f"    [{', '.join(_num(x) for x in row)}]," for row in value]
                lines.append("]")
            elif isinstance(value, list):
                lines.append(f"{key} = [{', '.join(_num(x) for x in value)}]")
            elif isinstance(value, str):
                lines.append(f'{key} = "{value}"')
            else:
                lines.append(f"{key} = {_num(value)}")
        lines.append("")
    return "\n".join(lines)


def _num(x) -> str:
    x = float(x)
    return repr(x) if x != int(x) or abs(x) >= 1e15 else f"{x:.1f}"


def _round_sig(x: np.ndarray, digits: int = 3) -> list[float]:
    """Round down to ``digits`` significant digits (down keeps the uniform start feasible)."""
    out = []
    for v in np.asarray(x, dtype=float):
        if v <= 0:
            raise InputError("a random task has a joint at rest (zero peak); use another seed")
        e = 10.0 ** (math.floor(math.log10(v)) - digits + 1)
        out.append(float(round(math.floor(v / e) * e, 10)))
    return out


def read_best_known_rows() -> list[dict]:
    """The rows of the shipped ``data/problems/best_known.csv`` (comment lines skipped)."""
    import csv

    path = resources.data("problems", "best_known.csv")
    with open(path, newline="") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def best_known_objectives() -> dict[tuple[str, float], float]:
    """The certified best-known objective per (task, K_T) of the suite, from ``data/problems/best_known.csv``.

    The file was made by a thorough multi-start SQP with exact gradients (its first line gives the
    command: ``benchmarks/best_known.py``), so benchmarks and tests never recompute it.

    Returns
    -------
    dict
        {(task stem, K_T): objective}.

    Examples
    --------
    >>> from alcpso.task import problems
    >>> round(problems.best_known_objectives()[("paper", 1.0)], 4)
    79.7703
    """
    return {(r["task"], float(r["k_t"])): float(r["objective"]) for r in read_best_known_rows()}
