"""Throughput of ``problem.evaluate`` against what a user would write instead: a loop over particles.

The peer, ``loop_cubicspline``, computes exactly what ``problem.evaluate`` computes, one particle at a
time, with scipy.interpolate.CubicSpline and no code of ours: for each particle it builds ONE clamped
spline (zero end velocities) through all n + 1 knots for N + 2 right-hand sides - the N joints with
the virtual knots provisionally at their neighbouring plan points, and two unit columns, one per
virtual knot. A spline is linear in its knot values, so the two end accelerations of these columns
give a 2x2 system per joint whose solution places the virtual knots where the end accelerations
vanish; the joints' coefficients are then combined from the columns. Objective, jerk integral and the
exact maxima of |v| (ends and interior vertex), |a| (knots) and |jerk| follow from the piecewise
cubic's coefficients. ``check_peer`` confirms the loop and the vectorised evaluation agree, so the
ratio compares like with like. A second peer, ``loop_evaluate``, calls our own evaluate one particle
at a time: it isolates the cost of per-call overhead from the cost of the spline itself.
"""

from __future__ import annotations

import cProfile
import io
import pstats
import statistics

import numpy as np
from common import best_of, log
from scipy.interpolate import CubicSpline

from alcpso.models import spline
from alcpso.solvers.space import uniform_on_simplex
from alcpso.task.problem import TimeJerkProblem


def loop_cubicspline(problem: TimeJerkProblem, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(P,) objective and (P, 3N + 1) constraints, particle by particle with CubicSpline."""
    W = problem.waypoints
    N, K = W.shape
    n = K + 1
    bounds = np.concatenate([problem.limits.velocity_deg_s, problem.limits.acceleration_deg_s2,
                             problem.limits.jerk_deg_s3])
    Y = np.zeros((n + 1, N + 2))                       # knot values, the same for every particle
    Y[0, :N], Y[1, :N] = W[:, 0], W[:, 0]
    Y[2:n - 1, :N] = W[:, 1:-1].T
    Y[n - 1, :N], Y[n, :N] = W[:, -1], W[:, -1]
    Y[1, N] = 1.0
    Y[n - 1, N + 1] = 1.0
    clamped = ((1, np.zeros(N + 2)), (1, np.zeros(N + 2)))          # zero velocity at both ends
    f = np.empty(len(H))
    g = np.empty((len(H), 3 * N + 1))
    for p, h in enumerate(H):
        t = np.concatenate([[0.0], np.cumsum(h)])
        c = CubicSpline(t, Y, bc_type=clamped).c             # (4, n, N + 2)
        a0 = 2.0 * c[1, 0]                                                  # acceleration at t_0
        an = 6.0 * c[0, -1] * h[-1] + 2.0 * c[1, -1]                        # acceleration at t_n
        A = np.array([[a0[N], a0[N + 1]], [an[N], an[N + 1]]])
        shift = np.linalg.solve(A, -np.stack([a0[:N], an[:N]]))             # (2, N) virtual-knot moves
        cj = c[:, :, :N] + c[:, :, N:N + 1] * shift[0] + c[:, :, N + 1:N + 2] * shift[1]
        hh = h[:, None]
        jerk = 6.0 * cj[0]                                                  # (n, N)
        M = 2.0 * cj[1]                                                     # left-end accelerations
        v0 = cj[2]
        v1 = 3.0 * cj[0] * hh * hh + 2.0 * cj[1] * hh + cj[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = -cj[1] / (3.0 * cj[0])
            inside = (cj[0] != 0.0) & (s > 0.0) & (s < hh)
            v_star = np.where(inside, cj[2] - cj[1] * cj[1] / (3.0 * cj[0]), 0.0)
        v_max = np.maximum(np.maximum(np.abs(v0), np.abs(v1)), np.abs(v_star)).max(axis=0)
        a_end = np.abs(6.0 * cj[0, -1] * h[-1] + 2.0 * cj[1, -1])
        a_max = np.maximum(np.abs(M).max(axis=0), a_end)
        j_max = np.abs(jerk).max(axis=0)
        total = h.sum()
        jerk_integral = float((jerk * jerk * hh).sum())
        f[p] = problem.k_t * N * total + problem.alpha * (1.0 - problem.k_t) * jerk_integral
        g[p, :3 * N] = np.concatenate([v_max, a_max, j_max]) - bounds
        g[p, -1] = total - problem.limits.total_time_s
    return f, g


def loop_evaluate(problem: TimeJerkProblem, H: np.ndarray) -> None:
    """Our vectorised evaluate, called on one particle at a time (the per-call overhead peer)."""
    for h in H:
        problem.evaluate(h[None, :])


def check_peer(problem: TimeJerkProblem, H: np.ndarray) -> tuple[float, float]:
    """Largest relative differences (objective, constraints) between the CubicSpline loop and evaluate."""
    e = problem.evaluate(H)
    f, g = loop_cubicspline(problem, H)
    df = float(np.max(np.abs(f - e.objective) / np.maximum(1.0, np.abs(e.objective))))
    dg = float(np.max(np.abs(g - e.g) / np.maximum(1.0, np.abs(e.g))))
    return df, dg


def swarm(problem: TimeJerkProblem, P: int, seed: int) -> np.ndarray:
    """P interval vectors uniform on the simplex sum(h) <= T_m: the points a solver actually visits."""
    rng = np.random.default_rng(seed)
    return uniform_on_simplex(rng, P, problem.intervals, problem.limits.total_time_s, lo=0.01)


def measure(problem: TimeJerkProblem, sizes=(40, 400, 4000), seed: int = 0, k: int = 5,
            loop_k: int = 3, loop_max: int = 4000, rounds: int = 3) -> dict:
    """Particle-evaluations per second, vectorised and looped, per swarm size.

    The vectorised timings go round the sizes ``rounds`` times (best of k each time, best over the
    rounds), so that a burst of load from other processes cannot spoil one size's figure alone.
    """
    swarms = {P: swarm(problem, P, seed) for P in sizes}
    vec: dict[int, list] = {P: [] for P in sizes}
    for _ in range(rounds):
        for P in sizes:
            H = swarms[P]
            vec[P].append(best_of(lambda H=H: problem.evaluate(H), k=k))
    rows = []
    for P in sizes:
        best = min(t.best for t in vec[P])
        median = statistics.median(t.median for t in vec[P])
        cpu = min(t.cpu for t in vec[P])
        Hl = swarms[P][:min(P, loop_max)]
        cs = best_of(lambda Hl=Hl: loop_cubicspline(problem, Hl), k=loop_k, min_repeat_s=0.02)
        ev = best_of(lambda Hl=Hl: loop_evaluate(problem, Hl), k=loop_k, min_repeat_s=0.02)
        row = {"P": P, "vec_rate": P / best, "vec_rate_median": P / median, "vec_rate_cpu": P / cpu,
               "vec_call_s": best, "vec_call_cpu_s": cpu, "cs_rate": len(Hl) / cs.best,
               "cs_rate_cpu": len(Hl) / cs.cpu, "ev_rate": len(Hl) / ev.best, "ev_rate_cpu": len(Hl) / ev.cpu,
               "loop_particles": len(Hl)}
        rows.append(row)
        log(f"throughput P={P}: evaluate {row['vec_rate']:,.0f}/s (CPU {row['vec_rate_cpu']:,.0f}/s), "
            f"CubicSpline loop {row['cs_rate']:,.0f}/s, evaluate-per-particle loop {row['ev_rate']:,.0f}/s")
    df, dg = check_peer(problem, swarm(problem, 200, seed + 1))
    return {"rows": rows, "peer_diff": (df, dg), "rounds": rounds, "k": k}


def stages(problem: TimeJerkProblem, P: int = 400, seed: int = 0, k: int = 7) -> list[tuple[str, float, float]]:
    """Where one evaluate at swarm size P spends its time: (stage, best wall, CPU) per stage."""
    H = swarm(problem, P, seed)
    knots = spline.solve(H, problem.waypoints)
    parts = [("problem.check_h (validation)", lambda: problem.check_h(H)),
             ("spline.solve (Thomas algorithm over the 7 interior knots)", lambda: spline.solve(H, problem.waypoints)),
             ("Knots.extrema (maxima of abs. velocity, acceleration, jerk; jerk integral)", knots.extrema),
             ("evaluate, total", lambda: problem.evaluate(H))]
    out = []
    for name, fn in parts:
        t = best_of(fn, k=k)
        out.append((name, t.best, t.cpu))
    return out


def cost_model(rows) -> tuple[float, float, float]:
    """(fixed seconds per call, seconds per particle, seconds per particle at the largest swarm).

    Fixed and per-particle cost come from the CPU times of the two smallest swarms; the largest swarm
    gets its own per-particle figure, since it goes in several blocks (``problem.evaluate``). Separates what
    vectorisation cannot remove (NumPy's per-call overhead, paid once per evaluate) from the
    arithmetic and memory traffic that grow with the swarm.
    """
    a, b, c = rows[0], rows[1], rows[-1]
    per = (b["vec_call_cpu_s"] - a["vec_call_cpu_s"]) / (b["P"] - a["P"])
    fixed = a["vec_call_cpu_s"] - per * a["P"]
    return fixed, per, (c["vec_call_cpu_s"] - fixed) / c["P"]


def profile(fn, top: int = 12, share_of: tuple[str, str] | None = None) -> tuple[str, float]:
    """cProfile's top entries by internal time as text, and the share of the total spent inside one
    function (share_of = (file name, function name), cumulative time), or NaN."""
    pr = cProfile.Profile()
    pr.enable()
    fn()
    pr.disable()
    buf = io.StringIO()
    stats = pstats.Stats(pr, stream=buf).strip_dirs().sort_stats("tottime")
    stats.print_stats(top)
    share = float("nan")
    if share_of is not None:
        cum = sum(v[3] for k, v in stats.stats.items() if k[0] == share_of[0] and k[2] == share_of[1])
        share = cum / stats.total_tt if stats.total_tt > 0 else share
    text = buf.getvalue()
    start = text.find("ncalls")
    text = (text[:text.find("\n", text.find("function calls")) + 1].strip() + "\n\n" + text[start:].rstrip()
            if start >= 0 else text.strip())
    return text, share
