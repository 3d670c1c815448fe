import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from alcpso.task import environment
from alcpso.task.problem import TimeJerkProblem

ROOT = Path(__file__).resolve().parents[1]

# The smallest complete environment: two joints, two plan points, no robot.
MINIMAL = """
[waypoints]
joints_deg = [[0.0, 12.0], [5.0, -7.0]]
[limits]
velocity_deg_s = [10.0, 20.0]
acceleration_deg_s2 = 10.0
jerk_deg_s3 = 50.0
total_time_s = 30.0
[objective]
alpha = 10.0
k_t = [0.5]
"""

# The limits and objective of a task whose plan points come from the IK (add [robot] and [path]).
LIMITS = """
[waypoints]
source = "ik"
[limits]
velocity_deg_s = 30.0
acceleration_deg_s2 = 30.0
jerk_deg_s3 = 60.0
total_time_s = 60.0
[objective]
alpha = 100.0
k_t = 1.0
"""


def write(folder, text, name="env.toml") -> Path:
    """An environment file ``folder/name`` holding ``text`` (dedented), for the tests that read one."""
    p = Path(folder) / name
    p.write_text(textwrap.dedent(text))
    return p


@pytest.fixture(autouse=True, scope="session")
def progress_on_stderr():
    """The library's progress lines on stderr, as the command line shows them (``cli.main`` does this
    once per process): a test's stderr then reads the same whichever test ran first in its worker."""
    from alcpso.cli.common import show_progress

    show_progress()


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


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``make test``: ``--dist loadgroup``) the tests of a file that share a module
    fixture stay on one worker, so that it runs once; every other test goes wherever a worker is free."""
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        defs = info.name2fixturedefs if info is not None else {}
        if any(d and d[-1].scope == "module" for d in defs.values()):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
