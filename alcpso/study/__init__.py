"""Studies: grids of independent solver runs over (task, method, weighting, seed).

The paper ran each method once per weighting. A study runs many: one run is a pure top-level
function of picklable arguments that returns a flat row, so the builtin ``map`` (this process), a
``LocalCluster`` (the machine's cores) or a remote Dask scheduler (many machines) spreads a grid
without changing the answer. ``study`` runs a grid into one tidy table (``runs.parquet`` and
``runs.csv``, columns COLUMNS), written whole as runs finish so that a killed study keeps what it
had and ``resume`` runs only the rest; ``alcpso study`` is its command line. ``robustness`` (every
method over many seeds of one environment) is the grid of 07_robustness; its summaries are in
``alcpso.report`` (``summarise``, ``paper_objectives``, ``best_objectives``).

One module per part: ``jobs`` (the grid of Jobs and the one run of a Job; not named ``grid``, the
name of its function), ``executors`` (where the runs go; the one module that knows Dask), ``table``
(the table's files, resume), ``runner`` (``study`` and ``robustness``), and the sweeps of single
notebooks: ``sweep`` (plan points, 09), ``tolerance`` (tolerances and placements, 13), ``scaling`` (wall
time against n, 14). pandas is imported inside the functions and Dask only where a cluster is asked
for (``import alcpso`` stays light).
"""

from .executors import processes
from .jobs import NAMES, RECORD, Job, execute, grid, one_line, run, seeds
from .runner import robustness, study
from .scaling import scaling_study
from .sweep import plan_point_sweep
from .table import COLUMNS, CSV, KEY, TABLE, flat, read, records, unflat
from .tolerance import tolerance_study

__all__ = ["COLUMNS", "CSV", "KEY", "NAMES", "RECORD", "TABLE", "Job", "execute", "flat", "grid", "one_line",
           "plan_point_sweep", "processes", "read", "records", "robustness", "run", "scaling_study", "seeds", "study",
           "tolerance_study", "unflat"]
