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


def panda_text(limits: str) -> str:
    """The shipped Panda task with its [limits] replaced, its URDF named by an absolute path."""
    from alcpso.base import resources

    text = resources.data("problems", "panda_rectangle.toml").read_text()
    urdf = resources.data("robots", "panda_inertial.urdf")
    text = text.replace('urdf = "../robots/panda_inertial.urdf"', f'urdf = "{urdf}"')
    start = text.index("[limits]")
    end = text.index("\n[", start + 1)
    return text[:start] + "[limits]\n" + limits + text[end:]


def test_velocity_and_effort_limits_as_the_urdf_states_them(tmp_path):
    """A URDF's <limit velocity effort> are the robot's own: velocity_deg_s left out is the chain's
    velocities in deg/s, torque_nm = "robot" its efforts, exactly (no rounding by hand)."""
    import xml.etree.ElementTree as ET

    from alcpso.base import resources

    root = ET.parse(resources.data("robots", "panda_inertial.urdf")).getroot()
    chain = [j for j in root.findall("joint") if j.get("type") == "revolute"][:7]
    velocity = [float(j.find("limit").get("velocity")) for j in chain]
    effort = [float(j.find("limit").get("effort")) for j in chain]
    env = environment.load(write(tmp_path, panda_text(
        'acceleration_deg_s2 = 500.0\njerk_deg_s3 = 200000.0\ntotal_time_s = 60.0\ntorque_nm = "robot"\n')))
    assert env.limits.velocity_deg_s == pytest.approx(np.rad2deg(velocity), rel=1e-15)
    assert env.limits.torque_nm == tuple(effort)
    env = environment.load(write(tmp_path, panda_text(
        'velocity_deg_s = 100.0\nacceleration_deg_s2 = 500.0\njerk_deg_s3 = 200000.0\ntotal_time_s = 60.0\n')))
    assert env.limits.velocity_deg_s == (100.0,) * 7 and env.limits.torque_nm is None


REST = "jerk_deg_s3 = 200000.0\ntotal_time_s = 60.0\n"


@pytest.mark.parametrize("limits, urdf_edit, needle", [
    ("", None, None),     # a joint-space task: no URDF to read
    ('acceleration_deg_s2 = "robot"\n' + REST, None, "missing key 'acceleration_deg_s2' (a URDF states velocity"),
    ("acceleration_deg_s2 = 500.0\n" + REST, ('velocity="2.175"', 'velocity="0"'),
     "from the URDF's <limit velocity> of joint 'panda_joint1': '0' is not a positive number"),
])
def test_limits_from_the_urdf_refused_where_it_cannot_give_them(limits, urdf_edit, needle, tmp_path):
    from alcpso.base import resources

    if needle is None:                  # a joint-space task: "robot" needs a URDF
        text = MINIMAL.replace("velocity_deg_s = [10.0, 20.0]", 'velocity_deg_s = "robot"')
        with pytest.raises(InputError, match='velocity_deg_s = "robot" needs a \\[robot\\] with model = "urdf"'):
            environment.load(write(tmp_path, text))
        return
    text = panda_text(limits)
    if urdf_edit is not None:
        urdf = resources.data("robots", "panda_inertial.urdf").read_text().replace(*urdf_edit, 1)
        (tmp_path / "arm.urdf").write_text(urdf)
        text = text.replace(str(resources.data("robots", "panda_inertial.urdf")), str(tmp_path / "arm.urdf"))
    with pytest.raises(InputError, match=needle.replace("(", "\\(").replace("[", "\\[")):
        environment.load(write(tmp_path, text))


PANDA_LIMITS = {"velocity": [2.175] * 4 + [2.61] * 3, "acceleration": [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
                "jerk": [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0]}


def joint_limits_yaml(drop: str | None = None) -> str:
    """MoveIt's joint_limits.yaml for the Panda (Franka's published limits), as moveit_resources has it."""
    lines = ["# joint_limits.yaml", "default_velocity_scaling_factor: 0.1", "joint_limits:"]
    for j in range(7):
        lines.append(f"  panda_joint{j + 1}:")
        for kind, values in PANDA_LIMITS.items():
            on = not (drop == kind and j == 6)
            lines += [f"    has_{kind}_limits: {'true' if on else 'false'}", f"    max_{kind}: {values[j]}"]
    return "\n".join(lines) + "\n"


def test_limits_from_moveits_joint_limits_yaml(tmp_path):
    """[robot] joint_limits names MoveIt's joint_limits.yaml: what [limits] leaves out comes from it (rad/s,
    rad/s², rad/s³ to degrees, exactly), where it has the limit; what [limits] gives wins."""
    (tmp_path / "joint_limits.yaml").write_text(joint_limits_yaml())
    text = panda_text("total_time_s = 60.0\n").replace('tip_link = "panda_link8"',
                                                        'tip_link = "panda_link8"\njoint_limits = "joint_limits.yaml"')
    env = environment.load(write(tmp_path, text))
    for key, kind in (("velocity_deg_s", "velocity"), ("acceleration_deg_s2", "acceleration"), ("jerk_deg_s3", "jerk")):
        assert getattr(env.limits, key) == pytest.approx(np.rad2deg(PANDA_LIMITS[kind]), rel=1e-15), key
    given = text.replace("total_time_s = 60.0", "total_time_s = 60.0\njerk_deg_s3 = 1e5")
    env = environment.load(write(tmp_path, given))
    assert env.limits.jerk_deg_s3 == (1e5,) * 7
    (tmp_path / "joint_limits.yaml").write_text(joint_limits_yaml(drop="jerk"))
    with pytest.raises(InputError, match="no has_jerk_limits: true with max_jerk for joint 'panda_joint7'"):
        environment.load(write(tmp_path, text))


def test_joint_ranges_from_moveits_yaml_else_the_urdf(tmp_path):
    """position_deg left out: joint_limits.yaml's min/max_position where has_position_limits is true, else the
    URDF's <limit lower upper>; given in [limits], it wins; a yaml range that is none is one line."""
    extra = "  panda_joint2:\n    has_position_limits: true\n    min_position: -0.5\n    max_position: 0.25\n"
    (tmp_path / "joint_limits.yaml").write_text(joint_limits_yaml().replace("  panda_joint2:\n", extra, 1))
    text = panda_text("total_time_s = 60.0\n").replace('tip_link = "panda_link8"',
                                                        'tip_link = "panda_link8"\njoint_limits = "joint_limits.yaml"')
    env = environment.load(write(tmp_path, text))
    assert env.limits.position_deg[1] == pytest.approx(tuple(np.rad2deg([-0.5, 0.25])), rel=1e-15)
    assert env.limits.position_deg[0] == pytest.approx(tuple(np.rad2deg([-2.8973, 2.8973])), rel=1e-15)
    given = text.replace("total_time_s = 60.0", "total_time_s = 60.0\nposition_deg = " + str([[-10.0, 10.0]] * 7))
    assert environment.load(write(tmp_path, given)).limits.position_deg == ((-10.0, 10.0),) * 7
    (tmp_path / "joint_limits.yaml").write_text(joint_limits_yaml().replace("  panda_joint2:\n",
                                                                            extra.replace("-0.5", "0.3"), 1))
    with pytest.raises(InputError, match="position_deg from joint_limits.yaml's min/max_position of 'panda_joint2'"):
        environment.load(write(tmp_path, text))


@pytest.mark.parametrize("content, needle", [
    ("joint_limits: [1, 2\n", "is not YAML"),
    ("limits:\n  a: 1\n", "has no 'joint_limits:' table of joints"),
    ("joint_limits:\n  panda_joint1: 3\n", "has no 'joint_limits:' table of joints"),
])
def test_a_bad_joint_limits_yaml_is_one_line(content, needle, tmp_path):
    (tmp_path / "joint_limits.yaml").write_text(content)
    text = panda_text("total_time_s = 60.0\n").replace('tip_link = "panda_link8"',
                                                        'tip_link = "panda_link8"\njoint_limits = "joint_limits.yaml"')
    with pytest.raises(InputError, match=needle):
        environment.load(write(tmp_path, text))
