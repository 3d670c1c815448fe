"""units = "si": a task file in radians and metres reads as the same task in degrees and millimetres; a file
in one system only; results say their units."""

import json
import math
import tomllib

import numpy as np
import pytest

from alcpso.base import resources
from alcpso.base.errors import InputError
from alcpso.task import environment, problems
from alcpso.task.problem import TimeJerkProblem
from tests.conftest import run_cli

DEG = 180.0 / math.pi


SI_NAMES = {"_deg_s3": "_rad_s3", "_deg_s2": "_rad_s2", "_deg_s": "_rad_s", "_deg": "_rad", "_mm": "_m"}


def scaled(value, factor):
    if isinstance(value, list):
        return [scaled(v, factor) for v in value]
    return value * factor if isinstance(value, (int, float)) and not isinstance(value, bool) else value


def to_si(raw: dict) -> dict:
    """A parsed task file rewritten in SI by hand: every _deg / _mm key of its task sections renamed and
    scaled (dh rows column by column), ``units = "si"`` on top."""
    out = {"units": "si"}
    for section, table in raw.items():
        if section not in ("robot", "path", "waypoints", "limits"):
            out[section] = table
            continue
        out[section] = {}
        for key, value in table.items():
            suffix = next((s for s in SI_NAMES if key.endswith(s)), None)
            if key == "dh":
                value = [[r[0] / 1e3, r[1] / DEG, r[2] / 1e3, r[3] / DEG] for r in value]
            elif suffix is not None:
                key, value = key[:-len(suffix)] + SI_NAMES[suffix], scaled(value, 1e-3 if suffix == "_mm" else 1 / DEG)
            out[section][key] = value
    return out


def load_si(name, changes=None):
    path = resources.data("problems", f"{name}.toml")
    raw = to_si(tomllib.loads(path.read_text()))
    for (section, key), value in (changes or {}).items():
        raw[section][key] = value
    return environment.from_dict(raw, file=path)


def dump(raw: dict) -> str:
    """TOML of a document without nested tables (JSON's numbers, strings, booleans and arrays are TOML's)."""
    lines = [f"units = {json.dumps(raw['units'])}"] if "units" in raw else []
    for section, table in raw.items():
        if isinstance(table, dict):
            lines += [f"[{section}]"] + [f"{k} = {json.dumps(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("name", ["zhao2022_6x6", "puma560_circle"])
def test_a_task_in_si_is_the_same_task(name):
    si, ref = load_si(name), problems.task(name)
    assert si.units == "si" and ref.units == "deg_mm"
    for key in ("velocity_deg_s", "acceleration_deg_s2", "jerk_deg_s3"):
        np.testing.assert_allclose(getattr(si.limits, key), getattr(ref.limits, key), rtol=1e-15)
    p, q = TimeJerkProblem.from_environment(si, k_t=0.5), TimeJerkProblem.from_environment(ref, k_t=0.5)
    np.testing.assert_allclose(p.waypoints, q.waypoints, rtol=1e-12, atol=1e-10)
    assert p.alpha == pytest.approx(q.alpha, rel=1e-9)


def test_one_system_per_file_and_the_keys_named(tmp_path):
    f = tmp_path / "t.toml"
    text = resources.data("problems", "zhao2022_6x6.toml").read_text()
    f.write_text(text.replace("[limits]\n", "[limits]\nposition_rad = \"robot\"\n", 1))
    with pytest.raises(InputError, match=r"\[limits\] position_rad is an SI key; add units = \"si\""):
        environment.load(f)
    f.write_text('units = "si"\n' + text)
    with pytest.raises(InputError, match=r"in degrees or millimetres, and the file says units = \"si\": give "
                                         r"joints_rad"):
        environment.load(f)
    f.write_text('units = "radians"\n' + text)
    with pytest.raises(InputError, match="units must be"):
        environment.load(f)


def test_an_si_alpha_is_converted():
    env = load_si("puma560_circle", {("objective", "alpha"): 0.1})
    assert env.objective.alpha == pytest.approx(0.1 / DEG ** 2, rel=1e-15)


def test_json_says_the_units(tmp_path):
    f = tmp_path / "si.toml"
    f.write_text(dump(to_si(tomllib.loads(resources.data("problems", "zhao2022_6x6.toml").read_text()))))
    env = environment.load(f)
    np.testing.assert_allclose(env.limits.velocity_deg_s, problems.task("zhao2022_6x6").limits.velocity_deg_s)
    code, out, err = run_cli("solve", "--env", f, "--json")
    assert code == 0, err
    assert json.loads(out)["units"] == {"angle": "deg", "length": "mm", "time": "s", "task_file": "si"}
