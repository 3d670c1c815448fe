"""environment.toml: the embedded default, other robots, and every bad input named clearly."""


import numpy as np
import pytest

from alcpso.base.errors import InputError
from alcpso.task import environment
from tests.conftest import MINIMAL, write


def test_default_is_the_paper(env):
    assert env.robot.link_lengths_mm == (2080.0, 2080.0, 430.0)
    assert env.limits.velocity_deg_s == (3.0, 3.0, 3.0) and env.limits.total_time_s == 60.0
    assert env.objective.k_t == (1.0, 0.8, 0.5, 0.2, 0.0) and env.objective.alpha == 100.0
    assert env.alcpso.particles == 40 and env.alcpso.r0 == 1000.0
    assert np.array(env.waypoints.joints_deg).shape == (3, 7)
    assert env.joints == 3


def test_minimal_file_is_complete_and_inherits_only_settings(tmp_path, env):
    e = environment.load(write(tmp_path, MINIMAL))
    assert e.robot is None and e.path is None
    assert e.limits.acceleration_deg_s2 == (10.0, 10.0) and e.limits.velocity_deg_s == (10.0, 20.0)
    assert e.alcpso == env.alcpso and e.ik == env.ik


def test_settings_merge_key_by_key(tmp_path, env):
    e = environment.load(write(tmp_path, MINIMAL + "[alcpso]\nparticles = 80\n"))
    assert e.alcpso.particles == 80 and e.alcpso.k_max == env.alcpso.k_max


BAD = [
    ("[waypoints]\nsource = 'table'\n", "missing section \\[limits\\]"),
    (MINIMAL + "[robots]\n", "unknown section \\[robots\\]"),
    (MINIMAL.replace("alpha = 10.0", "alpha = 10.0\nbeta = 1"), "\\[objective\\] unknown key 'beta'"),
    (MINIMAL.replace("jerk_deg_s3 = 50.0", "jerk_deg_s3 = -5.0"), "\\[limits\\] jerk_deg_s3 must be > 0"),
    (MINIMAL.replace("total_time_s = 30.0", "total_time_s = 0"), "total_time_s must be > 0"),
    (MINIMAL.replace("[10.0, 20.0]", "[10.0]"), "velocity_deg_s needs 2 values"),
    (MINIMAL.replace("[0.0, 12.0]", "[0.0, nan]"), "joints_deg\\[0\\]\\[1\\] must be finite"),
    (MINIMAL.replace("[0.0, 12.0]", "[0.0, inf]"), "must be finite"),
    (MINIMAL.replace("[0.0, 12.0]", "[0.0, 12.0, 3.0]"), "rows have different lengths"),
    (MINIMAL.replace("[[0.0, 12.0], [5.0, -7.0]]", "[[0.0], [5.0]]"), "at least 2 plan points"),
    (MINIMAL.replace("k_t = [0.5]", "k_t = [1.5]"), "k_t must lie in \\[0, 1\\]"),
    (MINIMAL.replace("10.0\njerk", "'fast'\njerk"), "acceleration_deg_s2 must be a number"),
    (MINIMAL + "[alcpso]\nparticles = 0\n", "\\[alcpso\\] particles must be >= 1"),
    (MINIMAL + "[recommended]\nlarge_rounds = 6\n", "\\[recommended\\] large_rounds is no longer read .*delete it"),
    (MINIMAL.replace("[waypoints]", "[waypoints]\nsource = 'ik'")
     .replace("joints_deg = [[0.0, 12.0], [5.0, -7.0]]", ""),
     "needs the sections \\[robot\\] and \\[path\\]"),
]


@pytest.mark.parametrize("text, match", BAD)
def test_bad_files(tmp_path, text, match):
    with pytest.raises(InputError, match=match):
        environment.load(write(tmp_path, text))


def test_missing_file_and_syntax_error(tmp_path):
    with pytest.raises(InputError, match="not found"):
        environment.load(tmp_path / "nope.toml")
    with pytest.raises(InputError, match="TOML syntax error"):
        environment.load(write(tmp_path, "[limits\nvelocity = 3"))


def test_environment_is_frozen(env):
    with pytest.raises(AttributeError):
        env.limits.total_time_s = 1.0
