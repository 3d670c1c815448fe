"""What every command shares: the parser that turns a bad argument into one line, number parsing,
the environment and problem from the common flags, JSON and table printing, and a heartbeat."""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import math
import re
import sys
import threading
import time

import numpy as np

from ..base.errors import InputError

EXIT_OK, EXIT_INPUT, EXIT_INFEASIBLE, EXIT_INTERRUPTED = 0, 2, 3, 130


class Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument as an InputError (one line, exit 2), not usage text."""

    def error(self, message: str):
        # argparse puts "argument --flag: " before a type's message, which may name the flag already
        flag = re.match(r"argument (\S+): ", message)
        if flag and message[flag.end():].startswith(flag.group(1)):
            message = message[flag.end():]
        raise InputError(message)


# A plain decimal or scientific number: no spaces inside, no digit separators ("7 5" and "7_5" are not 75).
# ASCII digits only: \d would take Arabic-Indic and other Unicode digits, which float() reads too.
_NUMBER = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")


def number(text: str, name: str) -> float:
    """One plain decimal number (ASCII digits, no separators); ``name`` is the flag it is reported under."""
    v = text.strip()
    if not _NUMBER.fullmatch(v):
        raise InputError(f"{name} must be comma-separated numbers, got {text!r}")
    return float(v)


def plain_float(text: str) -> float:
    """argparse's ``type`` for one number: ASCII digits only (``float`` alone takes "٧.٥" and "1_0"); nan
    and inf pass, for the option's own check to name its range."""
    if not (_NUMBER.fullmatch(text.strip()) or re.fullmatch(r"[+-]?(nan|inf|infinity)", text.strip(), re.I)):
        raise argparse.ArgumentTypeError(f"must be a plain decimal number, got {text!r}")
    return float(text)


def plain_int(text: str) -> int:
    """argparse's ``type`` for a whole number: ASCII digits only (``int`` alone takes "٧" and "1_0")."""
    if not re.fullmatch(r"[+-]?[0-9]+", text.strip()):
        raise ValueError(text)             # argparse: "argument --seed: invalid int value: '1.5'"
    return int(text)


plain_int.__name__ = "int"                 # what argparse's message calls the expected type


def floats(text: str, name: str) -> np.ndarray:
    """Comma-separated plain numbers; ``name`` is the flag a bad value is reported under."""
    items = [v.strip() for v in text.split(",")]
    if items and items[-1] == "":
        items.pop()                                # a trailing comma is harmless
    for v in items:
        if not _NUMBER.fullmatch(v):
            raise InputError(f"{name} must be comma-separated numbers, got {v!r} in {text!r}")
    if not items:
        raise InputError(f"{name} needs at least one value")
    return np.array([float(v) for v in items])


def add_env(p: argparse.ArgumentParser, json_help: str = "print JSON instead of a table") -> None:
    """``--env`` and ``--json``, the same on every command that reads one environment."""
    p.add_argument("--env", metavar="FILE", help="environment file (default: the repository's environment.toml)")
    if json_help:
        p.add_argument("--json", action="store_true", help=json_help)


def add_objective(p: argparse.ArgumentParser) -> None:
    """The ``--kt`` and ``--alpha`` flags of every command that builds a problem."""
    p.add_argument("--kt", type=plain_float, help="time weighting K_T in [0, 1] (default: first of [objective] k_t)")
    p.add_argument("--alpha", type=plain_float, help="elastic coefficient (default: [objective] alpha)")


def environment(args):
    """The environment of ``--env`` (the embedded one without it)."""
    from ..task import environment

    return environment.load(args.env)


def note_tolerance(env, command: str) -> None:
    """One line on stderr where ``[path]`` asks for a tolerance that ``command`` does not meet: only
    ``solve`` adds plan points until the tool is within it, the others take the plan points as given."""
    path = env.path
    goals = [f"{k} = {v:g}" for k in ("deviation_mm", "orientation_deviation_deg")
             if (v := getattr(path, k, None)) is not None]
    if goals:
        print(f"alcpso {command}: note: {env.source}: [path] {' and '.join(goals)} is met by 'alcpso solve', "
              f"which adds plan points; {command} takes the task's {path.plan_points} plan points as given "
              "and does not check it", file=sys.stderr)


def problem(env, args):
    """The problem of ``env`` at the command's ``--kt`` and ``--alpha``, checked under their flags."""
    from ..task.environment import check_alpha, check_k_t
    from ..task.problem import TimeJerkProblem

    k_t = None if args.kt is None else check_k_t(args.kt, "--kt")
    alpha = None if args.alpha is None else check_alpha(args.alpha, "--alpha")
    return TimeJerkProblem.from_environment(env, k_t=k_t, alpha=alpha)


def table(rows: list[list[str]]) -> str:
    """Rows of cells as right-aligned columns, for a terminal."""
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    return "\n".join("  ".join(cell.rjust(w) for cell, w in zip(r, widths)) for r in rows)


@contextlib.contextmanager
def heartbeat(what: str, first_s: float = 3.0, every_s: float = 10.0):
    """A line on stderr while a long computation runs (after ``first_s``, then every ``every_s``)."""
    done = threading.Event()
    t0 = time.perf_counter()

    def beat():
        wait = first_s
        while not done.wait(wait):
            print(f"alcpso: {what}: still running, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
            wait = every_s

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


def units(env) -> dict:
    """What a result's numbers are in (every result is in degrees, millimetres and seconds, whatever the
    task file's units), and the file's own (``units = "si"``: converted when read)."""
    return {"angle": "deg", "length": "mm", "time": "s", "task_file": env.units}


def to_json(data) -> str:
    """Strict JSON: a non-finite number (never expected) becomes null instead of the invalid NaN."""
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v
    return json.dumps(clean(data), allow_nan=False)


class _Stderr(logging.Handler):
    """A progress line on whatever ``sys.stderr`` is when it is told (a test may have swapped it)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
            sys.stderr.flush()
        except Exception:  # any error: logging's own rule: a handler never raises
            self.handleError(record)


def show_progress() -> None:
    """The library's progress lines (``alcpso`` logger, INFO) on stderr, one line each."""
    log = logging.getLogger("alcpso")
    if not any(isinstance(h, _Stderr) for h in log.handlers):
        log.addHandler(_Stderr())
    log.setLevel(logging.INFO)
