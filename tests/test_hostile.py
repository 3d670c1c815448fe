"""Issue 19: the newer commands (study, pareto, reproduce, URDF arms, --rrd) under hostile input,
concurrency and odd files. Nothing a user had is lost, nothing hangs or exhausts the machine, and a
mistake is one line and exit 2. The concurrency cases use two real processes."""

from __future__ import annotations

import contextlib
import json
import os
import re
import resource
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, HTTPServer
from pathlib import Path

import numpy as np
import pytest

from alcpso import cli, reproduce
from alcpso.base import folders, inputs, outputs
from alcpso.base.errors import InputError
from alcpso.task import environment
from tests.conftest import LIMITS, write

ROOT = Path(__file__).resolve().parents[1]
ENV = ROOT / "alcpso" / "environment.toml"


def run(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line(code, err, needle):
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert needle in err, err


def _limit_memory():                    # a run that would read or allocate without bound fails, not the machine
    resource.setrlimit(resource.RLIMIT_AS, (4 * 2**30, 4 * 2**30))


def cli_process(*args, timeout=60, cwd=None, **kw):
    """The CLI as a user runs it, in its own process, with 4 GiB of address space and a deadline."""
    return subprocess.run([sys.executable, "-m", "alcpso", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or ROOT, timeout=timeout, preexec_fn=_limit_memory, **kw)


@pytest.fixture
def holder(tmp_path):
    """Another process that holds a folder's lock, as a running study, pareto or reproduce does."""
    procs = []

    def hold(folder: Path):
        folder.mkdir(parents=True, exist_ok=True)
        code = ("import sys, time; from alcpso.base.folders import folder_lock\n"
                f"with folder_lock({str(folder)!r}):\n    print('held', flush=True); time.sleep(120)\n")
        p = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdout=subprocess.PIPE, text=True)
        procs.append(p)
        assert p.stdout.readline().strip() == "held"
        return p

    yield hold
    for p in procs:
        p.kill()
        p.wait()


# ------------------------------------------------------------------------------ data loss

def test_a_second_study_into_one_out_is_refused(tmp_path, holder):
    holder(tmp_path / "cc1")
    p = cli_process("study", "--env", ENV, "--methods", "sqp", "--kt", "1", "--seeds", "1", "--out",
                    tmp_path / "cc1")
    one_line(p.returncode, p.stderr, "another study run is writing into this folder")
    assert not (tmp_path / "cc1" / "runs.parquet").exists()


@pytest.mark.slow
def test_two_real_studies_into_one_out_one_refused(tmp_path):
    """Two `alcpso study` processes at once: the second is refused while the first holds the folder, and
    writes nothing there; the first goes on to its own end (here: no scheduler answers, so no table)."""
    out = tmp_path / "cc"
    args = [sys.executable, "-m", "alcpso", "study", "--env", str(ENV), "--methods", "sqp", "--kt", "1",
            "--seeds", "2", "--out", str(out), "--scheduler", "tcp://127.0.0.1:1"]   # refused after the lock
    # a scheduler nobody listens on: each holds the lock for the 10 s probe, so the two overlap
    a = subprocess.Popen(args, cwd=ROOT, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    b = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=60)
    _, a_err = a.communicate(timeout=60)
    one_line(b.returncode, b.stderr, "another study run is writing into this folder")
    one_line(a.returncode, a_err, "no Dask scheduler answered")
    assert sorted(p.name for p in out.iterdir()) == [], list(out.iterdir())   # the lock file is gone too


def test_a_second_pareto_and_reproduce_into_one_out_are_refused(tmp_path, holder, capsys):
    holder(tmp_path / "p")
    one_line(*run(capsys, "pareto", "--points", "2", "--workers", "1", "--out", tmp_path / "p")[::2],
             "another alcpso pareto run is writing into this folder")
    holder(tmp_path / "r")
    one_line(*run(capsys, "reproduce", "--only", "02", "--budget", "quick", "--out", tmp_path / "r")[::2],
             "another alcpso reproduce run is writing into this folder")


def test_reproduce_merges_the_manifest_it_finds_at_the_end(tmp_path):
    """A run's manifest keeps what another run listed meanwhile, not only its own files."""
    out, staging = tmp_path / "out", tmp_path / "out" / ".staging-x"
    (out / "notebooks").mkdir(parents=True)
    (out / "notebooks" / "01.ipynb").write_text("{}")               # written by another run meanwhile
    (out / reproduce.staging.MANIFEST).write_text(json.dumps({"files": ["notebooks/01.ipynb"], "failed": []}))
    (staging / "notebooks").mkdir(parents=True)
    (staging / "notebooks" / "02.ipynb").write_text("{}")
    reproduce.staging._swap(staging, out, {"files": [], "failed": []})       # this run read an empty manifest
    listed = json.loads((out / reproduce.staging.MANIFEST).read_text())["files"]
    assert sorted(listed) == ["notebooks/01.ipynb", "notebooks/02.ipynb"]


@pytest.mark.parametrize("entry", ["../victim.txt", "VICTIM", "notebooks/../../victim.txt", "./x", ""])
def test_a_manifest_naming_a_file_outside_out_loses_nothing(tmp_path, capsys, entry):
    """A manifest is data a user (or anyone) can edit: what it lists is removed only inside --out."""
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    out = tmp_path / "out"
    out.mkdir()
    entry = str(victim) if entry == "VICTIM" else entry
    (out / reproduce.staging.MANIFEST).write_text(json.dumps({"files": [entry], "failed": [entry]}))
    one_line(*run(capsys, "reproduce", "--only", "02", "--budget", "quick", "--out", out)[::2],
             "which is not a file inside the folder")
    assert victim.read_text() == "precious\n"


def test_a_folder_of_out_turned_into_a_link_leads_no_removal_outside(tmp_path):
    """The manifest lists sub/x.txt; sub is now a link to a folder of the user's: x.txt there stays."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "x.txt").write_text("precious\n")
    out, staging = tmp_path / "out", tmp_path / "out" / ".staging-x"
    out.mkdir()
    (out / "sub").symlink_to(elsewhere)
    (out / reproduce.staging.MANIFEST).write_text(json.dumps({"files": ["sub/x.txt"], "failed": ["sub/x.txt"]}))
    (staging / "notebooks").mkdir(parents=True)
    (staging / "notebooks" / "02.ipynb").write_text("{}")
    owned = reproduce.staging._read_manifest(out)
    reproduce.staging._swap(staging, out, owned)
    reproduce.staging._keep_failed(out / ".staging-x", out, owned) if (out / ".staging-x").exists() else None
    assert (elsewhere / "x.txt").read_text() == "precious\n"
    assert (out / "notebooks" / "02.ipynb").is_file()


@pytest.mark.parametrize("meddle", ["file", "symlink"])
def test_a_front_csv_put_there_while_pareto_computes_stays(tmp_path, capsys, monkeypatch, meddle):
    """The target is checked again just before the rename: what a user put there meanwhile is kept."""
    from alcpso import pareto

    out, outside = tmp_path / "p", tmp_path / "outside.csv"
    outside.write_text("precious\n")
    real = pareto.front

    def meddling(*args, **kwargs):
        df = real(*args, **kwargs)
        if meddle == "file":
            (out / "front.csv").write_text("mine\n")
        else:
            (out / "front.csv").symlink_to(outside)
        return df

    monkeypatch.setattr(pareto, "front", meddling)
    code, _, err = run(capsys, "pareto", "--points", "2", "--workers", "1", "--out", out)
    assert code == 2 and "Traceback" not in err and "front.csv is " in err.splitlines()[-1], err
    assert outside.read_text() == "precious\n"
    if meddle == "file":
        assert (out / "front.csv").read_text() == "mine\n"
    else:
        assert (out / "front.csv").is_symlink()
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]


def test_pareto_never_replaces_a_users_front_csv_nor_writes_through_a_symlink(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "front.csv").write_text("my own front\n")
    one_line(*run(capsys, "pareto", "--points", "2", "--workers", "1", "--out", mine)[::2],
             "front.csv is not a file that alcpso pareto wrote")
    assert (mine / "front.csv").read_text() == "my own front\n"
    outside = tmp_path / "outside.csv"
    outside.write_text("precious\n")
    linked = tmp_path / "linked"
    linked.mkdir()
    (linked / "front.csv").symlink_to(outside)
    one_line(*run(capsys, "pareto", "--points", "2", "--workers", "1", "--out", linked)[::2], "is a symlink")
    assert outside.read_text() == "precious\n"


def test_pareto_replaces_its_own_front_csv(tmp_path, capsys, monkeypatch):
    from alcpso import pareto

    def tiny(env, points, method, map, seed):
        import pandas as pd

        df = pd.DataFrame({"scheme": ["weighted"], "k_t": [1.0], "tau": [60.0], "total_time": [7.0],
                           "jerk_integral": [1.0], "objective": [1.0], "max_violation": [0.0],
                           "feasible": [True], "h": [[1.0] * 8], "nfev": [1]})
        df.attrs.update(t_min=7.0, anchor_nfev=0)
        return df

    monkeypatch.setattr(pareto, "front", tiny)
    for _ in range(2):                  # the second run replaces the file the first wrote
        code, _, err = run(capsys, "pareto", "--points", "2", "--workers", "1", "--out", tmp_path / "p")
        assert code == 0, err
    (tmp_path / "p" / "front.csv").write_text("edited by hand\n")   # now the user's
    one_line(*run(capsys, "pareto", "--points", "2", "--workers", "1", "--out", tmp_path / "p")[::2],
             "not a file that alcpso pareto wrote (or it was edited since)")


def _table(tmp_path, task: Path, out: Path, resume=False, say=None):
    from alcpso import study

    return study.study({task.stem: environment.load(task)}, ["sqp"], [1.0], 1, out=out, resume=resume,
                       progress=say or (lambda line: None))


def test_study_resume_refuses_a_runs_csv_symlink(tmp_path):
    out = tmp_path / "s"
    _table(tmp_path, ENV, out)
    outside = tmp_path / "outside.csv"
    outside.write_text("precious\n")
    (out / "runs.csv").unlink()
    (out / "runs.csv").symlink_to(outside)
    with pytest.raises(InputError, match="runs.csv is a symlink"):
        _table(tmp_path, ENV, out, resume=True)
    assert outside.read_text() == "precious\n"


# ------------------------------------------------------------------------------ wrong answers

def test_study_resume_reruns_a_task_whose_file_changed(tmp_path):
    task = tmp_path / "task.toml"
    shutil.copy(ENV, task)
    out = tmp_path / "s"
    first = _table(tmp_path, task, out)
    task.write_text(re.sub(r"velocity_deg_s = [0-9.]+", "velocity_deg_s = 40.0", task.read_text()))
    lines = []
    again = _table(tmp_path, task, out, resume=True, say=lines.append)
    assert lines[0].startswith("study: 1 run on") and "task file has changed" in lines[0], lines[0]
    assert again["objective"][0] != first["objective"][0]
    assert again["task_hash"][0] != first["task_hash"][0]
    lines.clear()
    _table(tmp_path, task, out, resume=True, say=lines.append)       # unchanged now: nothing to run
    assert lines[0].startswith("study: 0 runs"), lines[0]


URDF_JOINT = ('<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
              '<origin xyz="0.1 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>{extra}'
              '<limit lower="-7" upper="7" effort="1" velocity="1"/></joint>')


def urdf(folder: Path, joints, links=("base", "l1", "l2", "tool")) -> str:
    body = ['<robot name="t">'] + [f'<link name="{name}"/>' for name in links]
    body += [URDF_JOINT.format(name=n, parent=p, child=c, extra=x) for n, p, c, x in joints]
    (folder / "arm.urdf").write_text("\n".join(body + ["</robot>"]))
    return write(folder, '[robot]\nmodel = "urdf"\nurdf = "arm.urdf"\nbase_link = "base"\ntip_link = "tool"\n'
                     'start_deg = [0, 0, 0]\n[path]\nkind = "line"\nstart_mm = [0, 0, 0]\nend_mm = [1, 0, 0]\n'
                     f'ramp_mm = 0.1\nramp_time_s = 1.0\nplan_points = 2\n{LIMITS}')


CHAIN = [("j1", "base", "l1", ""), ("j2", "l1", "l2", ""), ("j3", "l2", "tool", "")]
URDF_BAD = {
    "mimic": ([CHAIN[0], CHAIN[1], ("j3", "l2", "tool", '<mimic joint="j2" multiplier="2"/>')],
              "joint 'j3' on the chain mimics 'j2'; coupled joints are not supported"),
    "two parents": (CHAIN + [("j4", "base", "l2", "")], "link 'l2' has two parents (joints 'j2' and 'j4')"),
    "cycle": ([("j1", "base", "l1", ""), ("j2", "tool", "l2", ""), ("j3", "l2", "tool", "")],
              "the joints form a cycle through link"),
    "cycle through the base": ([("j0", "l1", "base", "")] + CHAIN, "the joints form a cycle through link"),
    "undeclared link": ([CHAIN[0], ("j2", "l1", "elbow", ""), CHAIN[2]],
                        "joint 'j2' names child link 'elbow', which no <link> declares"),
    "no name": ([CHAIN[0], ("", "l1", "l2", ""), CHAIN[2]], "a <joint> has no name"),
}


@pytest.mark.parametrize("case", sorted(URDF_BAD))
def test_a_urdf_that_is_not_a_tree_is_one_line(case, tmp_path):
    """Before Pinocchio is called, and without hanging (a cycle used to loop, growing 45 MB/s)."""
    joints, needle = URDF_BAD[case]
    p = cli_process("ik", "--env", urdf(tmp_path, joints), timeout=30)
    one_line(p.returncode, p.stderr, needle)


def test_a_well_formed_urdf_chain_still_loads(tmp_path):
    pytest.importorskip("pinocchio")
    from alcpso.models import robot

    urdf(tmp_path, CHAIN)
    arm = robot.URDFArm(tmp_path / "arm.urdf", "base", "tool")
    assert arm.joint_names == ("j1", "j2", "j3")


@pytest.mark.parametrize("links, chain", [
    (("base", "l1", "l2", "j3"), [CHAIN[0], CHAIN[1], ("j3", "l2", "j3", "")]),              # tip named as a joint
    (("universe", "l1", "l2", "tool"), [("j1", "universe", "l1", ""), CHAIN[1], CHAIN[2]]),  # Pinocchio's root
])
def test_a_link_that_shares_a_frame_name_is_still_its_own_link(tmp_path, links, chain):
    """Pinocchio names a frame for every joint and calls its root "universe": the link is its BODY frame."""
    pytest.importorskip("pinocchio")
    from alcpso.models import robot

    urdf(tmp_path, chain, links)
    arm = robot.URDFArm(tmp_path / "arm.urdf", links[0], links[-1])
    np.testing.assert_allclose(arm.forward(np.zeros(3)), [300.0, 0.0, 0.0], atol=1e-9)   # three 0.1 m hops


INERTIAL = ('<inertial><mass value="{m}"/>'
            '<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>')
URDF_UNPHYSICAL = {   # case: (what replaces l1's inertial, or a joint's part, needle)
    "nan inertia": (INERTIAL.format(m=1, ixx="nan", iyy=1, izz=1), "<inertia ixx> = 'nan' is not finite"),
    "inf inertia": (INERTIAL.format(m=1, ixx="inf", iyy=1, izz=1), "<inertia ixx> = 'inf' is not finite"),
    "no inertia": ('<inertial><mass value="1"/></inertial>', "has no <inertia>"),
    "no mass": ('<inertial><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>', "has no <mass>"),
    "negative mass": (INERTIAL.format(m=-1, ixx=1, iyy=1, izz=1), "<mass value> = -1 kg"),
    "huge mass": (INERTIAL.format(m="1e300", ixx=1, iyy=1, izz=1), "<mass value> = 1e+300 kg"),
    "not psd": (INERTIAL.format(m=1, ixx=-1, iyy=1, izz=1), "is not positive semi-definite"),
    "triangle": (INERTIAL.format(m=1, ixx=1, iyy=1, izz=3), "breaks the triangle inequality"),
    "zero axis": ("axis", "<axis xyz> = '0 0 0' has no direction"),
    "inverted range": ("limit", "<limit> has lower = 1.6 above upper = 1.5"),
    "xacro": ("xacro", "is a xacro file"),
}


@pytest.mark.parametrize("case", sorted(URDF_UNPHYSICAL))
def test_an_unphysical_or_unexpanded_urdf_is_one_line_before_pinocchio(case, tmp_path, capsys):
    """urdfdom would drop a bad inertia with a C++ line on stderr and go on; ours says what and where."""
    part, needle = URDF_UNPHYSICAL[case]
    env = urdf(tmp_path, CHAIN)
    text = (tmp_path / "arm.urdf").read_text()
    if part == "axis":
        text = text.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', 1)
    elif part == "limit":
        text = text.replace('lower="-7" upper="7"', 'lower="1.6" upper="1.5"', 1)
    elif part == "xacro":
        text = text.replace('<robot name="t">', f'<robot name="t" xmlns:xacro="{"http://www.ros.org/wiki/xacro"}">'
                            '<xacro:property name="l" value="0.1"/>')
    else:
        text = text.replace('<link name="l1"/>', f'<link name="l1">{part}</link>')
    (tmp_path / "arm.urdf").write_text(text)
    one_line(*run(capsys, "ik", "--env", env)[::2], needle)


def test_a_physical_inertia_still_loads(tmp_path):
    from alcpso.models.urdf import read_urdf

    urdf(tmp_path, CHAIN)
    text = (tmp_path / "arm.urdf").read_text()
    text = text.replace('<link name="l1"/>', '<link name="l1">' + INERTIAL.format(m=2, ixx=1, iyy=1, izz=2) + '</link>')
    (tmp_path / "arm.urdf").write_text(text)
    read_urdf(tmp_path / "arm.urdf")                 # a flat disc: izz = ixx + iyy, the triangle's edge


def test_a_huge_urdf_is_refused_quickly(tmp_path, capsys):
    links = 400_000
    body = "".join(f'<link name="l{i}"/>' for i in range(links))
    (tmp_path / "arm.urdf").write_text(f'<robot name="big"><link name="base"/><link name="tool"/>{body}</robot>')
    env = write(tmp_path, '[robot]\nmodel = "urdf"\nurdf = "arm.urdf"\nbase_link = "base"\ntip_link = "tool"\n'
                    'start_deg = [0]\n[path]\nkind = "line"\nstart_mm = [0, 0, 0]\nend_mm = [1, 0, 0]\n'
                    f'ramp_mm = 0.1\nramp_time_s = 1.0\nplan_points = 2\n{LIMITS}')
    one_line(*run(capsys, "ik", "--env", env)[::2], "more than 10000 links or joints")
    (tmp_path / "arm.urdf").write_text(f'<robot name="big">{body * 3}</robot>')       # over 16 MiB
    one_line(*run(capsys, "ik", "--env", env)[::2], "more than the 16777216 bytes")


def test_a_urdf_with_entities_is_refused(tmp_path, capsys):
    (tmp_path / "arm.urdf").write_text('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaa">]>'
                                       '<robot name="t"><link name="base"/></robot>')
    env = write(tmp_path, '[robot]\nmodel = "urdf"\nurdf = "arm.urdf"\nbase_link = "base"\n'
                    'tip_link = "base"\nstart_deg = [0]\n' + LIMITS)
    one_line(*run(capsys, "ik", "--env", env)[::2], "has a DOCTYPE or ENTITY declaration")


# ------------------------------------------------------------------------------ hangs and exhausted machines

def test_env_dev_zero_and_a_fifo_are_refused_not_read(tmp_path):
    p = cli_process("evaluate", "--env", "/dev/zero", "--h", "1", timeout=30)
    one_line(p.returncode, p.stderr, "/dev/zero: not a regular file")
    fifo = tmp_path / "env.toml"
    os.mkfifo(fifo)
    p = cli_process("evaluate", "--env", fifo, "--h", "1", timeout=30)
    one_line(p.returncode, p.stderr, "not a regular file")


def test_an_env_file_over_the_cap_is_refused(tmp_path, capsys):
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(inputs.MAX_INPUT_BYTES + 1)
    one_line(*run(capsys, "evaluate", "--env", big, "--h", "1")[::2], "more than the 16777216 bytes")


def test_huge_counts_are_refused_before_work():
    p = cli_process("study", "--env", ENV, "--methods", "sqp", "--kt", "1", "--seeds", "10000000000",
                    "--out", "/nonexistent-alcpso/s", timeout=60)
    one_line(p.returncode, p.stderr, "--seeds 10000000000: 10000000000 runs")
    p = cli_process("pareto", "--points", "100000000", "--out", "/nonexistent-alcpso/p", timeout=60)
    one_line(p.returncode, p.stderr, "--points: 100000000 points per scheme is more than the 100000 allowed")


def test_plan_points_and_particles_are_checked_against_memory(tmp_path, capsys):
    line = (ROOT / "alcpso" / "data" / "problems" / "planar4_line.toml").read_text()
    big = write(tmp_path, line.replace("plan_points = 9", "plan_points = 100000000"), "big.toml")
    one_line(*run(capsys, "ik", "--env", big)[::2], "[path] plan_points: 100000000 plan points would need")
    swarm = ENV.read_text().replace("particles = 40", "particles = 900000000", 1)
    big = write(tmp_path, swarm, "swarm.toml")
    one_line(*run(capsys, "solve", "--env", big, "--method", "alcpso", "--kt", "1")[::2],
             "[alcpso] particles: 900000000 particles would need")


def _silent_listener():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(8)
    held = []
    threading.Thread(target=lambda: held.extend(s.accept() for _ in range(8)), daemon=True).start()
    return s, s.getsockname()[1]


def _http_server():
    class Quiet(BaseHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = HTTPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, server.server_address[1]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["silent", "http"])
def test_a_scheduler_that_is_not_dask_times_out_in_10_s(kind, tmp_path):
    pytest.importorskip("distributed")
    server, port = _silent_listener() if kind == "silent" else _http_server()
    try:
        t0 = time.monotonic()
        p = cli_process("study", "--env", ENV, "--methods", "sqp", "--kt", "1", "--seeds", "1", "--out",
                        tmp_path / "s", "--scheduler", f"tcp://127.0.0.1:{port}", timeout=90)
        waited = time.monotonic() - t0
    finally:
        server.close() if kind == "silent" else server.shutdown()
    one_line(p.returncode, p.stderr, f"--scheduler tcp://127.0.0.1:{port}:")
    assert "Dask scheduler" in p.stderr and "--rate" not in p.stderr, p.stderr
    assert waited < 40, waited          # the probe's 10 s and the interpreter's start, not minutes


# ------------------------------------------------------------------------------ tracebacks instead of one line

def test_pareto_negative_seed_is_one_line(capsys, tmp_path):
    one_line(*run(capsys, "pareto", "--seed", "-1", "--points", "2", "--out", tmp_path / "p")[::2],
             "--seed must be a whole number >= 0, got -1")


@pytest.mark.slow
def test_ctrl_c_on_a_study_prints_one_line(tmp_path):
    pytest.importorskip("distributed")
    p = subprocess.Popen([sys.executable, "-m", "alcpso", "study", "--env", str(ENV), "--methods", "alcpso",
                          "--kt", "0.5", "--seeds", "300", "--out", str(tmp_path / "s"), "--scheduler", "local"],
                         cwd=ROOT, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         # as a terminal starts it: a parent that ignores SIGINT (a pytest-xdist worker in CI
                         # did) would pass that on, and Python then never raises KeyboardInterrupt
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    seen = []
    for line in p.stderr:               # mid-study: a few runs done (and written), most still to run
        seen.append(line.rstrip("\n"))
        if line.startswith("study [5/"):
            break
    with contextlib.suppress(ProcessLookupError):
        os.killpg(p.pid, signal.SIGINT)     # a terminal's Ctrl-C reaches the whole process group
    err = "\n".join(seen) + "\n" + p.communicate(timeout=60)[1]
    others = [line for line in err.splitlines() if line and not line.startswith("study [")]
    assert p.returncode == 130, err
    assert len(others) == 2 and others[1].startswith("study: interrupted"), "\n".join(others[:20])


# ------------------------------------------------------------------------------ smaller

def _snippet(page: str) -> str:
    text = (ROOT / "docs" / page).read_text()
    return re.search(r"From Python.*?```python\n(.*?)```", text, re.S).group(1)


@pytest.mark.slow
@pytest.mark.parametrize("page, tiny", [
    ("pareto.md", [("points=41", "points=2, schemes=['epsilon']"), ("study.processes()", "study.processes(2)")]),
    ("studies.md", [('["alcpso", "sqp"], [1.0, 0.5], 5', '["sqp"], [1.0], 1'), ('scheduler="local")',
                                                                               'scheduler="local", workers=1)')]),
])
def test_the_from_python_snippets_run_as_scripts(page, tiny, tmp_path):
    code = _snippet(page)
    assert 'if __name__ == "__main__":' in code
    for old, new in tiny:
        assert old in code, old
        code = code.replace(old, new)
    (tmp_path / "snippet.py").write_text(code)
    p = subprocess.run([sys.executable, "snippet.py"], cwd=tmp_path, capture_output=True, text=True, timeout=240,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr[-3000:]


def test_a_dangling_symlink_output_makes_no_folders(tmp_path):
    link = tmp_path / "out.rrd"
    link.symlink_to(tmp_path / "nowhere" / "deeper" / "out.rrd")
    with pytest.raises(InputError, match="--rrd .*is a symlink to .*whose folder does not exist"):
        outputs.target(link, "--rrd")
    assert not (tmp_path / "nowhere").exists()
    ok = tmp_path / "ok.csv"                       # a dangling link into an existing folder: written through
    ok.symlink_to(tmp_path / "made.csv")
    outputs.write_text(outputs.target(ok, "--csv"), "x\n")
    assert ok.is_symlink() and (tmp_path / "made.csv").read_text() == "x\n"


def test_a_study_checks_each_tasks_ik_before_any_run(tmp_path):
    from alcpso.cli import study

    far = (ROOT / "alcpso" / "data" / "problems" / "planar4_line.toml").read_text()
    far = far.replace("end_mm = [586.078, 62.064]", "end_mm = [586.078, -3000.0]")
    task = write(tmp_path, far, "far.toml")
    with pytest.raises(InputError, match=r"--env .*far.toml: \[path\]"):
        study.command([task], "sqp", "1", 1, str(tmp_path / "s"), scheduler=None)
    assert not (tmp_path / "s").exists()


def test_a_utf8_bom_is_accepted(tmp_path):
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + ENV.read_bytes())
    assert environment.load(f).limits == environment.load(ENV).limits


@pytest.mark.parametrize("argv, needle", [
    (["evaluate", "--h", "\u0667.\u0665"], "--h must be comma-separated numbers"),
    (["evaluate", "--h", "7.5", "--kt", "\u0661"], "argument --kt: must be a plain decimal number"),
    (["study", "--env", str(ENV), "--methods", "sqp", "--kt", "\u0661", "--seeds", "1", "--out", "x"],
     "--kt must be comma-separated numbers"),
    (["study", "--env", str(ENV), "--methods", "sqp", "--kt", "1", "--seeds", "\u0661", "--out", "x"],
     "argument --seeds: invalid int value"),
])
def test_non_ascii_digits_are_refused(argv, needle, capsys):
    one_line(*run(capsys, *argv)[::2], needle)


def test_a_full_device_names_the_option(capsys):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with pytest.raises(InputError, match="--csv /dev/full: cannot be written"):
        with outputs.atomic_path(outputs.target("/dev/full", "--csv")) as tmp:
            tmp.write_text("x" * 100)
    for option in ("--csv", "--rrd"):
        one_line(*run(capsys, "solve", "--method", "sqp", "--kt", "1", option, "/dev/full")[::2],
                 f"{option} /dev/full: cannot be written (No space left on device)")
    with open("/dev/full", "w") as full:            # --json to a full standard output
        p = subprocess.run([sys.executable, "-m", "alcpso", "solve", "--method", "sqp", "--kt", "1", "--json"],
                           stdout=full, stderr=subprocess.PIPE, text=True, timeout=120)
    one_line(p.returncode, p.stderr, "standard output: cannot be written (No space left on device)")


@pytest.mark.slow
def test_pareto_prints_progress_while_it_solves(monkeypatch):
    import importlib

    import alcpso

    front_module = importlib.import_module("alcpso.pareto.front")     # the module, not its function front

    monkeypatch.setattr(front_module, "PROGRESS_EVERY_S", 0.0)
    lines = []
    front_module.front(alcpso.load(), points=2, map=map, schemes=["epsilon"], progress=lines.append)
    assert any(re.search(r"pareto  \d+/\d+ solves of \d+ points", line) for line in lines), lines
    # the anchors too: on circle_193 they were minutes of dense SLSQP without a line
    start = next(i for i, line in enumerate(lines) if line.startswith("pareto  anchors: the minimum time and"))
    assert re.search(r"pareto  \d+/\d+ solves of 2 points", lines[start + 1]), lines


def test_docs_robots_does_not_call_sqp_multistart():
    text = (ROOT / "docs" / "robots.md").read_text()
    assert "`--method sqp` (multi-start" not in text



def test_the_folder_lock_is_exclusive_removed_at_the_end_and_taken_over_when_stale(tmp_path):
    with folders.folder_lock(tmp_path):
        with pytest.raises(InputError, match="another alcpso run is writing into this folder"):
            with folders.folder_lock(tmp_path):
                pass
    assert not (tmp_path / folders.LOCK).exists()
    (tmp_path / folders.LOCK).write_text("")          # left by a run that was killed outright
    with folders.folder_lock(tmp_path):
        pass
    (tmp_path / folders.LOCK).symlink_to(tmp_path / "elsewhere")
    with pytest.raises(InputError, match="is not a plain file"):
        with folders.folder_lock(tmp_path):
            pass


@pytest.mark.parametrize("argv", [["ik"], ["evaluate", "--h", ",".join(["2.0"] * 14)]])
def test_a_tolerance_only_solve_meets_is_said_by_the_others(argv, tmp_path, capsys):
    """[path] deviation_mm was ignored without a word by ik, evaluate, study and pareto: each says in
    one line that it takes the plan points as given, and still answers."""
    text = (ROOT / "alcpso" / "data" / "problems" / "circle_13.toml").read_text()
    task = tmp_path / "tight.toml"
    task.write_text(text.replace("plan_points = 13", "plan_points = 13\ndeviation_mm = 5.0"))
    code, out, err = run(capsys, argv[0], "--env", task, *argv[1:])
    assert code == 0 and out
    assert err.count("\n") == 1 and "deviation_mm = 5 is met by 'alcpso solve'" in err
    assert "13 plan points as given" in err


@pytest.mark.parametrize("argv", [["study", "--env", ENV, "--methods", "sqp", "--kt", "1", "--seeds", "1", "--out"],
                                  ["pareto", "--out"], ["reproduce", "--only", "02", "--out"], ["solve", "--csv"]])
def test_an_output_under_a_file_names_the_file(argv, tmp_path, capsys):
    """`study --out /dev/full/x` said "/dev/full/x exists and is not a folder": it names the part that
    is not a folder instead."""
    (tmp_path / "afile").write_text("mine")
    code, _, err = run(capsys, *argv, tmp_path / "afile" / "x")
    assert code == 2 and f"{tmp_path / 'afile'} is not a folder" in err and err.count("\n") == 1, err
    assert (tmp_path / "afile").read_text() == "mine"


def test_urdfdoms_own_complaints_do_not_reach_the_terminal(tmp_path):
    """What only urdfdom refuses (here a damping that is not a number) printed its C++ lines ("Error: ...
    at line 519 in /project/urdfdom/...") before our line: they are now taken into that one line."""
    urdf = (ROOT / "alcpso" / "data" / "robots" / "ur5.urdf").read_text()
    at = urdf.index("<limit")
    (tmp_path / "robots").mkdir()
    (tmp_path / "problems").mkdir()
    (tmp_path / "robots" / "ur5.urdf").write_text(urdf[:at] + '<dynamics damping="abc"/>' + urdf[at:])
    task = tmp_path / "problems" / "task.toml"
    task.write_text((ROOT / "alcpso" / "data" / "problems" / "ur5_polyline.toml").read_text())
    r = subprocess.run([sys.executable, "-m", "alcpso", "solve", "--env", str(task)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "damping value (abc) is not a valid float" in r.stderr and "/project/urdfdom" not in r.stderr


def test_a_full_disk_under_a_study_names_out(tmp_path, capsys, monkeypatch):
    """A full disk while the table is written named runs.parquet alone: it names --out, which chose it."""
    import errno

    import pandas as pd

    def full(self, path, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(pd.DataFrame, "to_parquet", full)
    out = tmp_path / "o"
    code, _, err = run(capsys, "study", "--env", ENV, "--methods", "sqp", "--kt", "1", "--seeds", "1", "--out", out)
    assert code == 2, err
    assert f"--out {out / 'runs.parquet'}: cannot be written (No space left on device)" in err.splitlines()[-1]
