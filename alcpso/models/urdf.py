"""Reading a URDF file with the standard library: its joints checked as a tree, and the chain of
movable joints between two links.

Pinocchio builds the kinematics (``robot.URDFArm``); this module decides first, without it, whether a
file is one that may be given to it: a regular file of bounded size, no DTD, a bounded number of links,
every joint named and naming declared links, one parent per link, no cycle, and no coupled (mimic)
joint on the chain; every number finite, every inertia physical (a positive mass, a positive
semi-definite inertia whose principal moments obey the triangle inequality), every joint axis of
non-zero length, every joint range ordered, every visual and collision shape a size; and not a xacro
file still to be expanded. Each is a ValueError naming what is wrong, before Pinocchio, urdfdom (which
would drop a bad inertia with a line of its own on stderr and go on) or the viewer sees the file.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

MAX_URDF_LINKS = 10_000      # a URDF with more links (or joints) is refused before its graph is built
MAX_MASS_KG = 1e5            # a link heavier than this is a typo (the largest arms weigh a few tonnes)
MAX_LENGTH_M = 1e3           # an origin farther than this from its parent is a typo (mm given as m, say)
XACRO = "http://www.ros.org/wiki/xacro"


@dataclass(frozen=True)
class URDF:
    """A URDF file read and checked by ``read_urdf``: its root, each child link's (parent link, joint), its bytes."""

    root: Any
    parent_of: dict
    data: bytes


def read_urdf(path) -> URDF:
    """A URDF file's ``<robot>`` element and joint tree, checked as a tree; raises ValueError naming what is wrong.

    The file is read as a regular file of at most ``base.inputs.MAX_INPUT_BYTES`` (a device or FIFO is
    refused), with no DTD (an entity declaration could expand without bound), and with at most
    MAX_URDF_LINKS links and joints. Its joints must form a tree: every joint is named and names
    declared links, no link has two parents and no chain of parents loops. Pinocchio is given the
    bytes checked here, never the path.
    """
    import xml.etree.ElementTree as ET

    from ..base.inputs import read_bytes

    path = Path(path)
    if not path.exists():
        raise ValueError(f"file not found: {path}")
    data = read_bytes(path, "URDF file")
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise ValueError(f"{path.name}: has a DOCTYPE or ENTITY declaration; a URDF file needs none "
                         "(refused: entities can expand without bound)")
    if data.count(b"<link") > MAX_URDF_LINKS or data.count(b"<joint") > MAX_URDF_LINKS:
        raise ValueError(f"{path.name}: more than {MAX_URDF_LINKS} links or joints; not an arm this planner "
                         "handles")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as e:
        raise ValueError(f"{path.name} is not well-formed XML: {e}") from None
    if root.tag != "robot":
        raise ValueError(f"{path.name}: the root element is <{root.tag}>, a URDF file has <robot>")
    links = [link.get("name") for link in root.findall("link")]
    if len(links) > MAX_URDF_LINKS or len(root.findall("joint")) > MAX_URDF_LINKS:
        raise ValueError(f"{path.name}: more than {MAX_URDF_LINKS} links or joints; not an arm this planner "
                         "handles")
    if None in links or "" in links:
        raise ValueError(f"{path.name}: a <link> has no name")
    if len(set(links)) != len(links):
        twice = sorted({n for n in links if links.count(n) > 1})
        raise ValueError(f"{path.name}: two links are named {twice[0]!r}")
    _check_values(path, root)
    declared, joints, parent_of = set(links), set(), {}
    for j in root.findall("joint"):
        name = j.get("name")
        if not name:
            raise ValueError(f"{path.name}: a <joint> has no name (its child: "
                             f"{(j.find('child').get('link') if j.find('child') is not None else None)!r})")
        if name in joints:
            raise ValueError(f"{path.name}: two joints are named {name!r}")
        joints.add(name)
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise ValueError(f"{path.name}: joint {name!r} lacks <parent> or <child>")
        for role, link in (("parent", parent.get("link")), ("child", child.get("link"))):
            if link not in declared:
                raise ValueError(f"{path.name}: joint {name!r} names {role} link {link!r}, which no <link> "
                                 "declares")
        if child.get("link") in parent_of:
            raise ValueError(f"{path.name}: link {child.get('link')!r} has two parents (joints "
                             f"{parent_of[child.get('link')][1].get('name')!r} and {name!r}); a URDF is a tree")
        parent_of[child.get("link")] = (parent.get("link"), j)
    for link in parent_of:                       # each walk is at most len(parent_of) steps: a loop is caught
        seen, at = {link}, link
        while at in parent_of:
            at = parent_of[at][0]
            if at in seen:
                raise ValueError(f"{path.name}: the joints form a cycle through link {at!r}; a URDF is a tree")
            seen.add(at)
    return URDF(root, parent_of, data)


@contextlib.contextmanager
def quiet_urdfdom():
    """The process's stderr (file descriptor 2, where urdfdom writes its C++ complaints) taken into a
    temporary file for the block; gives a callable returning what urdfdom said there, as one line
    without its source locations."""
    import tempfile

    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:                                  # no stderr to keep quiet
        yield lambda: ""
        return
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        text = []
        try:
            yield lambda: text[0] if text else ""
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            said = sink.read(1 << 16).decode("utf-8", "replace")
            said = re.sub(r"\s+at line \d+ in \S+", "", said)           # urdfdom's own source lines
            text.append("; ".join(" ".join(part.split()) for part in said.split("Error:") if part.strip()))


def _floats(path: Path, where: str, text: str | None, count: int, default: str | None = None) -> list[float]:
    """``count`` finite numbers from an attribute's text; ValueError naming ``where`` if not."""
    if text is None:
        if default is None:
            raise ValueError(f"{path.name}: {where} is missing")
        text = default
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        raise ValueError(f"{path.name}: {where} = {text!r} is not {count} number(s)") from None
    if len(values) != count:
        raise ValueError(f"{path.name}: {where} = {text!r} has {len(values)} number(s), not {count}")
    if not all(map(math.isfinite, values)):
        raise ValueError(f"{path.name}: {where} = {text!r} is not finite")
    return values


def _check_origin(path: Path, where: str, element) -> None:
    origin = element.find("origin")
    if origin is None:
        return
    xyz = _floats(path, f"{where} <origin xyz>", origin.get("xyz"), 3, "0 0 0")
    _floats(path, f"{where} <origin rpy>", origin.get("rpy"), 3, "0 0 0")
    if max(map(abs, xyz)) > MAX_LENGTH_M:
        raise ValueError(f"{path.name}: {where} <origin xyz> = {origin.get('xyz')!r} is more than {MAX_LENGTH_M:g} m "
                         "away (a URDF is in metres)")


def _check_inertial(path: Path, name: str, inertial) -> None:
    """A link's mass and inertia as a body can have them."""
    where = f"link {name!r} <inertial>"
    _check_origin(path, where, inertial)
    mass = inertial.find("mass")
    if mass is None:
        raise ValueError(f"{path.name}: {where} has no <mass>")
    m, = _floats(path, f"{where} <mass value>", mass.get("value"), 1)
    if not 0.0 <= m <= MAX_MASS_KG:
        raise ValueError(f"{path.name}: {where} <mass value> = {m:g} kg; a link's mass is in [0, {MAX_MASS_KG:g}] kg")
    element = inertial.find("inertia")
    if element is None:
        raise ValueError(f"{path.name}: {where} has no <inertia> (give ixx ixy ixz iyy iyz izz, kg m²)")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    v = dict(zip(keys, (_floats(path, f"{where} <inertia {k}>", element.get(k), 1)[0] for k in keys)))
    moments = _eigenvalues(v)
    scale = max(1e-12, max(abs(x) for x in v.values()))
    if moments[0] < -1e-9 * scale:
        raise ValueError(f"{path.name}: {where} <inertia> is not positive semi-definite (principal moments "
                         f"{', '.join(f'{x:.4g}' for x in moments)} kg m²): no body has it")
    if moments[0] + moments[1] < moments[2] * (1 - 1e-6) - 1e-9 * scale:
        raise ValueError(f"{path.name}: {where} <inertia> breaks the triangle inequality of principal moments "
                         f"({moments[0]:.4g} + {moments[1]:.4g} < {moments[2]:.4g} kg m²): no body has it")


# A shape's numbers: (attribute, count, default); each finite, >= 0 and at most MAX_LENGTH_M (a scale
# may be negative: a mirrored mesh).
SHAPES = {"box": (("size", 3, None),), "cylinder": (("radius", 1, None), ("length", 1, None)),
          "sphere": (("radius", 1, None),), "mesh": (("scale", 3, "1 1 1"),)}


def _check_geometry(path: Path, where: str, element) -> None:
    """A visual's or collision's origin and shape: what the viewer and urdfdom read, checked first."""
    _check_origin(path, where, element)
    geometry = element.find("geometry")
    shape = None if geometry is None or len(geometry) == 0 else geometry[0]
    if shape is None or shape.tag not in SHAPES:
        raise ValueError(f"{path.name}: {where} needs a <geometry> of <box>, <cylinder>, <sphere> or <mesh>, got "
                         f"{'nothing' if shape is None else f'<{shape.tag}>'}")
    for key, count, default in SHAPES[shape.tag]:
        values = _floats(path, f"{where} <{shape.tag} {key}>", shape.get(key), count, default)
        if max(map(abs, values)) > MAX_LENGTH_M or (key != "scale" and min(values) < 0):
            raise ValueError(f"{path.name}: {where} <{shape.tag} {key}> = {shape.get(key)!r} is not a size in "
                             f"[0, {MAX_LENGTH_M:g}] m")
    if shape.tag == "mesh" and not shape.get("filename"):
        raise ValueError(f"{path.name}: {where} <mesh> has no filename")


def _eigenvalues(v: dict) -> list[float]:
    import numpy as np

    m = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    return sorted(float(x) for x in np.linalg.eigvalsh(m))


def _check_values(path: Path, root) -> None:
    """Every number a solver or Pinocchio reads: finite and physical; a xacro file is refused."""
    if root.tag.startswith("{") or any(e.tag.startswith(f"{{{XACRO}}}") for e in root.iter()) \
            or any("${" in (v or "") for e in root.iter() for v in e.attrib.values()):
        raise ValueError(f"{path.name}: is a xacro file (xacro elements or ${{...}} values); expand it first "
                         "(xacro file.urdf.xacro > file.urdf) and give the URDF it writes")
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is not None:
            _check_inertial(path, link.get("name"), inertial)
        for kind in ("visual", "collision"):
            for element in link.findall(kind):
                _check_geometry(path, f"link {link.get('name')!r} <{kind}>", element)
    for j in root.findall("joint"):
        where = f"joint {j.get('name')!r}"
        _check_origin(path, where, j)
        if j.get("type") in ("revolute", "continuous", "prismatic"):
            axis = _floats(path, f"{where} <axis xyz>", j.find("axis").get("xyz") if j.find("axis") is not None
                           else None, 3, "1 0 0")
            if math.hypot(*axis) < 1e-9:
                raise ValueError(f"{path.name}: {where} <axis xyz> = {j.find('axis').get('xyz')!r} has no direction")
        limit = j.find("limit")
        if limit is None and j.get("type") in ("revolute", "prismatic"):
            raise ValueError(f"{path.name}: {where} is {j.get('type')} and has no <limit> (a URDF's {j.get('type')} "
                             "joint gives lower, upper, effort and velocity)")
        if limit is not None and j.get("type") in ("revolute", "prismatic"):
            lo, = _floats(path, f"{where} <limit lower>", limit.get("lower"), 1, "0")
            hi, = _floats(path, f"{where} <limit upper>", limit.get("upper"), 1, "0")
            if lo > hi:
                raise ValueError(f"{path.name}: {where} <limit> has lower = {lo:g} above upper = {hi:g}")
            for key in ("effort", "velocity"):
                if limit.get(key) is not None:
                    x, = _floats(path, f"{where} <limit {key}>", limit.get(key), 1)
                    if x < 0:
                        raise ValueError(f"{path.name}: {where} <limit {key}> = {x:g} is negative")


def urdf_chain(path, base_link: str, tip_link: str) -> list[str]:
    """The movable joints from ``base_link`` to ``tip_link`` of a URDF file, base first.

    Read with the standard library (``read_urdf``), so that an environment is checked without
    Pinocchio; raises ValueError naming what is wrong (file missing, too large or malformed, not a
    tree, link absent, no chain, a joint that is not revolute, a joint on the chain that mimics
    another: a coupled joint is not a degree of freedom the planner may move, so it is refused).

    Parameters
    ----------
    path : str or Path
        The URDF file.
    base_link, tip_link : str
        The chain's ends.

    Returns
    -------
    list of str
        The names of the revolute and continuous joints, base first.

    Examples
    --------
    >>> from alcpso.base import resources
    >>> urdf_chain(resources.data("robots", "ur5.urdf"), "base_link", "tool0")[:2]
    ['shoulder_pan_joint', 'shoulder_lift_joint']
    """
    return _chain(read_urdf(path), Path(path), base_link, tip_link)


def _chain(urdf: URDF, path, base_link: str, tip_link: str) -> list[str]:
    root = urdf.root
    links = {link.get("name") for link in root.findall("link")}
    for label, name in (("base_link", base_link), ("tip_link", tip_link)):
        if name not in links:
            shown = sorted(map(str, links))
            more = f", ... ({len(shown)} in all)" if len(shown) > 20 else ""
            raise ValueError(f"{path.name} has no link {name!r} ({label}); "
                             f"its links: {', '.join(shown[:20])}{more}")
    parent_of = urdf.parent_of
    chain, link = [], tip_link
    while link != base_link:                     # read_urdf ruled out cycles: this ends
        if link not in parent_of:
            raise ValueError(f"{path.name}: {tip_link!r} does not descend from {base_link!r}")
        link, joint = parent_of[link]
        chain.append(joint)
    names = []
    for j in reversed(chain):
        kind = j.get("type")
        if kind in ("revolute", "continuous"):
            mimic = j.find("mimic")
            if mimic is not None:
                raise ValueError(f"{path.name}: joint {j.get('name')!r} on the chain mimics "
                                 f"{mimic.get('joint')!r}; coupled joints are not supported (make it an "
                                 "independent joint, or end the chain before it)")
            names.append(j.get("name"))
        elif kind != "fixed":
            raise ValueError(f"{path.name}: joint {j.get('name')!r} is {kind}; only revolute, continuous and "
                             "fixed joints are supported")
    if not names:
        raise ValueError(f"{path.name}: no revolute joint between {base_link!r} and {tip_link!r}")
    return names
