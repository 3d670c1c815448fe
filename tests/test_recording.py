"""Rerun recordings, read back with rerun's own reader and checked by ``rerun rrd verify``."""

import os
import subprocess
import sys
import textwrap
import types
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from alcpso import recording
from alcpso.solvers.result import Result

RATE = 4.0                                   # Hz: a 60 s trajectory gives 241 samples, fast to write
H75 = np.full(8, 7.5)
RERUN = Path(sys.executable).with_name("rerun")   # installed with rerun-sdk beside the interpreter


def _read(path):
    """entity path -> {"static": [record batches], "temporal": [record batches]} of the recording store."""
    from rerun.chunk import RrdReader

    out = defaultdict(lambda: {"static": [], "temporal": []})
    for chunk in RrdReader(path).stream():
        out[chunk.entity_path]["static" if chunk.is_static else "temporal"].append(chunk.to_record_batch())
    return out


def _series(entities, entity):
    """(times in s, values (rows, components)) of a Scalars entity, rows sorted by time."""
    batches = entities[entity]["temporal"]
    assert batches, f"no temporal data at {entity}"
    t = np.concatenate([b.column("time").cast(pa.int64()).to_numpy() for b in batches])
    v = np.array([row for b in batches for row in b.column("Scalars:scalars").to_pylist()], dtype=float)
    order = np.argsort(t, kind="stable")
    return t[order] / 1e9, v[order]


@pytest.fixture(scope="module")
def problem(env):
    from alcpso.task.problem import TimeJerkProblem

    return TimeJerkProblem.from_environment(env, k_t=0.5)


@pytest.fixture(scope="module")
def written(tmp_path_factory, problem, env):
    path = tmp_path_factory.mktemp("rrd") / "initial.rrd"
    recording.record_solution(path, problem, H75, env, rate_hz=RATE, metadata={"method": "initial"})
    return path


def test_entities_and_values_equal_the_trajectory(written, problem):
    entities = _read(written)
    J = problem.joints
    expected = {f"/{q}/q{j}" for q in recording.QUANTITIES for j in range(1, J + 1)}
    expected |= {f"/{q}/limits/q{j}" for q in ("velocity", "acceleration", "jerk") for j in range(1, J + 1)}
    expected |= {f"/position/knots/q{j}" for j in range(1, J + 1)}
    expected |= {"/knots", "/run", "/arm", "/arm/links", "/arm/joints", "/arm/tip", "/arm/trace",
                 "/arm/path", "/arm/plan_points", "/arm/knots"}
    assert expected <= set(entities)

    traj = problem.trajectory(H75)
    t, _ = _series(entities, "/position/q1")
    assert t[0] == 0.0 and t[-1] == traj.duration and len(t) == int(traj.duration * RATE) + 1
    np.testing.assert_allclose(np.diff(t), 1 / RATE, rtol=0, atol=1e-9)
    for order, q in enumerate(recording.QUANTITIES):
        want = traj(t, order)
        for j in range(J):
            tj, v = _series(entities, f"/{q}/q{j + 1}")
            np.testing.assert_array_equal(tj, t)
            np.testing.assert_allclose(v[:, 0], want[:, j], rtol=0, atol=1e-12)

    t_lim, v_lim = _series(entities, "/velocity/limits/q2")
    np.testing.assert_array_equal(t_lim, [0.0, traj.duration])
    V = problem.limits.velocity_deg_s[1]
    np.testing.assert_array_equal(v_lim, [[V, -V], [V, -V]])
    t_knots, q_knots = _series(entities, "/position/knots/q3")
    np.testing.assert_allclose(t_knots, traj.knot_times, atol=1e-9)
    np.testing.assert_allclose(q_knots[:, 0], traj.knot_positions[2], atol=1e-12)


def test_arm_follows_the_joint_trajectory(written, problem, env):
    from alcpso.models.robot import PlanarArm

    entities = _read(written)
    arm = PlanarArm.from_environment(env.robot)
    traj = problem.trajectory(H75)
    b = entities["/arm/links"]["temporal"]
    t = np.concatenate([x.column("time").cast(pa.int64()).to_numpy() for x in b]) / 1e9
    strips = [row[0] for x in b for row in x.column("LineStrips2D:strips").to_pylist()]
    chain = arm.joint_positions(np.deg2rad(traj(t, 0)))
    np.testing.assert_allclose(np.array(strips), chain, atol=0.01)      # float32 mm
    plan = entities["/arm/plan_points"]["static"][0].column("Points2D:positions").to_pylist()[0]
    want = arm.forward(np.deg2rad(problem.waypoints.T))
    np.testing.assert_allclose(np.array(plan), want, atol=0.01)
    assert np.allclose(want[0], [4000.0, 0.0], atol=1.0)              # the paper's start point


def test_metadata_and_blueprint(written):
    from rerun.chunk import RrdReader

    entities = _read(written)
    text = entities["/run"]["static"][0].column("TextDocument:text").to_pylist()[0][0]
    for key in ("method", "initial", "K_T", "alpha", "objective", "total time", "jerk integral"):
        assert key in text
    reader = RrdReader(written)
    [store] = reader.blueprints()
    classes = [row[0] for c in reader.stream(store=store)
               if "ViewBlueprint:class_identifier" in c.to_record_batch().schema.names
               for row in c.to_record_batch().column("ViewBlueprint:class_identifier").to_pylist()]
    assert sorted(classes) == sorted(["2D", "TextDocument", "TextLog"] + ["TimeSeries"] * 4)


def test_rerun_verify_accepts_the_file(written, tmp_path):
    assert RERUN.is_file(), f"rerun CLI not found at {RERUN}; it ships with rerun-sdk"
    p = subprocess.run([str(RERUN), "rrd", "verify", str(written)], capture_output=True, text=True,
                       env={**os.environ, "CI": "1"}, cwd=tmp_path, timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "verified without error" in p.stdout + p.stderr


def test_same_run_same_content_and_no_wall_clock(written, problem, env, tmp_path):
    """The same run, written again in a fresh process: the same recording id and content."""
    again = tmp_path / "again.rrd"
    code = textwrap.dedent(f"""
        import numpy as np
        from alcpso import recording
        from alcpso.task import environment
        from alcpso.task.problem import TimeJerkProblem
        env = environment.load()
        p = TimeJerkProblem.from_environment(env, k_t=0.5)
        recording.record_solution({str(again)!r}, p, np.full(8, 7.5), env, rate_hz={RATE},
                                  metadata={{"method": "initial"}})
    """)
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
    a, b = recording.content(written), recording.content(again)
    assert a == b
    timelines = {tl for row in a for tl in row[4]}
    assert timelines == {"time", "blueprint"}                         # no log_time, no log_tick
    assert not any("start_time" in col for row in a for col in row[5])
    ids = {row[1] for row in a if row[0] == "recording"}
    assert len(ids) == 1 and ids.pop().startswith("alcpso/")
    # a different run gets a different recording id, so that two files opened together stay apart
    other = recording.record_solution(tmp_path / "other.rrd", problem, H75 * 1.1, env, rate_hz=RATE)
    assert {r[1] for r in recording.content(other) if r[0] == "recording"} != \
           {r[1] for r in a if r[0] == "recording"}


def test_record_result_leaves_out_the_wall_time(problem, env, tmp_path):
    runs = [Result.at(problem, H75, method="sqp", nit=3, nfev=30, wall_s=w, seed=None, message="test")
            for w in (0.1, 9.9)]
    paths = [recording.record_result(tmp_path / f"r{i}.rrd", problem, r, env, rate_hz=1.0)
             for i, r in enumerate(runs)]
    assert recording.content(paths[0]) == recording.content(paths[1])
    text = _read(paths[0])["/run"]["static"][0].column("TextDocument:text").to_pylist()[0][0]
    assert "sqp" in text and "wall" not in text


def test_show_without_the_notebook_extra_says_how_to_open(written, tmp_path, monkeypatch, capsys, caplog):
    monkeypatch.setitem(sys.modules, "rerun_notebook", None)          # `import rerun_notebook` fails
    caplog.set_level("INFO", logger="alcpso")
    assert recording.show(written, name="recordings/initial.rrd") is None
    assert capsys.readouterr().out == ""                              # the library prints nothing
    [line] = caplog.messages
    assert "rerun recordings/initial.rrd" in line and 'pip install "rerun-sdk[notebook]"' in line
    recording.show(written)                                            # named by its path by default
    assert f"rerun {written}" in caplog.messages[-1]
    with pytest.raises(FileNotFoundError):
        recording.show(tmp_path / "missing.rrd")


def test_show_with_the_notebook_extra_feeds_a_viewer(written, tmp_path, monkeypatch, capsys, caplog):
    pytest.importorskip("rerun_notebook", reason="rerun's notebook extra is not installed")
    import IPython
    from rerun.chunk import RrdReader
    from rerun.notebook import Viewer

    caplog.set_level("INFO", logger="alcpso")
    assert recording.show(written, name="r.rrd") is None                # no kernel: the line, no pip hint
    assert caplog.messages == ["open r.rrd with: rerun r.rrd"]
    kernel = types.SimpleNamespace(kernel=object())                   # as in a kernel, no frontend
    monkeypatch.setattr(IPython, "get_ipython", lambda: kernel)
    shown = []
    monkeypatch.setattr(Viewer, "display", lambda self, *a, **k: shown.append(self))
    viewer = recording.show(written, width=800, height=500)
    assert isinstance(viewer, Viewer) and shown == [viewer]
    # what waits for the frontend (rerun-notebook 0.41's queue): every chunk of the file, blueprint too

    def chunks(path, counts):
        reader = RrdReader(path)
        for store in [*reader.recordings(), *reader.blueprints()]:
            counts[store.kind] += sum(1 for _ in reader.stream(store=store))
        return counts

    queued = defaultdict(int)
    for i, (_, buffers) in enumerate(viewer._viewer._event_queue):     # one rrd stream per message
        (tmp_path / f"{i}.rrd").write_bytes(buffers[0])
        chunks(tmp_path / f"{i}.rrd", queued)
    assert queued == chunks(written, defaultdict(int)) and set(queued) == {"recording", "blueprint"}


def test_without_arm_and_atomic_replace(problem, tmp_path):
    target = tmp_path / "sub" / "plain.rrd"
    traj = problem.trajectory(H75)
    recording.record(target, traj, rate_hz=1.0)
    entities = _read(target)
    assert "/position/q1" in entities and not any(e.startswith("/arm") for e in entities)
    assert not any(e.startswith("/velocity/limits") for e in entities)
    before = target.read_bytes()
    from alcpso.models.robot import PlanarArm

    with pytest.raises(ValueError, match="joints"):                  # a bad input leaves the old file
        recording.record(target, traj, rate_hz=1.0, arm=PlanarArm((1.0, 1.0)))
    with pytest.raises(ValueError, match="rate"):
        recording.record(target, traj, rate_hz=0.0)
    assert target.read_bytes() == before
    assert sorted(p.name for p in target.parent.iterdir()) == ["plain.rrd"]   # no temp files left


def test_import_alcpso_does_not_import_rerun():
    code = ("import sys, alcpso, alcpso.recording, alcpso.cli, alcpso.solvers; "
            "assert not [m for m in sys.modules if m == 'rerun' or m.startswith(('rerun.', 'rerun_'))], "
            "sorted(m for m in sys.modules if 'rerun' in m)")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


_STUB_CLI = textwrap.dedent("""
    # alcpso solve with the solver replaced by the initial trajectory: this checks the CLI's
    # plumbing and its imports, not a solver.
    import sys
    import alcpso.solvers as solvers
    from alcpso.solvers.result import Result

    def stub(problem, method="alcpso", env=None, seed=None):
        return Result.at(problem, problem.uniform_start(), method=method, nit=0, nfev=1, wall_s=0.0,
                         seed=seed, message="stub")

    solvers.solve = stub
    from alcpso.cli import main
    code = main(sys.argv[1:])
    imported = sorted(m for m in sys.modules if m == "rerun" or m.startswith("rerun."))
    assert bool(imported) == ("--rrd" in sys.argv), imported
    sys.exit(code)
""")


def _stub_cli(*args):
    p = subprocess.run([sys.executable, "-c", _STUB_CLI, *map(str, args)], capture_output=True, text=True,
                       timeout=60)
    return p.returncode, p.stdout, p.stderr


@pytest.mark.slow
def test_cli_solve_rrd(tmp_path):
    code, out, err = _stub_cli("solve", "--method", "sqp", "--json")      # no --rrd: no rerun import
    assert code == 0, err
    target = tmp_path / "out.rrd"
    code, out, err = _stub_cli("solve", "--method", "sqp", "--seed", "7", "--rrd", target, "--rate", "2")
    assert code == 0, err
    entities = _read(target)
    assert "/arm/links" in entities and "/velocity/q3" in entities
    t, _ = _series(entities, "/position/q1")
    assert len(t) == 2 * 60 + 1
    text = entities["/run"]["static"][0].column("TextDocument:text").to_pylist()[0][0]
    assert "| method | sqp |" in text and "| seed | 7 |" in text
    code, _, err = _stub_cli("solve", "--rate", "2")
    assert code == 2 and "--rate goes with --csv or --rrd" in err


def test_urdf_visuals_read_primitives_and_meshes(tmp_path):
    """Every URDF geometry is read with its origin and colour; a mesh not found is left out, with a
    warning."""
    from alcpso.recording.visuals import urdf_visuals

    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "part.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "arm.urdf").write_text("""<robot name="t">
      <material name="red"><color rgba="1 0 0 1"/></material>
      <link name="a">
        <visual><origin xyz="0 0 0.5" rpy="0 1.5707963267948966 0"/>
          <geometry><box size="0.1 0.2 0.3"/></geometry><material name="red"/></visual>
        <visual><geometry><sphere radius="0.05"/></geometry></visual>
      </link>
      <link name="b">
        <visual><geometry><cylinder radius="0.04" length="0.3"/></geometry>
          <material name="x"><color rgba="0 0 1 0.5"/></material></visual>
        <visual><geometry><mesh filename="package://t/meshes/part.obj" scale="0.001 0.001 0.001"/>
          </geometry></visual>
        <visual><geometry><mesh filename="package://t/meshes/gone.stl"/></geometry></visual>
      </link>
      <link name="c"><visual><geometry><sphere radius="1"/></geometry></visual></link>
    </robot>""")
    with pytest.warns(RuntimeWarning, match="gone.stl.*not found"):
        v = urdf_visuals(tmp_path / "arm.urdf", ["a", "b"])
    assert [(x.link, x.kind) for x in v] == [("a", "box"), ("a", "sphere"), ("b", "cylinder"), ("b", "mesh")]
    assert v[0].size == (0.1, 0.2, 0.3) and v[0].color == (255, 0, 0, 255) and v[1].color is None
    np.testing.assert_allclose(v[0].origin[:3, 3], [0, 0, 0.5])
    np.testing.assert_allclose(v[0].origin[:3, :3] @ [0, 0, 1], [1, 0, 0], atol=1e-12)   # pitch: z to x
    assert v[2].size == (0.04, 0.3) and v[2].color == (0, 0, 255, 128)
    assert v[3].mesh == tmp_path / "meshes" / "part.obj" and v[3].size == (0.001, 0.001, 0.001)


def test_a_mesh_outside_the_urdfs_folders_or_too_large_is_not_embedded(tmp_path, monkeypatch):
    """A recording may be shared and embeds its meshes: one named by file:///... or ../.. from anywhere
    on the machine, or one of any size, was read into it. Only the URDF's folder and the one above it
    are looked in, each mesh at most MAX_MESH_BYTES; the rest is one warning."""
    from alcpso.recording import visuals

    pkg = tmp_path / "pkg"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    (tmp_path / "secret.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (pkg / "meshes" / "big.obj").write_text("v 0 0 0\n" * 100)
    (pkg / "meshes" / "ok.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    mesh = '<visual><geometry><mesh filename="{}"/></geometry></visual>'
    (pkg / "urdf" / "arm.urdf").write_text(f"""<robot name="t"><link name="a">
      {mesh.format("file://" + str(tmp_path / "secret.obj"))}
      {mesh.format("package://pkg/../../secret.obj")}
      {mesh.format("../meshes/big.obj")}
      {mesh.format("package://pkg/meshes/ok.obj")}
    </link></robot>""")
    monkeypatch.setattr(visuals, "MAX_MESH_BYTES", 200)
    with pytest.warns(RuntimeWarning) as said:
        v = visuals.urdf_visuals(pkg / "urdf" / "arm.urdf", ["a"])
    assert [x.mesh for x in v] == [pkg / "meshes" / "ok.obj"]
    assert len(said) == 1 and "3 meshes are not drawn" in str(said[0].message)
    assert "outside the URDF's folder" in str(said[0].message)


@pytest.mark.parametrize("shape, needle", [
    ('<cylinder radius="abc" length="0.1"/>', "<cylinder radius> = 'abc' is not 1 number"),
    ('<box size="0.1 0.1"/>', "<box size> = '0.1 0.1' has 2 number(s), not 3"),
    ('<sphere radius="-1"/>', "<sphere radius> = '-1' is not a size"),
    ('<cylinder radius="0.1"/>', "<cylinder length> is missing"),
    ('<mesh/>', "<mesh> has no filename"),
])
def test_a_bad_visual_is_one_line_before_the_solve(shape, needle, tmp_path, capsys):
    """--rrd with <cylinder radius="abc"/> failed after the solve and wrote no recording: every shape is
    checked with the rest of the URDF, before anything runs."""
    from alcpso import cli
    from alcpso.base import resources

    urdf = resources.data("robots", "ur5.urdf").read_text()
    bad = urdf.replace('<cylinder radius="0.075" length="0.06"/>', shape, 1)
    assert bad != urdf
    (tmp_path / "robots").mkdir()
    (tmp_path / "problems").mkdir()
    (tmp_path / "robots" / "ur5.urdf").write_text(bad)
    task = tmp_path / "problems" / "task.toml"
    task.write_text(resources.data("problems", "ur5_polyline.toml").read_text())
    code = cli.main(["solve", "--env", str(task), "--rrd", str(tmp_path / "x.rrd")])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and err.count("\n") == 1, err
    assert not (tmp_path / "x.rrd").exists()


def test_urdf_arm_is_drawn_with_its_visuals(tmp_path):
    """The UR5's cylinders move with its links: each link's transform over time is Pinocchio's placement."""
    pytest.importorskip("pinocchio")
    from alcpso.base import resources
    from alcpso.models.robot import from_environment
    from alcpso.task import environment
    from alcpso.task.problem import TimeJerkProblem

    env = environment.load(resources.data("problems", "ur5_polyline.toml"))
    problem = TimeJerkProblem.from_environment(env)
    h = problem.uniform_start()
    f = recording.record_solution(tmp_path / "ur5.rrd", problem, h, env, rate_hz=RATE)
    entities = _read(f)
    links = ["base_link", "shoulder_pan_link", "shoulder_lift_link", "elbow_link", "wrist_1_link",
             "wrist_2_link", "wrist_3_link"]
    assert {f"/arm/visuals/{link}" for link in links} <= set(entities)
    assert "/arm/links" in entities                                       # the sticks stay
    cylinder = entities["/arm/visuals/shoulder_lift_link/1"]["static"]
    names = {n for b in cylinder for n in b.schema.names}
    assert {"Cylinders3D:lengths", "Cylinders3D:radii", "Transform3D:translation"} <= names
    b = entities["/arm/visuals/elbow_link"]["temporal"]
    t = np.concatenate([x.column("time").cast(pa.int64()).to_numpy() for x in b]) / 1e9
    xyz = np.array([row[0] for x in b for row in x.column("Transform3D:translation").to_pylist()])
    arm = from_environment(env.robot)
    want = arm.link_placements(np.deg2rad(problem.trajectory(h)(t, 0)), ["elbow_link"])[:, 0, :3, 3]
    np.testing.assert_allclose(xyz, want, atol=0.01)
