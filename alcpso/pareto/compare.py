"""Ours against NSGA-II on several tasks: each task's front, NSGA-II at multiples of its evaluations, the
best-known front of everything computed, and the indicators' table (notebook 11, benchmarks/pareto.py)."""

from __future__ import annotations

import builtins
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..base.errors import InputError
from ..base.progress import reporter
from ..schema import Environment
from .front import DEFAULT_POINTS, anchors, front, resolve
from .indicators import PARETO_EXTRA, best_known_front, nondominated, quality, require_pymoo
from .nsga2 import nsga2


def compare(tasks: Mapping[str, Environment], points: int = DEFAULT_POINTS, method: str = "sqp",
            nsga_factors=(1,), best_points: int | None = None, map: Callable = builtins.map,
            seed: int | None = None, pop_size: int = 100,
            progress: Callable[[str], None] | None = None) -> dict[str, dict[str, Any]]:
    """Per task: our front, NSGA-II at ``nsga_factors`` times its evaluations, and their quality.

    Our fronts run one task after the other (each spread over ``map``); then every NSGA-II run of every
    task goes through ``map`` at once (each run is one call). The best-known front is the
    non-dominated union of everything computed for the task, and of a denser epsilon front of
    ``best_points`` points when given (so that our front is measured against more than its own
    points; the quality table shows it too, without the anchors in its evaluations). Returns
    {task: dict} with ``front`` (all our points, a DataFrame), ``dense`` (or None), ``nsga``
    ({factor: record of ``nsga2``}), ``evaluations`` (ours: points and anchors), ``best_known``
    (T, J) and ``quality`` (``quality``'s table).

    Examples
    --------
    >>> import alcpso
    >>> from alcpso.pareto import compare
    >>> out = compare({"paper": alcpso.load()}, points=3, nsga_factors=(), map=map)
    >>> list(out["paper"]["quality"].index)
    ['ours']
    """
    say = reporter(progress, __name__)
    out: dict[str, dict[str, Any]] = {}
    for name, env in tasks.items():
        s = env.seeds.default if seed is None else int(seed)
        a = anchors(env, map, s, progress=say)
        df = front(env, points, method, map, s, progress=say, anchor_records=a)
        dense = None
        if best_points:
            dense = front(env, best_points, "sqp", map, s, schemes=["epsilon"], progress=say,
                          anchor_records=a)
        out[name] = {"front": df, "dense": dense, "nsga": {}, "seed": s,
                     "evaluations": int(df["nfev"].sum()) + df.attrs["anchor_nfev"]}
    factors = [int(f) for f in nsga_factors]
    if factors:
        try:
            require_pymoo()
        except InputError:
            say(f"pareto  {PARETO_EXTRA}; NSGA-II is left out")
            factors = []
    if factors:
        jobs = [(name, f) for name in tasks for f in factors]
        t0 = time.perf_counter()
        runs = resolve(map(nsga2, [tasks[n] for n, _ in jobs], [f * out[n]["evaluations"] for n, f in jobs],
                            [out[n]["seed"] for n, _ in jobs], [pop_size] * len(jobs)))
        for (name, f), r in zip(jobs, runs):
            out[name]["nsga"][f] = r
        say(f"pareto  {len(jobs)} NSGA-II runs ({', '.join(f'{f}x' for f in factors)} our evaluations): "
            f"{time.perf_counter() - t0:.1f} s")
    for r in out.values():
        ours = nondominated(r["front"])
        fronts = {"ours": (ours["total_time"].to_numpy(), ours["jerk_integral"].to_numpy())}
        counts = {"ours": r["evaluations"]}
        for f, run in r["nsga"].items():
            fronts[f"NSGA-II {f}x"] = (np.array(run["total_time"]), np.array(run["jerk_integral"]))
            counts[f"NSGA-II {f}x"] = run["nfev"]
        if r["dense"] is not None:
            d = nondominated(r["dense"])
            label = f"ours, {len(r['dense'])} epsilon points"
            fronts[label] = (d["total_time"].to_numpy(), d["jerk_integral"].to_numpy())
            counts[label] = int(r["dense"]["nfev"].sum())
        pool = list(fronts.values())
        r["best_known"] = best_known_front(*pool)
        r["quality"] = None
        try:
            r["quality"] = quality(fronts, r["best_known"], counts)
        except InputError:
            say(f"pareto  no hypervolume or IGD: {PARETO_EXTRA}")
    return out
