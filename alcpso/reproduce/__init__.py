"""Run the notebooks through papermill and write the paper's figures and tables (``alcpso reproduce``).

Every notebook writes its side files (figures, tables, runs, recordings) into one folder given as a
parameter, and runs there (its working directory too). The run writes into a fresh staging folder
inside the output folder and moves its files into place only when every notebook has run, so the
reports of an earlier run stay as they were until a new run is complete. A failing notebook stops no
other: its executed copy, with the error, and the files it wrote go to ``<out>/failed/``, what it
changed of the others' files is put back, the rest of the batch runs and moves into place (the failed
notebooks' earlier reports stay), and the message names each failed notebook and its cell, one line
each.

One run writes a folder at a time: it holds the folder's lock (``base.folders.folder_lock``), and a second
run into the same folder is refused at once with one line naming it. A run owns only what it wrote:
the output folder's manifest (``MANIFEST``) lists every file that earlier runs put there, and a run
replaces or removes those and nothing else. A file in the way that the manifest does not list (a
user's own, a symlink, a device) stops the run with an InputError before anything is moved. A run
interrupted by a signal removes its staging folder; one killed outright leaves it behind, and the
next run removes it (its pid file names a process that is gone).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..base import resources
from ..base.errors import InputError, NotebookFailed
from ..base.folders import folder_lock
from ..base.progress import reporter
from .staging import (
    _check_free,
    _copy,
    _files,
    _keep_failed,
    _read_manifest,
    _remove_stale_staging,
    _staging,
    _swap,
    check_out,
)

NOTEBOOK_DIR = resources.notebooks()
# 07 runs before 06: it reads the best-known optimum from the runs of 03-05, and 06 summarises it.
NOTEBOOKS = ("01_inverse_kinematics", "02_initial_trajectory", "03_alcpso", "04_interior_penalty", "05_sqp",
             "07_robustness", "06_summary", "08_benchmark_suite",
             "09_path_accuracy", "10_controller", "11_pareto", "12_dynamics", "13_tolerance", "14_scaling",
             "15_robot")
KERNEL = "python3"
CELL_TIMEOUT_S = 900          # a cell that runs longer than this fails the run instead of hanging it
FAILED_ASIDE = ".failed"       # in a staging folder: the files of the notebooks that failed
SUMMARISED = ("03_alcpso", "04_interior_penalty", "05_sqp", "07_robustness")     # what 06_summary gathers

# --budget quick: a smaller solver budget for a first look (minutes become seconds). The full budget is
# environment.toml itself; these are overrides on top of it, merged before validation. [seeds] robustness
# is how many seeds 07_robustness runs (30 at the full budget).
BUDGETS: dict[str, dict[str, dict[str, int]]] = {
    "full": {},
    "quick": {"alcpso": {"k_max": 30, "nu_max": 10},
              "penalty": {"k_max": 30, "nu_max": 10},
              "sqp": {"starts": 8},
              "seeds": {"robustness": 3}},
    # 09_path_accuracy solves with SQP: "sqp" starts above is its whole budget
}


# Notebook parameters per budget, for notebooks whose cost is not in the environment's settings:
# 08's grid is its size (alcpso.report.suite.SIZES; full runs its quick size, a few minutes, its full size
# is a parameter); 11_pareto's points of each scheme, the denser front of its best-known front, NSGA-II's
# population; 12_dynamics's weightings of the vibration test and its window (each a MuJoCo run of
# the trajectory's length); 13_tolerance's tolerances and tasks; 14_scaling's sizes n.
NOTEBOOK_BUDGETS: dict[str, dict[str, dict]] = {
    "full": {"08_benchmark_suite": {"size": "quick"}},
    "quick": {"08_benchmark_suite": {"size": "tiny"}, "11_pareto": {"points": 9, "best_points": 0, "pop_size": 50},
              "12_dynamics": {"vibration_k_t": [1.0, 0.0], "window_s": 1.0},
              "13_tolerance": {"tolerances": [1.0], "tasks": ["paper_circle"], "max_plan_points": 40},
              "14_scaling": {"sizes": [8, 50, 100]}},
}


# What a check names each parameter by in its message (``alcpso reproduce`` passes its flags instead).
NAMES = {"out": "out", "only": "only", "budget": "budget"}


@dataclass(frozen=True)
class Job:
    """One notebook run of the plan: which notebook, its executed copy's name, and its parameters."""

    notebook: str                 # source notebook, without .ipynb
    output: str                   # executed copy, without .ipynb
    label: str                    # what the progress line shows
    parameters: dict = field(default_factory=dict)


def plan(env_path: str | Path | None = None, budget: str = "full", only: str | None = None,
         notebook_dir: Path | None = None, names: Mapping[str, str] | None = None) -> list[Job]:
    """The notebook runs, in order: 03 once per weighting of [objective] k_t, the others once.

    ``names`` is what a bad value is reported under, per parameter (default NAMES).
    """
    from ..task import environment

    n = {**NAMES, **(names or {})}
    if budget not in BUDGETS:
        raise InputError(f"{n['budget']} must be one of {', '.join(BUDGETS)}, got {budget!r}")
    notebook_dir = Path(notebook_dir or NOTEBOOK_DIR)
    env_file = Path(env_path).resolve() if env_path is not None else environment.default_path()
    env = environment.load(env_file)                       # a bad file fails here, before any kernel starts
    common = {"env_path": str(env_file), "overrides": BUDGETS[budget], "seed": env.seeds.default}
    k_t_values = [float(k) for k in env.objective.k_t]
    jobs = []
    for name in NOTEBOOKS:
        if name == "03_alcpso":
            jobs += [Job(name, f"{name}_kt_{k:g}", f"{name} (K_T = {k:g})", {**common, "k_t": k})
                     for k in k_t_values]
        else:
            jobs.append(Job(name, name, name, {**common, "k_t_values": k_t_values,
                                               **NOTEBOOK_BUDGETS[budget].get(name, {})}))
    if only is not None:
        chosen = [j for j in jobs if _matches(j, only)]
        if not chosen:
            raise InputError(f"{n['only']} {only!r} matches no notebook (choose from {', '.join(NOTEBOOKS)}, "
                             "their number, or an executed name such as 03_alcpso_kt_0.8)")
        if any(j.notebook in SUMMARISED for j in chosen):     # keep the summary in step with the runs
            chosen += [j for j in jobs if j.notebook == "06_summary"]
        jobs = chosen
    for job in jobs:
        if not (notebook_dir / f"{job.notebook}.ipynb").is_file():
            raise InputError(f"notebook not found: {notebook_dir / (job.notebook + '.ipynb')} "
                             "(the package ships its notebooks; reinstall alcpso)")
    return jobs


def _matches(job: Job, only: str) -> bool:
    """only 03, 3, alcpso, 03_alcpso or 03_alcpso_kt_0.8."""
    key = only.strip().removesuffix(".ipynb")
    number, _, rest = job.notebook.partition("_")
    return key in (job.notebook, job.output, rest) or (key.isdigit() and int(key) == int(number))


def run(out: str | Path = "reports", only: str | None = None, budget: str = "full",
        env_path: str | Path | None = None, notebook_dir: Path | None = None,
        log: Callable[[str], None] | None = None, names: Mapping[str, str] | None = None) -> Path:
    """Execute the plan into a staging folder, convert to HTML, then move the results into ``out``.

    Parameters
    ----------
    out : path
        The output folder (created if missing). Only files that earlier runs wrote there are replaced.
    only : str, optional
        One notebook (``01``, ``03_alcpso``, ``03_alcpso_kt_0.5``), on top of the earlier reports.
    budget : {"full", "quick"}
        ``quick`` merges the small solver budget of ``BUDGETS`` over the environment's settings.
    env_path : path, optional
        The environment file (default: the embedded one).
    names : mapping, optional
        What a bad value is reported under, per parameter (default NAMES; the CLI passes its flags).

    Returns
    -------
    Path
        ``out``.

    Examples
    --------
    >>> from alcpso import reproduce
    >>> reproduce.run("/tmp/alcpso-reports", only="02", budget="quick")   # doctest: +SKIP
    """
    log = reporter(log, __name__)
    notebook_dir = Path(notebook_dir or NOTEBOOK_DIR)
    name = {**NAMES, **(names or {})}["out"]
    jobs = plan(env_path, budget, only, notebook_dir, names)
    out = check_out(out, name)
    with folder_lock(out, name, "alcpso reproduce"):     # one run at a time per folder: a second is refused
        return _run(out, jobs, only, notebook_dir, log, name)


def _run(out: Path, jobs: list[Job], only: str | None, notebook_dir: Path, log: Callable[[str], None],
         name: str) -> Path:
    """``run``'s work, with the output folder's lock held.

    A notebook that fails does not stop the batch: its executed copy and the files it wrote go to
    ``failed/``, what it changed of the earlier notebooks' files is put back, and the next notebook
    runs. At the end the good results move into place (the earlier reports of a failed notebook stay)
    and NotebookFailed names every failure, one line each.
    """
    owned = _read_manifest(out, name)
    for job in jobs:                 # the files every run writes: a user's file in the way stops it now
        for suffix in (".ipynb", ".html"):
            _check_free(out, f"notebooks/{job.output}{suffix}", owned, name)
    _remove_stale_staging(out)
    started = time.perf_counter()
    failures: list[str] = []
    with _staging(out) as staging:
        if only is not None:            # a partial run updates the earlier reports: start from a copy
            for rel in owned["files"]:
                _copy(out / rel, staging / rel)
        (staging / "notebooks").mkdir(exist_ok=True)
        aside = staging / FAILED_ASIDE
        for i, job in enumerate(jobs, 1):
            t0 = time.perf_counter()
            before = _snapshot(staging)
            try:
                _execute(notebook_dir / f"{job.notebook}.ipynb", staging / "notebooks" / f"{job.output}.ipynb",
                         {**job.parameters, "out_dir": str(staging)}, staging)
            except NotebookFailed as e:
                log(f"[{i}/{len(jobs)}] {job.label:<34} FAILED after {time.perf_counter() - t0:.1f} s")
                _set_aside(staging, before, aside)
                failures.append(f"{e}; executed copy with the error: "
                                f"{out / 'failed' / 'notebooks' / (job.output + '.ipynb')}")
                continue
            finally:
                shutil.rmtree(before, ignore_errors=True)
            log(f"[{i}/{len(jobs)}] {job.label:<34} {time.perf_counter() - t0:6.1f} s")
        t0 = time.perf_counter()
        for nb in sorted((staging / "notebooks").glob("*.ipynb")):
            _html(nb)
        log(f"HTML copies {' ' * 26} {time.perf_counter() - t0:6.1f} s")
        if failures:
            _keep_failed(aside, out, owned)
            shutil.rmtree(aside)
            _swap(staging, out, _read_manifest(out, name), name, prune=False)
            good = len(jobs) - len(failures)
            raise NotebookFailed("\n".join(failures + [f"{len(failures)} of {len(jobs)} notebooks failed; the "
                                                        f"other {good} are in {out}/ (the failed ones' earlier "
                                                        "reports are kept)"]))
        _swap(staging, out, owned, name)
    log(f"reports in {out}/ ({time.perf_counter() - started:.1f} s in all)")
    return out


def _snapshot(staging: Path) -> Path:
    """A copy of the staged side files (the executed notebooks aside, one per job), with their stat in
    ``stat.json``: what a notebook that fails may have replaced or changed, to put back."""
    snap = Path(tempfile.mkdtemp(prefix=".before-", dir=staging))
    stats = {}
    for rel in _files(staging):
        if rel.startswith((".before-", FAILED_ASIDE + "/")):
            continue
        st = os.stat(staging / rel)
        stats[rel] = [st.st_ino, st.st_size, st.st_mtime_ns]
        if not rel.startswith("notebooks/"):
            (snap / "files" / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(staging / rel, snap / "files" / rel)
    (snap / "stat.json").write_text(json.dumps(stats))
    return snap


def _set_aside(staging: Path, snap: Path, aside: Path) -> None:
    """A failed notebook's files: what it wrote or changed moves to ``aside``; what it changed of the
    earlier notebooks' files is put back from the snapshot."""
    stats = json.loads((snap / "stat.json").read_text())
    for rel in _files(staging):
        if rel.startswith((".before-", FAILED_ASIDE + "/")):
            continue
        st = os.stat(staging / rel)
        if stats.get(rel) == [st.st_ino, st.st_size, st.st_mtime_ns]:
            continue                                   # untouched
        (aside / rel).parent.mkdir(parents=True, exist_ok=True)
        os.replace(staging / rel, aside / rel)
        if (snap / "files" / rel).exists():
            os.replace(snap / "files" / rel, staging / rel)    # an earlier notebook's file, as it was


def _execute(source: Path, target: Path, parameters: dict, cwd: Path) -> None:
    """papermill on the venv's ``python3`` kernel; a raised exception becomes NotebookFailed."""
    import papermill
    from papermill.exceptions import PapermillExecutionError

    declared = papermill.inspect_notebook(str(source))        # pass only what the notebook declares
    parameters = {k: v for k, v in parameters.items() if k in declared}
    try:
        papermill.execute_notebook(str(source), str(target), parameters=parameters, kernel_name=KERNEL,
                                   cwd=str(cwd), progress_bar=False, log_output=False,
                                   execution_timeout=CELL_TIMEOUT_S, extra_arguments=["--log-level=CRITICAL"])
    except PapermillExecutionError as e:
        first = next((line for line in (e.source or "").splitlines() if line.strip()), "")
        raise NotebookFailed(f"notebook {target.stem} failed in cell [{e.exec_count}] ({first.strip()!r}): "
                             f"{e.ename}: {e.evalue}") from None
    except (TimeoutError, RuntimeError) as e:           # nbclient: a cell past CELL_TIMEOUT_S, a dead kernel
        raise NotebookFailed(f"notebook {target.stem} failed: {type(e).__name__}: {' '.join(str(e).split())[:300]}"
                             ) from None


def _html(notebook: Path) -> None:
    """An HTML copy beside the executed notebook, for reading without Jupyter."""
    from nbconvert import HTMLExporter

    body, _ = HTMLExporter().from_filename(str(notebook))
    notebook.with_suffix(".html").write_text(body, encoding="utf-8")
