"""Tables and figures that the notebooks share: the paper against ours against the best-known optimum.

The notebooks stay thin by calling these; a table or figure looks the same wherever it is made. Each
module has one reason to change: ``tables`` (the layout of results and summary tables, Markdown),
``runs`` (the run files that notebooks 03-05 write and 06 reads), ``robustness`` (the summaries of a
robustness study), ``figures`` (matplotlib), and the notebook-specific modules beside them. The names
below are the notebooks' one way to reach them. pandas and matplotlib are imported inside the
functions, so ``import alcpso`` stays light.
"""

from . import progress as progress
from .figures import (
    ORDER_LABELS,
    PAPER_FIGURES,
    arm_figure,
    convergence_figure,
    gap_figure,
    robustness_figure,
    save_figure,
    trajectory_figure,
)
from .robustness import best_objectives, paper_objectives, summarise
from .runs import (
    SUMMARY_SOURCES,
    best_runs,
    gather_runs,
    load_run,
    run_column,
    run_path,
    save_run,
    summaries,
    summary_view,
)
from .tables import (
    comparison,
    gap_percent,
    h_column,
    kt_label,
    kt_value,
    markdown,
    quantity_index,
    read_table,
    result_column,
    results_table,
    side_by_side,
    summary_markdown,
    table1,
    write_table,
)

__all__ = ["ORDER_LABELS", "PAPER_FIGURES", "SUMMARY_SOURCES", "arm_figure", "best_objectives", "best_runs",
           "comparison", "convergence_figure", "gap_figure", "gap_percent", "gather_runs", "h_column",
           "kt_label", "kt_value", "load_run", "markdown", "paper_objectives", "quantity_index", "read_table",
           "result_column", "results_table", "robustness_figure", "run_column", "run_path", "save_figure",
           "save_run", "side_by_side", "summaries", "summarise", "summary_markdown", "summary_view", "table1",
           "trajectory_figure", "write_table"]
