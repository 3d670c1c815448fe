"""The whole time-jerk trade-off: Pareto fronts by weighted sums and by epsilon-constraints.

One concept a module: ``front`` (the points, the anchors and the front itself), ``grid`` (where the
points go and where their solves start, from the spline's scaling), ``indicators`` (non-dominated
filtering, hypervolume and IGD), ``nsga2`` (the peer: pymoo's NSGA-II on the same objectives and
constraints), ``io`` (front.csv) and ``compare`` (ours against NSGA-II on several tasks, with the
indicators' table: notebook 11 and benchmarks/pareto.py).

pymoo (the optional extra ``pareto``) and pandas are imported inside the functions that need them.

Examples
--------
>>> from alcpso import pareto
>>> pareto.DEFAULT_POINTS, pareto.SCHEMES
(41, ('weighted', 'epsilon'))
"""

from .compare import compare
from .front import (
    ANCHOR_STARTS,
    DEFAULT_POINTS,
    METHODS,
    POINT_MAXITER,
    RECORD,
    SCHEMES,
    anchors,
    check_method,
    front,
    limited,
    point,
    resolve,
)
from .grid import (
    REFINE_FROM,
    check_points,
    epsilon_rounds,
    epsilon_starts,
    feasible_scale,
    refine_taus,
    scaled_range,
    tau_grid,
    weighted_starts,
)
from .indicators import (
    DUPLICATE_RTOL,
    PARETO_EXTRA,
    REFERENCE,
    best_known_front,
    best_subset_hypervolume,
    indicator_space,
    nondominated,
    nondominated_mask,
    quality,
    require_pymoo,
    space_bounds,
)
from .io import COLUMNS, read_front, write_front
from .nsga2 import nsga2

__all__ = ["ANCHOR_STARTS", "COLUMNS", "compare", "DEFAULT_POINTS", "DUPLICATE_RTOL", "METHODS", "PARETO_EXTRA",
           "POINT_MAXITER", "RECORD", "REFERENCE", "REFINE_FROM", "SCHEMES", "anchors", "best_known_front",
           "best_subset_hypervolume", "check_method", "check_points", "epsilon_rounds", "epsilon_starts",
           "feasible_scale", "front", "indicator_space", "limited", "nondominated", "nondominated_mask",
           "nsga2", "point", "quality", "read_front", "refine_taus", "require_pymoo", "resolve",
           "scaled_range", "space_bounds", "tau_grid", "weighted_starts", "write_front"]
