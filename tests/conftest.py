import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from alcpso.task import environment
from alcpso.task.problem import TimeJerkProblem

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def env():
    return environment.load()


@pytest.fixture(scope="session")
def paper_problem(env):
    return TimeJerkProblem.from_environment(env, k_t=1.0)


def run_cli(*args, cwd=None):
    """Run the CLI in a subprocess (as a user would) and return (exit code, stdout, stderr)."""
    p = subprocess.run([sys.executable, "-m", "alcpso", *map(str, args)], capture_output=True, text=True,
                       cwd=cwd or ROOT)
    return p.returncode, p.stdout, p.stderr


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
