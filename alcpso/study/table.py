"""A study's table: ``runs.parquet`` and ``runs.csv`` (columns COLUMNS), each written whole so that a
killed study keeps what it had, read back for ``resume``, and turned into robustness' frame.

pandas is imported inside the functions (``import alcpso.study`` stays light).
"""

from __future__ import annotations

import io
import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..base.errors import InputError
from .jobs import RECORD, one_line

# The study table's columns (runs.parquet and runs.csv alike); KEY names a run (``resume`` skips it).
COLUMNS = ("problem", "method", "k_t", "alpha", "seed", "objective", "total_time", "jerk_integral",
           "max_violation", "feasible", "nit", "nfev", "wall_s", "h", "error", "task_hash")
# task_hash: ``jobs.fingerprint`` of the task a row ran (``resume`` reruns a row whose task has changed);
# a table written before it existed reads with task_hash "" (every row runs again on resume).
KEY = ("problem", "method", "k_t", "alpha", "seed")
TABLE, CSV = "runs.parquet", "runs.csv"
_DTYPES = {"problem": "str", "method": "str", "k_t": "float64", "alpha": "float64", "seed": "int64",
           "objective": "float64", "total_time": "float64", "jerk_integral": "float64",
           "max_violation": "float64", "feasible": "bool", "nit": "Int64", "nfev": "Int64",
           "wall_s": "float64", "h": "str", "error": "str", "task_hash": "str"}


def flat(df):
    """The frame with ``h`` spread into columns h1..hn (for CSV); ``unflat`` turns it back."""
    import pandas as pd

    if not len(df):
        return df.drop(columns="h")
    h = pd.DataFrame(df["h"].tolist(), index=df.index)
    h.columns = [f"h{i + 1}" for i in range(h.shape[1])]
    return pd.concat([df.drop(columns="h"), h], axis=1)


def unflat(df):
    """A frame read from ``flat``'s CSV, with the h1..hn columns gathered back into lists ``h``."""
    cols = [c for c in df.columns if c[0] == "h" and c[1:].isdigit()]
    out = df.drop(columns=cols)
    out["h"] = df[cols].to_numpy(float).tolist()
    return out


def records(table):
    """A study table as robustness' frame (columns RECORD, ``h`` a list of floats)."""
    out = table.loc[:, [c for c in RECORD if c != "h"]].copy()
    out["seed"] = out["seed"].astype(int)
    out["nit"], out["nfev"] = out["nit"].astype(int), out["nfev"].astype(int)
    out["feasible"] = out["feasible"].astype(bool)
    out["h"] = [json.loads(h) for h in table["h"]]
    return out.reset_index(drop=True)


def read(folder: str | Path):
    """The table of a study folder (``runs.parquet``), as ``study`` returns it."""
    return read_table(Path(folder) / TABLE)


def check_out(out, resume: bool, out_name: str = "out", resume_name: str = "resume=True") -> Path | None:
    """The study's folder (None: no ``out``), refused before any run where a study may not write.

    A folder that holds a table needs ``resume``; ``resume`` needs a study's table or none at all.
    ``out_name`` and ``resume_name`` are what the messages call the two parameters.
    """
    if out is None:
        return None
    from ..base.folders import own_file
    from ..base.outputs import not_a_folder

    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise not_a_folder(out_name, folder)
    for name in (TABLE, CSV):          # written by renaming, never through a symlink out of the folder
        own_file(folder, name, out_name, "a study")
    has_table, has_csv = (folder / TABLE).exists(), (folder / CSV).exists()
    if not resume and (has_table or has_csv):
        raise InputError(f"{out_name} {folder} already holds a study table ({TABLE if has_table else CSV}): "
                         f"pass {resume_name} to run only what it lacks, or choose another folder")
    if resume and has_csv and not has_table:
        raise InputError(f"{resume_name}: {folder} has {CSV} but no {TABLE}, so it is not a study's folder "
                         "(a study writes both); choose another folder")
    if resume and has_table:
        read_table(folder / TABLE, resume_name)     # a table that is not a study's fails here, before any run
    return folder


def read_table(path: Path, name: str | None = None):
    """A study table file, typed; one that is not a study's raises InputError (after ``name``: when given)."""
    import pandas as pd

    where = f"{name}: " if name else ""
    try:                    # one read of the bytes: a study may replace the file meanwhile (it renames)
        df = pd.read_parquet(io.BytesIO(path.read_bytes()))
    except Exception as e:  # any error: pyarrow raises several types for a file that is not parquet
        raise InputError(f"{where}{path} is not a readable study table ({one_line(e)})") from None
    if tuple(df.columns) == COLUMNS[:-1]:            # before task_hash
        df["task_hash"] = ""
    if tuple(df.columns) != COLUMNS:
        raise InputError(f"{where}{path} is not a study table "
                         f"(its columns are {', '.join(map(str, df.columns))})")
    return df.astype(_DTYPES)


def frame(rows: Mapping[tuple, dict], order: Sequence[tuple]):
    """The rows as a typed frame: the grid's order first, then rows of an earlier table not in it."""
    import pandas as pd

    rank = {k: i for i, k in enumerate(order)}
    keys = sorted(rows, key=lambda k: (0, rank[k]) if k in rank else (1, 0))   # sorted() is stable
    extra = [c for r in rows.values() for c in r if c not in COLUMNS]
    columns = list(COLUMNS) + list(dict.fromkeys(extra))
    df = pd.DataFrame.from_records([rows[k] for k in keys], columns=columns)
    return df.astype(_DTYPES)


def write(folder: Path, df, what: str = "out") -> None:
    """Both files whole: parquet first (``resume`` reads it), then the CSV; a failure (a full disk)
    names ``what``, the option that chose the folder."""
    from ..base.outputs import atomic_path

    with atomic_path(folder / TABLE, what) as tmp:
        df.to_parquet(tmp, index=False)
    with atomic_path(folder / CSV, what) as tmp:
        df.to_csv(tmp, index=False)
