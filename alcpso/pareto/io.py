"""``front.csv``: the front as a file, one row a non-dominated feasible point, ``h`` a JSON list.

The floats are written with 17 significant digits, so a front read back is the same bits.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..base.outputs import atomic_path
from .indicators import nondominated

# front.csv, in this order; k_t and tau are the weighting and the time limit of the problem each point
# solved (epsilon points solve K_T = 0 at the limit tau; weighted ones K_T at the limit T_m).
COLUMNS = ("scheme", "k_t", "tau", "total_time", "jerk_integral", "objective", "max_violation", "feasible",
           "h")


def write_front(df, path: str | Path) -> Path:
    """``front.csv``: the non-dominated feasible points, columns COLUMNS, ``h`` a JSON list; written whole.

    Parameters
    ----------
    df : pandas.DataFrame
        A frame of ``front``.
    path : str or Path

    Returns
    -------
    Path

    Examples
    --------
    >>> import alcpso, tempfile, pathlib
    >>> from alcpso.pareto import front
    >>> df = front(alcpso.load(), points=2, map=map, schemes=["epsilon"], progress=lambda line: None)
    >>> p = write_front(df, pathlib.Path(tempfile.mkdtemp()) / "front.csv")
    >>> len(read_front(p))
    2
    """
    out = nondominated(df)[list(COLUMNS)].copy()
    out["h"] = [json.dumps([float(v) for v in h]) for h in out["h"]]
    path = Path(path)
    with atomic_path(path) as tmp:
        out.to_csv(tmp, index=False, float_format="%.17g")
    return path


def read_front(path: str | Path):
    """A ``front.csv`` back as a DataFrame, ``h`` as lists of floats."""
    import pandas as pd

    df = pd.read_csv(path)
    df["h"] = [json.loads(h) for h in df["h"]]
    return df
