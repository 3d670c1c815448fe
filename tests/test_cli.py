"""The CLI as a user runs it: results, readable tables, and one clear line per mistake."""

import json

import numpy as np
import pytest

from tests.conftest import MINIMAL, write

H75 = ",".join(["7.5"] * 8)


def test_evaluate_initial_trajectory(cli):
    code, out, err = cli("evaluate", "--h", H75, "--json")
    assert code == 0, err
    r = json.loads(out)
    assert set(r) == {"total_time", "jerk_integral", "objective", "constraints", "max_violation", "units"}
    assert round(r["jerk_integral"], 4) == 0.1120 and r["total_time"] == 60.0
    assert len(r["constraints"]) == 10 and r["max_violation"] == 0.0
    code, out, _ = cli("evaluate", "--h", H75, "--kt", "0")
    assert code == 0 and "jerk integral" in out and "velocity[q1]" in out


def test_ik_reproduces_table1(cli):
    code, out, err = cli("ik", "--json")
    assert code == 0, err
    q = np.array(json.loads(out)["joints_deg"])
    table1 = np.array([[30.00, 39.94, 49.24, 47.66, 37.60, 29.48, 30.04],
                       [-49.03, -57.25, -72.45, -79.89, -72.42, -57.16, -49.14],
                       [-38.27, -42.00, -49.16, -52.48, -49.25, -42.30, -37.96]])
    assert np.abs(q - table1).max() <= 0.3
    code, out, _ = cli("ik")
    assert code == 0 and "q3" in out


def test_another_arm_from_a_minimal_file(cli, tmp_path):
    """Two joints, two plan points, equal intervals: jerk integral 6 (D1^2 + D2^2) / h^5 in closed form."""
    f = write(tmp_path, MINIMAL)
    h = 2.0
    code, out, err = cli("evaluate", "--env", f, "--h", f"{h},{h},{h}", "--json")
    assert code == 0, err
    r = json.loads(out)
    assert r["jerk_integral"] == pytest.approx(6 * (12.0 ** 2 + 12.0 ** 2) / h ** 5, rel=1e-12)
    assert r["objective"] == pytest.approx(0.5 * 2 * 3 * h + 10 * 0.5 * r["jerk_integral"], rel=1e-12)
    assert r["constraints"][0] == pytest.approx(3 * 12.0 / (4 * h) - 10.0, rel=1e-12)
    code, out, err = cli("ik", "--env", f)
    assert code == 2 and "[robot] and [path]" in err


@pytest.mark.parametrize("args, match", [
    (("evaluate", "--h", "1,2,3"), "h needs 8 values"),
    (("evaluate", "--h", "7.5,7.5,7.5,7.5,7.5,7.5,7.5,0"), "h must lie in"),
    (("evaluate", "--h", "7.5,7.5,7.5,7.5,7.5,7.5,7.5,-1"), "h must lie in"),
    (("evaluate", "--h", "a,b"), "--h must be comma-separated numbers"),
    (("evaluate", "--h", H75, "--kt", "1.5"), "--kt must lie in \\[0, 1\\]"),
    (("evaluate", "--h", H75, "--kt", "-0.1"), "--kt must lie in \\[0, 1\\]"),
    (("evaluate", "--h", H75, "--env", "/nonexistent/env.toml"), "not found"),
    (("evaluate",), "required: --h"),
    (("solve", "--method", "newton"), "invalid choice"),
])
def test_bad_arguments(cli, args, match):
    import re

    code, out, err = cli(*args)
    assert code == 2
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert re.search(match, err), err


@pytest.mark.parametrize("edit, match", [
    (lambda s: s + "[robots]\n", "unknown section"),
    (lambda s: s.replace("alpha = 10.0", "alpha = 10.0\nbeta = 1"), "unknown key 'beta'"),
    (lambda s: s.replace("jerk_deg_s3 = 50.0", "jerk_deg_s3 = -5.0"), "jerk_deg_s3 must be > 0"),
    (lambda s: s.replace("[0.0, 12.0]", "[0.0, nan]"), "must be finite"),
    (lambda s: s.replace("[0.0, 12.0]", "[0.0, 12.0, 3.0]"), "different lengths"),
    (lambda s: s.replace("[[0.0, 12.0], [5.0, -7.0]]", "[[0.0], [5.0]]"), "at least 2 plan points"),
    (lambda s: s.replace("[waypoints]", "[waypoints"), "TOML syntax error"),
])
def test_bad_environment_files(cli, tmp_path, edit, match):
    f = write(tmp_path, edit(MINIMAL))
    code, out, err = cli("evaluate", "--env", f, "--h", "1,1,1")
    assert code == 2 and match in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_solve_json_holds_every_key_of_the_record(cli):
    import alcpso

    code, out, err = cli("solve", "--method", "sqp", "--kt", "0.5", "--json")
    assert code == 0, err
    got = json.loads(out)
    env = alcpso.load()
    record = alcpso.solve(alcpso.TimeJerkProblem.from_environment(env, k_t=0.5), "sqp", env).record()
    assert set(record) <= set(got), set(record) - set(got)
    assert {k: got[k] for k in record if k != "wall_s"} == {k: v for k, v in record.items() if k != "wall_s"}
