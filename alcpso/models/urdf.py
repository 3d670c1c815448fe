"""Reading a URDF file with the standard library: its joints checked as a tree, and the chain of
movable joints between two links.

Pinocchio builds the kinematics (``robot.URDFArm``); this module decides first, without it, whether a
file is one that may be given to it: a regular file of bounded size, no DTD, a bounded number of links,
every joint named and naming declared links, one parent per link, no cycle, and no coupled (mimic)
joint on the chain. Each is a ValueError naming what is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

MAX_URDF_LINKS = 10_000      # a URDF with more links (or joints) is refused before its graph is built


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
